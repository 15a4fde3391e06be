"""epac-ident: the identification experiment of an axis, and its static fit.

Two steps, as the friction-identification literature does them (docs/tools.md
"epac-ident"):

1. a static Stribeck map from constant-velocity holds in the PI mode, which
   gives f_m, f_M, v_s and sigma2 (eq. (23) with the paper's exponent 2:
   f_ss(v) = sgn(v) (f_m + (f_M - f_m) exp(-(v/v_s)^2)) + sigma2 v);
2. the dynamic parameters (sigma0, k_ba, sigma1) from pre-sliding: slow force
   ramps below break-away and reversals at standstill, in a force set-point
   mode.

This module has what runs without a drive:

* ``epac-ident plan`` -- the experiment for the given travel, force and
  velocity limits and time budget: every segment starts where the one before
  ended, and none leaves the travel;
* ``epac-ident fit-static HOLDS.csv`` -- the static map by least squares
  from the holds' mean velocities and mean forces, each parameter with its
  95 % interval, and the checks that the axis is in the model class (a
  constant load, an exponent other than 2).

``epac-ident fit LOG`` (ident_fit.py) fits the static map and the mass to
the log of a run.  Running the plan on a drive (``run``), the fit of the
dynamic parameters by output error, and ``apply`` need the drive's force
set-point mode, which the protocol does not have yet.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import warnings
from pathlib import Path
from typing import Sequence

import numpy as np

from .cli import EXIT_CHECK_FAILED, EXIT_OK, ArgumentParser, BadInput, run_main

PROG = "epac-ident"

#: Student's t, 97.5 % quantile, for 1..30 degrees of freedom (tables);
#: beyond 30 the normal's 1.96 is within 4 %.
_T975 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
         2.201, 2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086,
         2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042)


def t975(dof: int) -> float:
    """Two-sided 95 % quantile of Student's t with ``dof`` degrees of freedom."""
    if dof < 1:
        raise ValueError("no degrees of freedom left")
    return _T975[dof - 1] if dof <= len(_T975) else 1.96


# ---- the plan -------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class Segment:
    """One piece of the experiment.

    kind: 'hold' (constant velocity, PI mode), 'accel' (a constant
    acceleration from standstill to standstill, PI mode), 'move' (to a
    position, PI mode), 'presliding' (a force ramp at rest below break-away
    and back, force mode) or 'reversal' (one period of a force sine at
    rest, force mode). For hold, move and accel, ``value`` is the velocity
    [m/s] (signed) or acceleration [m/s^2]; for presliding and reversal the
    peak force as a fraction of f_m, signed (the force is known once the
    holds have given f_m: the run fits them first). Positions [m] are where
    the segment starts and ends (for the force segments: the start, which
    the axis leaves only by its pre-sliding range)."""
    kind: str
    mode: str
    value: float
    duration_s: float
    x_start_m: float
    x_end_m: float


@dataclasses.dataclass(frozen=True)
class PlanLimits:
    """What the experiment must respect: travel [m], force [N], velocity
    [m/s], acceleration [m/s^2] and the axis time budget [s]."""
    x_min_m: float
    x_max_m: float
    force_max_n: float
    v_max_m_per_s: float
    a_max_m_per_s2: float = 10.0
    budget_s: float = 120.0
    speeds: int = 12
    margin_m: float = 0.0
    #: the slowest hold [m/s]. A velocity loop holds a speed steadily only
    #: once the bristles have slid (a hold slower than its pre-sliding range
    #: per second stays elastic) and above the speeds where the Stribeck
    #: dip's negative slope makes it stick and slip; holds that did neither
    #: are left out by the fit (ident_fit.find_holds).
    v_min_m_per_s: float = 1.0e-3
    #: the distance [m] a hold moves at its speed before its steady part:
    #: beyond the pre-sliding range of any stiffness above 1e4 N/m at these
    #: forces (f_M / sigma0 < 2 mm)
    settle_m: float = 2.0e-3

    def check(self) -> None:
        for name in ("x_min_m", "x_max_m", "force_max_n", "v_max_m_per_s",
                     "a_max_m_per_s2", "budget_s", "margin_m", "v_min_m_per_s", "settle_m"):
            if not math.isfinite(getattr(self, name)):
                raise BadInput(f"{name} must be finite")
        if not self.x_max_m - self.x_min_m > 2.0 * self.margin_m:
            raise BadInput("the travel must be longer than twice the margin")
        if not (self.force_max_n > 0 and self.v_max_m_per_s > 0 and self.a_max_m_per_s2 > 0
                and self.budget_s > 0):
            raise BadInput("force, velocity, acceleration and budget must be > 0")
        if not 2 <= self.speeds <= 40:
            raise BadInput("speeds must be in [2, 40]")
        if not 0 < self.v_min_m_per_s < 0.8 * self.v_max_m_per_s:
            raise BadInput("v_min must be > 0 and below 0.8 v_max")
        if not self.settle_m >= 0:
            raise BadInput("settle must be >= 0")


#: an acceleration segment peaks at this fraction of v_max at most (the
#: drive faults on overspeed, and a loop overshoots a little)
ACCEL_PEAK_REL = 0.8


def _stop_distance_m(v: float, a: float) -> float:
    return v * v / (2.0 * a)


#: The pre-sliding segments, after the holds: ramps to these fractions of
#: the fitted f_m and back, and a reversal (a sine of this amplitude), each
#: of PRESLIDING_S.  All stay below f_m: in the model no sliding outlasts a
#: force under f_m (friction in sliding is at least f_m), so the axis stays
#: at rest in its pre-sliding range; the last ramp reaches 0.95 f_m, where
#: eq. (7)'s blend begins for k_ba f_M < 0.95 f_m.
PRESLIDING_FRACTIONS = (0.4, 0.7, -0.95)
REVERSAL_FRACTION = 0.8
PRESLIDING_S = 3.0

#: The break-away ramps, last, each way at each of BREAKAWAY_DURATIONS_S:
#: the force rises from rest until the axis slides (the run then drops it
#: to 0), at most to BREAKAWAY_CAP_FC f_m (f_M/f_m is 4 at most in the model
#: class) and BREAKAWAY_CAP_FMAX of the force limit, over the duration.  In
#: the model (eqs. (2)-(7), (24)) the bristles deflect elastically up to
#: z_ba = k_ba z_ss, then creep plastically; once the creep passes v_s,
#: z_ss(v) drops toward f_m / sigma0 and the axis breaks away.  A ramp slow
#: against sigma0 v_s breaks away at f_M, a fast one soon after the blend
#: begins (near max(k_ba f_M, f_m)): the onsets at two rates, and the creep
#: ramps after them, trace f_M, k_ba and v_s (ident_oe.fit_breakaway).
BREAKAWAY_CAP_FC = 5.0
BREAKAWAY_CAP_FMAX = 0.9
BREAKAWAY_DURATIONS_S = (4.0, 0.4)
#: The creep ramps, after the break-away ramps, one each way: the force
#: rises at the 4 s break-away ramp's rate to CREEP_START_REL of the onset
#: of the slowest break-away ramp that slid that way, then slowly, on to
#: CREEP_TOP_FC f_m (f_M is at most 4 f_m in the model class; under the
#: break-away cap) over CREEP_S in all (the axis breaks away at a force
#: nearer f_M the slower the ramp), and back to 0 over CREEP_DOWN_S when it
#: did not slide.  A creep ramp needs a break-away onset that way: without
#: one the run skips it.
CREEP_START_REL = 0.9
CREEP_TOP_FC = 4.2
CREEP_S = 12.0
CREEP_DOWN_S = 0.5
FORCE_KINDS = ("presliding", "reversal", "breakaway", "creep")
#: the force segments that end at the onset of sliding
SLIDING_KINDS = ("breakaway", "creep")

#: A hold: at least this long to settle at its speed (and at least
#: PlanLimits.settle_m of travel), then this long of steady motion at most [s].
HOLD_SETTLE_S = 0.5
HOLD_STEADY_S = 1.0


def hold_settle_s(v: float, lim: PlanLimits) -> float:
    """How long a hold at speed v moves before its steady part [s]."""
    return max(HOLD_SETTLE_S, lim.settle_m / abs(v))


def make_plan(lim: PlanLimits) -> list[Segment]:
    """The experiment: holds at log-spaced speeds from v_min to 0.8 v_max,
    each out and back (both directions, ending where the pair began), three
    acceleration segments, then the pre-sliding ramps and a reversal at
    rest (force mode, their forces fractions of the f_m the holds give).

    A hold reaches its speed and leaves it at a_max and covers at most half
    the usable length (the travel less the margins): from anywhere in it,
    one direction then has room for the pair.  It takes hold_settle_s plus
    up to HOLD_STEADY_S at speed; a speed whose hold cannot settle within
    that length is dropped.  Raises BadInput when no speed fits or the plan
    exceeds the budget."""
    lim.check()
    lo = lim.x_min_m + lim.margin_m
    hi = lim.x_max_m - lim.margin_m
    half = 0.5 * (hi - lo)
    a = lim.a_max_m_per_s2
    segs: list[Segment] = []
    x = lo + half                          # the run starts by moving to the centre
    segs.append(probe_segment(x, lim))
    for v in (float(q) for q in np.geomspace(lim.v_min_m_per_s,
                                               0.8 * lim.v_max_m_per_s, lim.speeds)):
        ramp = v * v / a                   # reach and leave the speed
        settle_s = hold_settle_s(v, lim)
        steady_s = min(settle_s + HOLD_STEADY_S, (half - ramp) / v)
        if steady_s < settle_s + 0.25:
            continue                       # no settled stretch: drop this speed
        dist = ramp + v * steady_s
        first = 1.0 if hi - x >= dist else -1.0
        for sign in (first, -first):
            segs.append(Segment("hold", "pi", sign * v, 2.0 * v / a + steady_s, x,
                                x + sign * dist))
            x += sign * dist
    if not any(s.kind == "hold" for s in segs):
        raise BadInput("the travel is too short for a hold at the slowest speed")
    # acceleration segments, standstill to standstill: accelerate at acc for
    # half the distance, brake for the other half
    for frac in (1.0, 0.5, 0.25):
        acc = frac * a
        sign = 1.0 if hi - x >= x - lo else -1.0
        dist = min(max(hi - x, x - lo), (ACCEL_PEAK_REL * lim.v_max_m_per_s) ** 2 / acc)
        duration = 2.0 * math.sqrt(dist / acc)
        segs.append(Segment("accel", "pi", sign * acc, duration, x, x + sign * dist))
        x += sign * dist
    # pre-sliding at rest, back at the centre (the run moves there)
    x = lo + half
    for frac in PRESLIDING_FRACTIONS:
        segs.append(Segment("presliding", "force", frac, PRESLIDING_S, x, x))
    segs.append(Segment("reversal", "force", REVERSAL_FRACTION, PRESLIDING_S, x, x))
    for duration in BREAKAWAY_DURATIONS_S:
        for sign in (1.0, -1.0):
            segs.append(Segment("breakaway", "force", sign * BREAKAWAY_CAP_FC, duration, x, x))
    for sign in (1.0, -1.0):
        segs.append(Segment("creep", "force", sign * CREEP_START_REL, CREEP_S + CREEP_DOWN_S,
                            x, x))
    total = sum(s.duration_s for s in segs)
    if total > lim.budget_s:
        raise BadInput(f"the plan takes {total:.1f} s of axis time, over the budget of "
                       f"{lim.budget_s:g} s: fewer speeds or a larger budget")
    return segs


#: The mass probe, first in the plan: out at PROBE_V_M_PER_S (at most
#: PROBE_V_REL v_max) for PROBE_STEADY_S, and back, ramps at a_max.  The
#: run repeats it, with the PI loop's model mass set to each estimate, until
#: two agree (ident_run): the PI mode's gains are per kg of the model mass
#: (u = m (dv_d/dt - k v~ - k_i int v~)), so a loop tuned for another mass
#: than the axis's is sluggish or unstable, and every later segment needs
#: the axis's.
PROBE_V_M_PER_S = 0.3
PROBE_V_REL = 0.4
PROBE_STEADY_S = 0.1


def probe_segment(x: float, lim: PlanLimits) -> Segment:
    """The mass probe at x: out and back, ending where it began (value: the
    speed out, m/s)."""
    vp = min(PROBE_V_M_PER_S, PROBE_V_REL * lim.v_max_m_per_s)
    a = lim.a_max_m_per_s2
    one = 2.0 * vp / a + PROBE_STEADY_S
    return Segment("probe", "pi", vp, 2.0 * one, x, x)


#: the default margin: this fraction of the travel, at least MARGIN_MIN_M
MARGIN_REL = 0.05
MARGIN_MIN_M = 0.01
#: a move (back to where a segment starts) at most this fraction of v_max:
#: it may head for an end of the travel, and must stop short of its margin
MOVE_V_REL = 0.1
#: ... at this fraction of a_max: a move starts from rest against bristles
#: the last segment left loaded the other way, and a velocity loop breaking
#: away through a Stribeck dip overshoots by about its integral's windup
MOVE_A_REL = 0.25


def move_segment(x_from: float, x_to: float, lim: PlanLimits) -> Segment:
    """A move from x_from to x_to [m] in the PI mode, shaped like a hold: up
    to its speed at MOVE_A_REL a_max, at that speed (at most MOVE_V_REL
    v_max), and down; a triangle when the distance is too short to reach
    it (at half the peak speed the distance would give)."""
    d = x_to - x_from
    a = MOVE_A_REL * lim.a_max_m_per_s2
    vp = min(MOVE_V_REL * lim.v_max_m_per_s, 0.5 * math.sqrt(a * abs(d)))
    if vp <= 0.0:
        return Segment("move", "pi", 0.0, 0.0, x_from, x_to)
    steady = max(abs(d) / vp - vp / a, 0.0)
    return Segment("move", "pi", math.copysign(vp, d), 2.0 * vp / a + steady, x_from, x_to)


def plan_inside(segs: Sequence[Segment], lim: PlanLimits) -> bool:
    """Every segment starts where the one before ended and stays inside the
    travel (a constant-velocity or acceleration segment is monotonic, so its
    ends bound it; the probe goes out and back, so its reach does)."""
    x = segs[0].x_start_m if segs else 0.0
    for s in segs:
        if abs(s.x_start_m - x) > 1e-12 and s.kind not in FORCE_KINDS + ("move",):
            return False
        if s.kind == "probe" and not (lim.x_min_m <= s.x_start_m + probe_reach_m(s, lim)
                                      <= lim.x_max_m):
            return False
        for xe in (s.x_start_m, s.x_end_m):
            if not lim.x_min_m <= xe <= lim.x_max_m:
                return False
        x = s.x_end_m
    return True


def probe_reach_m(seg: Segment, lim: PlanLimits) -> float:
    """How far the probe goes out [m] (signed) before it comes back."""
    one = 0.5 * seg.duration_s
    return seg.value * (one - seg.value / lim.a_max_m_per_s2)


def profile(segs: Sequence[Segment], lim: PlanLimits,
            rate_hz: float = 1000.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The plan's velocity set-points at rate_hz: t [s], v_d [m/s], dv_d/dt
    [m/s^2].  A hold goes up to its speed at a_max, keeps it, and comes back
    to standstill at a_max; an acceleration segment accelerates at its
    value for half its time and brakes for the other half; a pre-sliding
    segment keeps v_d = 0 (its force ramp is the force mode's, not a
    velocity).  Every segment ends at standstill, where the next begins."""
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise BadInput("the rate must be > 0")
    dt = 1.0 / rate_hz
    a = lim.a_max_m_per_s2
    ts, vds, accs = [], [], []
    t = 0.0
    for s in segs:
        n = max(1, int(round(s.duration_s * rate_hz)))
        tt = np.arange(n) * dt
        if s.kind in ("hold", "move"):
            vd, acc = _trapezoid(tt, s.value, s.duration_s,
                                 a * (MOVE_A_REL if s.kind == "move" else 1.0))
        elif s.kind == "probe":
            one = 0.5 * s.duration_s
            out_v, out_a = _trapezoid(tt, s.value, one, a)
            back_v, back_a = _trapezoid(tt - one, -s.value, one, a)
            vd = np.where(tt < one, out_v, back_v)
            acc = np.where(tt < one, out_a, back_a)
        elif s.kind == "accel":
            half = 0.5 * s.duration_s
            vd = np.where(tt < half, s.value * tt, s.value * (s.duration_s - tt))
            acc = np.where(tt < half, s.value, -s.value)
        else:                              # force segments stand still
            vd = np.zeros(n)
            acc = np.zeros(n)
        ts.append(t + tt)
        vds.append(vd)
        accs.append(acc)
        t += n * dt
    return np.concatenate(ts), np.concatenate(vds), np.concatenate(accs)


def _trapezoid(tt: np.ndarray, v: float, duration: float, a: float):
    """v_d and dv_d/dt of a trapezoid at the times tt: up to v at a, at v,
    down to 0 at a, over duration; 0 outside it."""
    sg, ramp = math.copysign(1.0, v), abs(v) / a
    up, down = tt < ramp, tt >= duration - ramp
    inside = (tt >= 0.0) & (tt < duration)
    vd = np.where(up, sg * a * tt, np.where(down, sg * a * (duration - tt), v))
    acc = np.where(up, sg * a, np.where(down, -sg * a, 0.0))
    return np.where(inside, vd, 0.0), np.where(inside, acc, 0.0)


def force_profile(seg: Segment, fc_n: float, rate_hz: float = 1000.0,
                  force_max_n: float = math.inf, onset_n: float | None = None) -> np.ndarray:
    """The forces [N] of a force segment at rate_hz, for the fitted f_m: a
    ramp from 0 to its peak over half the segment and back to 0
    (presliding), one period of a sine (reversal), one ramp from 0 to the
    smaller of value f_m and BREAKAWAY_CAP_FMAX force_max_n over the whole
    segment (breakaway: the run ends it at the onset of sliding), or a
    creep ramp from the slowest break-away ramp's onset that way, onset_n [N]
    (creep: to value |onset_n| at the 4 s break-away ramp's rate, then on
    to CREEP_TOP_FC f_m, then down to 0 over CREEP_DOWN_S; all under the
    break-away cap)."""
    if seg.kind not in FORCE_KINDS:
        raise ValueError(f"{seg.kind} is not a force segment")
    if not (math.isfinite(fc_n) and fc_n > 0):
        raise BadInput("f_m must be > 0 for the force segments")
    n = max(2, int(round(seg.duration_s * rate_hz)))
    t = np.arange(n) / rate_hz
    peak = seg.value * fc_n
    cap = min(BREAKAWAY_CAP_FC * fc_n, BREAKAWAY_CAP_FMAX * force_max_n)
    if seg.kind == "breakaway":
        peak = math.copysign(min(abs(peak), BREAKAWAY_CAP_FMAX * force_max_n), peak)
        return peak * t / seg.duration_s
    if seg.kind == "creep":
        if onset_n is None or not (math.isfinite(onset_n) and onset_n != 0.0):
            raise BadInput("a creep ramp starts from a break-away onset that way")
        sign = math.copysign(1.0, seg.value)
        start = min(abs(seg.value * onset_n), cap)
        rise_s = start / (cap / max(BREAKAWAY_DURATIONS_S))
        up_s = seg.duration_s - CREEP_DOWN_S
        top = max(min(CREEP_TOP_FC * fc_n, cap), start)
        slow = (top - start) / max(up_s - rise_s, 1e-9)
        f = np.where(t < rise_s, start * t / rise_s, start + slow * (t - rise_s))
        f = np.minimum(f, top)
        top = float(np.interp(up_s, t, f))
        f = np.where(t < up_s, f, top * np.clip(1.0 - (t - up_s) / CREEP_DOWN_S, 0.0, 1.0))
        return sign * f
    if seg.kind == "reversal":
        return peak * np.sin(2.0 * math.pi * t / seg.duration_s)
    half = 0.5 * seg.duration_s
    return peak * np.where(t < half, t / half, (seg.duration_s - t) / half)


# ---- the static map ---------------------------------------------------------------

STATIC_NAMES = ("fc", "fs", "vs", "sigma2")
#: the half-width of log v_s's interval at most (e^23: 20 decades)
LOG_VS_CI_CAP = 23.0


@dataclasses.dataclass
class StaticFit:
    """The fitted static map: values, 95 % intervals, the residuals, and the
    model-class verdict with its notes."""
    value: dict[str, float]
    ci95: dict[str, tuple[float, float]]
    rms_residual_n: float
    load_n: float
    load_ci95: tuple[float, float]
    model_class_ok: bool
    notes: list[str]
    #: covariance of (f_m, f_M - f_m, sigma2, load, log v_s), for what is
    #: computed from the map (ident_fit's mass)
    cov: np.ndarray | None = None

    def to_json(self) -> dict:
        return {"params": {k: {"value": self.value[k], "ci95": list(self.ci95[k]),
                               "segment": "hold"} for k in STATIC_NAMES},
                "residual_rms_n": self.rms_residual_n,
                "load_n": {"value": self.load_n, "ci95": list(self.load_ci95)},
                "model_class_ok": self.model_class_ok,
                "model_class_notes": self.notes}


def _regressors(v: np.ndarray, vs: float, with_load: bool) -> np.ndarray:
    s = np.sign(v)
    cols = [s, s * np.exp(-(v / vs) ** 2), v]
    if with_load:
        cols.append(np.ones_like(v))
    return np.stack(cols, axis=1)


def _best_vs(v: np.ndarray, f: np.ndarray, with_load: bool, w: np.ndarray) -> float:
    """v_s minimising the residual: the linear parameters solved exactly for
    each v_s, a log grid over the measured speeds' range, then golden-section
    refinement in log v_s."""
    def sse(log_vs: float) -> float:
        x = _regressors(v, math.exp(log_vs), with_load) * w[:, None]
        theta, *_ = np.linalg.lstsq(x, f * w, rcond=None)
        r = f * w - x @ theta
        return float(r @ r)
    speeds = np.abs(v[v != 0])
    grid = np.linspace(math.log(speeds.min() / 10.0), math.log(speeds.max() * 10.0), 200)
    vals = [sse(g) for g in grid]
    k = int(np.argmin(vals))
    a, b = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    phi = (math.sqrt(5.0) - 1.0) / 2.0
    c, d = b - phi * (b - a), a + phi * (b - a)
    fc, fd = sse(c), sse(d)
    for _ in range(80):             # one new evaluation per step
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - phi * (b - a)
            fc = sse(c)
        else:
            a, c, fc = c, d, fd
            d = a + phi * (b - a)
            fd = sse(d)
    return math.exp(0.5 * (a + b))


def _sliding_notes(fc: float, sigma2: float, sigma2_ci: tuple, load: float, load_sd: float,
                   load_ci: tuple) -> list[str]:
    """The model-class notes of a static map's sliding part: a load clear
    of the noise (3.3 standard deviations: a clean axis raises this one
    time in a thousand, not the 95 % interval's one in twenty) and above 1 %
    of f_m; a sigma2 whose interval lies below 0."""
    notes: list[str] = []
    if abs(load) > 3.3 * load_sd and abs(load) > 0.01 * abs(fc):
        notes.append(f"a constant load of {load:.4g} N (95 % interval {load_ci[0]:.4g} .. "
                     f"{load_ci[1]:.4g}): the model has none")
    if sigma2_ci[1] < 0.0:
        notes.append(f"sigma2 {sigma2:.4g} N s/m < 0 (95 % interval up to "
                     f"{sigma2_ci[1]:.4g}): the force falls with speed beyond the "
                     f"model's curve")
    return notes


def fit_static(v: np.ndarray, f: np.ndarray, f_se: np.ndarray | None = None) -> StaticFit:
    """Fit f_ss(v) = sgn(v) (f_m + (f_M - f_m) exp(-(v/v_s)^2)) + sigma2 v
    (eq. (23), exponent 2) plus a constant load to holds' mean velocities v
    [m/s] and mean forces f [N], by least squares.

    Intervals: the Gauss-Newton covariance s^2 (J^T J)^-1 at the optimum
    (J over f_m, f_M - f_m, sigma2, the load and log v_s), times Student's t
    at 97.5 %.  With the holds' standard errors f_se [N] the fit is weighted
    by them, the covariance is (J^T W J)^-1, and a chi^2 beyond its 0.1 %
    tail says the curve is not the model's.  Model class: a load clear of the noise is reported (the
    model has none), as are sigma2 < 0 and f_M < f_m; so is a residual that is not noise -- long runs of
    one sign in the residuals ordered by speed (a Stribeck shape other than
    the model's exponent 2 leaves them: the runs test of _runs_z)."""
    v = np.asarray(v, dtype=float)
    f = np.asarray(f, dtype=float)
    if v.shape != f.shape or v.ndim != 1:
        raise BadInput("velocities and forces must be two columns of the same length")
    if not (np.all(np.isfinite(v)) and np.all(np.isfinite(f))):
        raise BadInput("the holds hold a NaN or an infinity")
    if f_se is not None:
        f_se = np.asarray(f_se, dtype=float)
        if f_se.shape != f.shape or not np.all(np.isfinite(f_se)) or not np.all(f_se > 0):
            raise BadInput("the forces' standard errors must be finite and > 0, one per hold")
    if np.count_nonzero(v > 0) < 3 or np.count_nonzero(v < 0) < 3:
        raise BadInput("need at least three holds in each direction")
    if len(v) < 8:
        raise BadInput("need at least 8 holds for 5 parameters and their intervals")
    # weights 1/se: every hold counts by how well its mean is known
    w = np.ones_like(f) if f_se is None else 1.0 / f_se
    vs = _best_vs(v, f, with_load=True, w=w)
    x = _regressors(v, vs, with_load=True)
    theta, *_ = np.linalg.lstsq(x * w[:, None], f * w, rcond=None)
    r = f - x @ theta
    dof = len(v) - 5
    chi2 = float((r * w) @ (r * w))
    # Jacobian: the four linear columns and d f / d log(vs)
    e = np.exp(-(v / vs) ** 2)
    d_logvs = np.sign(v) * theta[1] * e * 2.0 * (v / vs) ** 2
    jac = np.column_stack([x, d_logvs]) * w[:, None]
    # unknown errors: their scale from the residual; known ones: as given
    s2 = chi2 / dof if f_se is None else 1.0
    cov = s2 * np.linalg.pinv(jac.T @ jac)
    t = t975(dof)
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    fc, dfs, sigma2, load = (float(q) for q in theta)
    # f_M = f_m + dfs: var = var_fc + var_dfs + 2 cov
    sd_fs = math.sqrt(max(cov[0, 0] + cov[1, 1] + 2.0 * cov[0, 1], 0.0))
    value = {"fc": fc, "fs": fc + dfs, "vs": vs, "sigma2": sigma2}
    ci = {"fc": (fc - t * sd[0], fc + t * sd[0]),
          "fs": (fc + dfs - t * sd_fs, fc + dfs + t * sd_fs),
          # log v_s's interval, its exponent capped (a v_s the holds do not
          # bound has an interval of 20 decades, not an overflow)
          "vs": (vs * math.exp(-min(t * sd[4], LOG_VS_CI_CAP)),
                 vs * math.exp(min(t * sd[4], LOG_VS_CI_CAP))),
          "sigma2": (sigma2 - t * sd[2], sigma2 + t * sd[2])}
    load_ci = (load - t * sd[3], load + t * sd[3])
    notes = _sliding_notes(fc, sigma2, ci["sigma2"], load, sd[3], load_ci)
    if dfs < -t * sd[1]:
        notes.append(f"f_M {fc + dfs:.4g} N below f_m {fc:.4g} N: no Stribeck dip "
                     f"of the model's kind")
    if f_se is not None and chi2 > dof + 3.1 * math.sqrt(2.0 * dof):
        notes.append(f"chi^2 {chi2:.4g} for {dof} degrees of freedom (the holds' own "
                     f"errors; p < 0.001): the curve is not the model's (exponent 2)")
    z = _runs_z(v, r)
    if z < -2.5:
        notes.append(f"the residuals (RMS {math.sqrt(s2):.3g} N) run in long stretches of "
                     f"one sign along the speeds (runs test z = {z:.2f}): the Stribeck "
                     f"curve is not the model's shape (exponent 2)")
    rms = math.sqrt(float(r @ r) / dof)
    return StaticFit(value, ci, rms, load, load_ci, not notes, notes, cov)


#: the least holds of the sliding-only map, and each way
SLIDING_MAP_MIN = 5
SLIDING_MAP_EACH_WAY = 2


def fit_static_sliding(v: np.ndarray, f: np.ndarray, f_se: np.ndarray,
                       dip: tuple[float, float] | None = None) -> StaticFit:
    """The static map of holds that all lie beyond the Stribeck dip (a
    light axis with much friction sticks and slips at the slower speeds,
    leaving too few holds for fit_static's five parameters): f_ss(v) =
    sgn(v) f_m + sigma2 v plus a constant load, by weighted least squares
    (the holds' standard errors f_se [N]).  f_M and v_s are not seen: f_M
    is returned at f_m with f_m's interval, v_s a tenth of the slowest
    hold's speed with the interval (0, that speed) -- for the break-away
    ramps to give (ident_fit).  With dip = (f_M, v_s) known (from the
    break-away ramps), the map is eq. (23)'s whole, f_m, sigma2 and the
    load fitted under that dip: every hold counts, the dip's tail too."""
    v = np.asarray(v, dtype=float)
    f = np.asarray(f, dtype=float)
    f_se = np.asarray(f_se, dtype=float)
    if v.shape != f.shape or v.ndim != 1 or f_se.shape != f.shape:
        raise BadInput("velocities, forces and errors must be columns of one length")
    if not (np.all(np.isfinite(v)) and np.all(np.isfinite(f)) and np.all(f_se > 0)):
        raise BadInput("the holds hold a NaN, an infinity or an error <= 0")
    if (np.count_nonzero(v > 0) < SLIDING_MAP_EACH_WAY
            or np.count_nonzero(v < 0) < SLIDING_MAP_EACH_WAY or v.size < SLIDING_MAP_MIN):
        raise BadInput(f"need at least {SLIDING_MAP_MIN} holds, {SLIDING_MAP_EACH_WAY} each way")
    e = np.zeros_like(v) if dip is None else np.exp(-(v / dip[1]) ** 2)
    y = f - (0.0 if dip is None else dip[0]) * np.sign(v) * e
    x = np.column_stack([np.sign(v) * (1.0 - e), v, np.ones_like(v)])
    w = 1.0 / f_se
    theta, *_ = np.linalg.lstsq(x * w[:, None], y * w, rcond=None)
    r = y - x @ theta
    dof = v.size - 3
    chi2 = float((r * w) @ (r * w))
    cov3 = np.linalg.pinv((x * w[:, None]).T @ (x * w[:, None]))
    t = t975(dof)
    sd = np.sqrt(np.maximum(np.diag(cov3), 0.0))
    fc, sigma2, load = (float(q) for q in theta)
    v_slow = float(np.min(np.abs(v)))
    value = {"fc": fc, "fs": fc, "vs": 0.1 * v_slow, "sigma2": sigma2}
    ci = {"fc": (fc - t * sd[0], fc + t * sd[0]), "fs": (fc - t * sd[0], fc + t * sd[0]),
          "vs": (0.0, v_slow), "sigma2": (sigma2 - t * sd[1], sigma2 + t * sd[1])}
    if dip is not None:
        value.update(fs=float(dip[0]), vs=float(dip[1]))
        ci.update(fs=(float(dip[0]), float(dip[0])), vs=(float(dip[1]), float(dip[1])))
    load_ci = (load - t * sd[2], load + t * sd[2])
    # the covariance of (f_m, f_M - f_m, sigma2, load, log v_s): the dip's
    # entries 0 (no hold sees it)
    cov = np.zeros((5, 5))
    idx = [0, 2, 3]
    cov[np.ix_(idx, idx)] = cov3
    notes = _sliding_notes(fc, sigma2, ci["sigma2"], load, sd[2], load_ci)
    if dof > 0 and chi2 > dof + 3.1 * math.sqrt(2.0 * dof):
        notes.append(f"chi^2 {chi2:.4g} for {dof} degrees of freedom (the holds' own "
                     f"errors; p < 0.001): the sliding force is not the model's "
                     f"f_m + sigma2 v")
    rms = math.sqrt(float(r @ r) / max(dof, 1))
    return StaticFit(value, ci, rms, load, load_ci, not notes, notes, cov)


def _runs_z(v: np.ndarray, r: np.ndarray) -> float:
    """Wald-Wolfowitz runs test of the residuals' signs along the speed, each
    direction its own sequence (ordered by |v|), the two pooled: z of the
    number of runs against its mean and variance for signs in random order.
    Noise gives z near 0; a systematic misfit of the curve's shape gives few,
    long runs, z well below 0.  0 when a sequence has a single sign kind."""
    runs = mean = var = 0.0
    for side in (v > 0, v < 0):
        sg = np.sign(r[side][np.argsort(np.abs(v[side]))])
        sg = sg[sg != 0]
        n1 = float(np.count_nonzero(sg > 0))
        n2 = float(np.count_nonzero(sg < 0))
        n = n1 + n2
        if n1 == 0 or n2 == 0:
            continue
        runs += 1.0 + float(np.count_nonzero(sg[1:] != sg[:-1]))
        mean += 1.0 + 2.0 * n1 * n2 / n
        var += 2.0 * n1 * n2 * (2.0 * n1 * n2 - n) / (n * n * (n - 1.0))
    return (runs - mean) / math.sqrt(var) if var > 0 else 0.0


def stribeck_force(v: np.ndarray, fc: float, fs: float, vs: float, sigma2: float,
                   delta: float = 2.0, load: float = 0.0) -> np.ndarray:
    """The steady force of a hold at v: f_ss(v) of eq. (23) with exponent
    delta, plus sigma2 v and a constant load (what the drive's force must
    overcome)."""
    v = np.asarray(v, dtype=float)
    return np.sign(v) * (fc + (fs - fc) * np.exp(-np.abs(v / vs) ** delta)) + sigma2 * v + load


# ---- the command line --------------------------------------------------------------

def add_plan_arguments(p: argparse.ArgumentParser) -> None:
    """The plan's options (plan and run take the same)."""
    p.add_argument("--travel", required=True, metavar="MIN:MAX",
                   help="travel [m] the axis may use, e.g. -0.25:0.25")
    p.add_argument("--force-max", type=float, required=True, help="force limit [N]")
    p.add_argument("--v-max", type=float, required=True, help="velocity limit [m/s]")
    p.add_argument("--a-max", type=float, default=10.0,
                   help="acceleration [m/s^2] (10; the run lowers it to what half the force "
                        "left over the friction gives the mass the probe finds)")
    p.add_argument("--budget", type=float, default=120.0, help="axis time budget [s] (120)")
    p.add_argument("--speeds", type=int, default=12, help="hold speeds (12)")
    p.add_argument("--v-min", type=float, default=1.0e-3,
                   help="the slowest hold [m/s] (1e-3: slower holds seldom slide steadily "
                        "under a velocity loop)")
    p.add_argument("--settle", type=float, default=2.0e-3,
                   help="distance a hold moves before its steady part [m] (2e-3: beyond "
                        "the pre-sliding range)")
    p.add_argument("--margin", type=float, default=None,
                   help="distance kept from each end of the travel [m] (5 %% of the "
                        "travel, at least 0.01: the drive brakes for a limit a stopping "
                        "distance and the loop's lag ahead of it)")


def build_parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    pp = sub.add_parser("plan", help="print the experiment for the given limits")
    add_plan_arguments(pp)
    pp.add_argument("--json", action="store_true", help="the plan as JSON")
    pp.add_argument("--scenario-csv", type=Path, default=None, metavar="FILE",
                    help="also write the velocity set-points as an epac-sil scenario "
                         "(t,vd,vd_dot; --scenario file:FILE --mode pi)")
    pp.add_argument("--rate", type=float, default=1000.0,
                    help="sample rate of --scenario-csv [Hz] (1000)")
    pf = sub.add_parser("fit-static", help="fit the static map to holds (CSV: v,f[,f_se])")
    pf.add_argument("holds", type=Path,
                    help="CSV with a header line and columns v [m/s], f [N] and, optionally, "
                         "f_se [N], the standard error of each hold's mean force")
    pf.add_argument("-o", "--out", type=Path, default=None, help="write the fit as JSON here")
    pl = sub.add_parser("fit", help="fit the static map and the mass to the log of a run")
    pl.add_argument("log", type=Path, help="CAN log of the run (.log candump -L, .asc, .blf)")
    pl.add_argument("-o", "--out", type=Path, default=Path("."),
                    help="folder for ident.json and stribeck.png (.)")
    pl.add_argument("--node", type=int, default=None,
                    help="the drive's node id (default: the one whose telemetry the log has)")
    pl.add_argument("--settle", type=float, default=2.0e-3,
                    help="distance a hold moves before its steady part [m] (2e-3)")
    pl.add_argument("--dbc", default=None, help="the DBC (default: the repository's)")
    from .ident_run import add_arguments
    pr = sub.add_parser("run", help="run the plan on a live drive over CAN, then fit its log")
    add_arguments(pr)
    from .ident_apply import add_arguments as apply_arguments
    pa = sub.add_parser("apply", help="write an identification (ident.json) into a drive, "
                                      "all or nothing, and save it")
    apply_arguments(pa)
    return p


def limits_from_args(args: argparse.Namespace) -> PlanLimits:
    """The PlanLimits the plan options give."""
    lo, hi = _travel(args.travel)
    margin = args.margin if args.margin is not None else max(MARGIN_REL * (hi - lo), MARGIN_MIN_M)
    return PlanLimits(lo, hi, args.force_max, args.v_max, args.a_max, args.budget, args.speeds,
                      margin, args.v_min, args.settle)


def _travel(text: str) -> tuple[float, float]:
    try:
        lo, hi = (float(q) for q in text.split(":"))
    except ValueError:
        raise BadInput(f"--travel {text!r}: expected MIN:MAX in metres") from None
    return lo, hi


def _cmd_plan(args: argparse.Namespace) -> int:
    lim = limits_from_args(args)
    lo, hi = lim.x_min_m, lim.x_max_m
    segs = make_plan(lim)
    if args.scenario_csv is not None:
        t, vd, acc = profile(segs, lim, args.rate)
        tmp = args.scenario_csv.with_name(args.scenario_csv.name + ".tmp")
        np.savetxt(tmp, np.column_stack([t, vd, acc]), delimiter=",", header="t,vd,vd_dot",
                   comments="", fmt="%.9g")
        tmp.replace(args.scenario_csv)
    if args.json:
        print(json.dumps([dataclasses.asdict(s) for s in segs], indent=2))
        return EXIT_OK
    print(f"{PROG}: {len(segs)} segments, {sum(s.duration_s for s in segs):.1f} s of axis "
          f"time, travel {lo:g} .. {hi:g} m")
    print(f"{'kind':<11} {'mode':<5} {'value':>15} {'time s':>8} {'from m':>9} {'to m':>9}")
    for s in segs:
        unit = {"hold": "m/s", "accel": "m/s^2", "move": "m/s", "probe": "m/s",
                "presliding": "f_m", "breakaway": "f_m",
                "reversal": "f_m", "creep": "F_on"}[s.kind]
        print(f"{s.kind:<11} {s.mode:<5} {s.value:>9.4g} {unit:<5} {s.duration_s:>8.2f} "
              f"{s.x_start_m:>9.4f} {s.x_end_m:>9.4f}")
    return EXIT_OK


def _cmd_fit_static(args: argparse.Namespace) -> int:
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)   # an empty file: below
            data = np.loadtxt(args.holds, delimiter=",", skiprows=1, ndmin=2)
    except (OSError, ValueError) as exc:
        raise BadInput(f"{args.holds}: {exc}") from None
    if data.size == 0:
        raise BadInput(f"{args.holds}: no holds")
    if data.shape[1] < 2:
        raise BadInput(f"{args.holds}: expected the columns v,f[,f_se]")
    fit = fit_static(data[:, 0], data[:, 1], data[:, 2] if data.shape[1] >= 3 else None)
    for k in STATIC_NAMES:
        lo, hi = fit.ci95[k]
        print(f"{k:<7} {fit.value[k]:.6g}   95 % {lo:.6g} .. {hi:.6g}")
    print(f"residual RMS {fit.rms_residual_n:.4g} N; model class "
          f"{'ok' if fit.model_class_ok else 'NOT ok'}")
    for n in fit.notes:
        print(f"  note: {n}")
    if args.out is not None:
        tmp = args.out.with_suffix(args.out.suffix + ".tmp")
        tmp.write_text(json.dumps(fit.to_json(), indent=2) + "\n")
        tmp.replace(args.out)                 # never a half-written file
    return EXIT_OK if fit.model_class_ok else EXIT_CHECK_FAILED


def report_fit(doc: dict, out: Path, drawn: bool) -> None:
    """What a fit found, on stdout: each parameter with its interval, the
    model class and every note (fit, and run at its end)."""
    from .ident_fit import PARAM_NAMES
    print(f"{PROG} fit: node {doc['node']}, {doc['holds_used']} holds used, "
          f"{doc['holds_left_out']} left out, {doc['ramps_used']} sliding stretches for the "
          f"mass, {doc['presliding_segments']} force windows")
    for k in PARAM_NAMES:
        p = doc["params"][k]
        if p["value"] is None:
            print(f"{k:<7} not identified ({p['segment']})")
        elif p["ci95"] is None:
            print(f"{k:<7} {p['value']:.6g}   (no interval)")
        else:
            print(f"{k:<7} {p['value']:.6g}   95 % {p['ci95'][0]:.6g} .. {p['ci95'][1]:.6g}")
    print(f"model class {'ok' if doc['model_class_ok'] else 'NOT ok'}")
    for n in doc["model_class_notes"] + doc["not_identified"] + doc["notes"]:
        print(f"  note: {n}")
    print(f"wrote {out / 'ident.json'}, {out / 'stribeck.png'}"
          + (f", {out / 'presliding.png'}, {out / 'oe.png'}" if drawn else ""))


def _cmd_fit(args: argparse.Namespace) -> int:
    from . import ident_fit
    from .protocol import load_dbc
    if not args.log.is_file():
        raise BadInput(f"{args.log}: no such file")
    if not (math.isfinite(args.settle) and args.settle >= 0):
        raise BadInput("--settle must be >= 0")
    doc, figs = ident_fit.fit_log(args.log, load_dbc(args.dbc), node=args.node,
                                  settle_m=args.settle)
    args.out.mkdir(parents=True, exist_ok=True)
    ident_fit.write_json(doc, args.out / "ident.json")
    ident_fit.plot_stribeck(figs, args.out / "stribeck.png")
    drawn = ident_fit.plot_presliding(figs, args.out / "presliding.png", args.out / "oe.png")
    report_fit(doc, args.out, drawn)
    return EXIT_OK if doc["model_class_ok"] else EXIT_CHECK_FAILED


def _body(args: argparse.Namespace) -> int:
    if args.cmd == "run":
        from . import ident_run
        return ident_run.run(args)
    if args.cmd == "apply":
        from . import ident_apply
        return ident_apply.apply(args)
    return {"plan": _cmd_plan, "fit-static": _cmd_fit_static, "fit": _cmd_fit}[args.cmd](args)


def run(argv: Sequence[str] | None = None) -> int:
    return run_main(PROG, build_parser, _body, argv)


def main() -> None:
    sys.exit(run())


if __name__ == "__main__":
    main()
