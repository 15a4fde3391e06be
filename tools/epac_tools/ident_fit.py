"""epac-ident fit: the model of an axis from the CAN log of an
identification run (docs/tools.md "epac-ident").

The log is read as epac-log reads it (``logplot.series_from_log``: the
drive's telemetry, the master's SetForce frames, the ParamResponses), so any
log of such a run works, whoever recorded it, and every time is put on the
drive's own clock first (``to_drive_clock``: sample k of the telemetry Seq
is k sample periods after the first, whatever stamped the log).  The
segments are found in what the log shows, not taken from the plan:

* a **hold** is a stretch of constant, non-zero v_d. Its steady part begins
  once the axis has moved ``settle_m`` at the speed (and at least
  ``HOLD_SETTLE_S``); there the force is the friction, f = f_ss(v) (+ a
  load), eq. (23). A hold counts only when the axis slid steadily: its mean
  velocity within ``HOLD_TRACK_REL`` of v_d and its force no more spread
  than ``HOLD_SPREAD`` times the steadiest hold's (a velocity loop below the
  Stribeck dip sticks and slips, and a hold slower than its pre-sliding
  range stays elastic); the others are reported, not fitted.  The holds
  give f_m, f_M, v_s and sigma2 (``fit_holds``);
* a **sliding stretch** is a stretch where the axis slides one way, out of
  the Stribeck dip (the probe, a hold's way to its speed and back, the
  acceleration segments): m (v - v_0) + c (t - t_0) = integral of
  (u - f_ss(v)) dt, one estimate of the mass per stretch (``fit_mass``);
* a **force window** is a stretch of the master's SetForce frames: the
  pre-sliding ramps, the reversal and the break-away ramps (each up to the
  onset of sliding, ``find_breakaways``).  sigma0, sigma1 and k_ba come from
  them by output error (ident_oe), with the static map and the mass fixed.

What the log cannot give is reported as not identified, with the reason.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Optional

import numpy as np

from .errors import BadInput
from . import ident
from .ident import HOLD_SETTLE_S, STATIC_NAMES, StaticFit, fit_static, stribeck_force, t975

#: every parameter ident.json names, in its order
PARAM_NAMES = ("m", "sigma0", "sigma1", "sigma2", "fc", "fs", "vs", "kba")

#: a hold counts when its mean velocity is within this fraction of v_d
HOLD_TRACK_REL = 0.05
#: ... and its force's standard deviation within this many times the
#: smallest of the holds' (the noise the loop turns into force)
HOLD_SPREAD = 4.0
#: ... and its force stationary: the slope of its batch means over the
#: steady part within this many of its standard errors (a bristle state
#: still settling, at a speed whose pre-sliding range is long, drifts)
HOLD_DRIFT_T = 3.0
#: hold-to-hold repeatability of a mean force, relative: what a hold's
#: standard error never goes below (the loop's small limit cycles in the
#: Stribeck dip bias a mean by a few 0.1 %: without this floor the
#: intervals of f_M and v_s would not cover it)
HOLD_SE_FLOOR_REL = 3.0e-3
#: ... and, in the Stribeck dip, this fraction of the bump the first fit
#: finds there, (f_M - f_m) exp(-(v/v_s)^2): a hold on the dip's slope is
#: where the loop's limit cycles and the bristles' slow settling bias the
#: mean force most
HOLD_SE_BUMP_REL = 0.03
#: the dip is seen when the slowest steady hold still has this much of the
#: Stribeck bump, exp(-(v/v_s)^2); else f_M and v_s are not identified
DIP_SEEN = 0.05
#: ... and v_s's 95 % interval spans at most this factor
DIP_VS_CI_RATIO = 4.0
#: the least steady time a hold must have to count [s]
HOLD_MIN_STEADY_S = 0.25
#: batches for a hold's standard error of the mean force (the force is
#: correlated from sample to sample; batch means are nearly independent)
HOLD_BATCHES = 10


@dataclasses.dataclass
class Hold:
    """One constant-v_d stretch: its set-point, the steady part's mean
    velocity [m/s] and mean force [N] with its standard error, where it
    lies [s], and whether it counts (else why not)."""
    vd: float
    v: float
    f: float
    f_se: float
    f_sd: float
    t0: float
    t1: float
    used: bool = True
    why: str = ""
    drift_n: float = 0.0        # the force's change over the steady part [N]


#: a log-time gap between two samples longer than this many sample periods
#: may hide a wrap of the 8-bit Seq: its count of samples is taken from
#: the gap's length instead
SEQ_WRAP_GUARD = 200


def sample_period_s(s: dict, telemetry_id: int, dt_id: int) -> list[tuple[float, float]]:
    """The drive's telemetry sample period [s] in force from each time on
    [(t, period)], from the log's ParamResponses of telemetry_hz and dt
    (round(1 / (telemetry_hz dt)) control ticks of dt, as the drive
    decimates: docs/protocol.md); [] when the log has neither."""
    hz = dt = None
    out: list[tuple[float, float]] = []
    for t, pid, value in s.get("params", []):
        if pid == telemetry_id:
            hz = value
        elif pid == dt_id:
            dt = value
        else:
            continue
        if hz is not None and dt is not None and hz > 0.0 and dt > 0.0:
            out.append((t, max(round(1.0 / (hz * dt)), 1) * dt))
    return out


def to_drive_clock(s: dict, periods: list[tuple[float, float]]) -> tuple[dict, float]:
    """The series with every time on the drive's clock, and how fast that
    clock ran against the log's (a live SIL's --rtf; 1 for a drive).

    A log is stamped by whoever recorded it (the wall clock, a SIL's time),
    with the bus's jitter; the drive numbers its samples (telemetry Seq) at
    a known period, so sample k after the first lies k periods later on
    the drive's clock.  Each TelemetryA's time becomes the first sample's
    plus its count of periods, and every other time of the log (the B and D
    frames of the same samples, the master's SetForce frames, the states)
    is carried over by interpolation between them.  Without periods (a log
    without the ParamResponses) the series is returned as it is, rate 1."""
    tA, seq = s["tA"], s.get("seqA", np.zeros(0))
    if not periods or tA.size < 3 or seq.size != tA.size:
        return s, 1.0
    pt = np.array([p[0] for p in periods])
    pv = np.array([p[1] for p in periods])
    # the period of the step to sample i: the last response before it, or,
    # before the first response, the first one's (the read before a write)
    k = np.searchsorted(pt, tA[1:], side="right") - 1
    period = pv[np.maximum(k, 0)]
    step = (np.diff(seq.astype(np.int64)) % 256).astype(float)
    dt_log = np.diff(tA)
    ok = step > 0
    rate = float(np.sum(step[ok] * period[ok]) / max(np.sum(dt_log[ok]), 1e-12))
    if not (math.isfinite(rate) and rate > 0.0):
        return s, 1.0
    long = dt_log * rate > SEQ_WRAP_GUARD * period
    step[long] = np.round(dt_log[long] * rate / period[long])
    t_drive = float(tA[0]) * rate + np.concatenate([[0.0], np.cumsum(step * period)])
    # strictly increasing log times for the interpolation (frames of one
    # batch can share a stamp)
    order = np.concatenate([[True], np.diff(tA) > 0])
    xp, fp = tA[order], t_drive[order]

    def carry(t):
        t = np.asarray(t, dtype=float)
        inside = np.interp(t, xp, fp)
        # beyond the telemetry: the clock's rate from its ends
        return np.where(t < xp[0], fp[0] + (t - xp[0]) * rate,
                        np.where(t > xp[-1], fp[-1] + (t - xp[-1]) * rate, inside))

    step_period = np.concatenate([[period[0]], period])

    def by_seq(t, q):
        # the A frame of the same sample: the nearest in log time, moved
        # by the difference of the Seqs (frames sent in one batch can share
        # a stamp, so the time alone may pick a neighbour)
        i = np.clip(np.searchsorted(tA, t), 0, tA.size - 1)
        delta = (q.astype(np.int64) - seq[i].astype(np.int64) + 128) % 256 - 128
        return t_drive[i] + delta * step_period[i]

    out = dict(s)
    out["tA"] = t_drive
    for key, seq_key in (("tB", "seqB"), ("tC", None), ("tD", "seqD"), ("tF", None)):
        if key not in s or not np.size(s[key]):
            continue
        q = s.get(seq_key) if seq_key else None
        out[key] = by_seq(s[key], q) if q is not None and np.size(q) == np.size(s[key]) \
            else carry(s[key])
    out["states"] = [(float(carry(t)), st) for t, st in s.get("states", [])]
    out["params"] = [(float(carry(t)), pid, v) for t, pid, v in s.get("params", [])]
    if s.get("t_last") is not None:
        out["t_last"] = float(carry(s["t_last"]))
    return out, rate


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) index pairs of the True runs of mask."""
    if mask.size == 0:
        return []
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def _at(t_src: np.ndarray, x: np.ndarray, t: np.ndarray) -> np.ndarray:
    """x sampled at the times t (samples of one telemetry Seq share a time)."""
    if t_src.size == 0:
        return np.full(t.shape, np.nan)
    return np.interp(t, t_src, x)


def find_holds(s: dict, settle_m: float = 2.0e-3) -> list[Hold]:
    """The holds of a series (``logplot.series_from_log``), each judged."""
    t, vd, v = s["tA"], s["vd"], s["v"]
    if t.size < 2:
        return []
    # Vd is quantised (1e-5 m/s in the DBC): constant means equal codes
    const = np.concatenate([[False], np.diff(vd) == 0.0]) & (vd != 0.0)
    holds: list[Hold] = []
    for a, b in _runs(const):
        a = max(a - 1, 0)                  # the first sample of the speed
        target = float(vd[a])
        t_start = float(t[a]) + max(HOLD_SETTLE_S, settle_m / abs(target))
        t_end = float(t[b - 1])
        if t_end - t_start < HOLD_MIN_STEADY_S:
            continue
        win = (t >= t_start) & (t <= t_end)
        uw = (s["tB"] >= t_start) & (s["tB"] <= t_end)
        u = s["u"][uw]
        if u.size < 2 * HOLD_BATCHES:
            continue
        batches = np.array_split(u, HOLD_BATCHES)
        means = np.array([q.mean() for q in batches])
        h = Hold(target, float(v[win].mean()), float(u.mean()),
                 float(means.std(ddof=1) / math.sqrt(HOLD_BATCHES)), float(u.std()),
                 t_start, t_end)
        # drift: the batch means' slope against its standard error
        k = np.arange(HOLD_BATCHES, dtype=float) - 0.5 * (HOLD_BATCHES - 1)
        slope = float(k @ means / (k @ k))
        res = means - means.mean() - slope * k
        se_slope = math.sqrt(float(res @ res) / (HOLD_BATCHES - 2) / float(k @ k))
        h.drift_n = slope * HOLD_BATCHES
        if abs(slope) > HOLD_DRIFT_T * max(se_slope, 1e-12):
            h.used, h.why = False, (f"force still drifting ({slope * HOLD_BATCHES:+.3g} N over "
                                    f"the steady part, t = {slope / max(se_slope, 1e-12):.1f}): "
                                    f"not settled")
        holds.append(h)
    for h in holds:
        if h.used and abs(h.v - h.vd) > HOLD_TRACK_REL * abs(h.vd):
            h.used, h.why = False, (f"mean velocity {h.v:.4g} m/s is "
                                    f"{abs(h.v / h.vd - 1.0) * 100:.0f} % off its set-point: "
                                    f"not a steady slide (stick-slip or pre-sliding)")
    steady = [h for h in holds if h.used]
    if steady:
        # the steadiest spread of the holds that slid at their speed (a
        # hold of one repeated value, as a stalled drive sends, has none:
        # the floor stays above 0)
        floor = max(min(h.f_sd for h in steady), 1e-6)
        for h in steady:
            if h.f_sd > HOLD_SPREAD * floor:
                h.used, h.why = False, (f"force spread {h.f_sd:.3g} N, {h.f_sd / floor:.1f}x "
                                        f"the steadiest hold's: stick-slip")
    return holds


#: the probe's samples count for its mass where the axis slides faster
#: than this fraction of the probe's speed (away from the reversals, where
#: the bristles deflect and the friction is not a function of v)
PROBE_SLIDE_REL = 0.2
#: ... and it needs this many of them
PROBE_MIN_SAMPLES = 20


@dataclasses.dataclass
class ProbeFit:
    """The mass probe's estimate: m [kg] with its standard error, the
    samples it rests on, and why there is none (no motion)."""
    m: float
    m_se: float
    samples: int
    why: str = ""
    friction_n: float = math.nan     # the largest stretch's friction [N]


def probe_mass(s: dict, t0: float, t1: float, v_probe: float) -> ProbeFit:
    """m by least squares over a probe's sliding stretches (t0..t1 on the
    series' clock), in the integral form that needs no derivative of the
    noisy velocity: over a stretch of one direction from its first sample,
    m (v - v_0) + f_r (t - t_0) + sigma2 (x - x_0) = integral of u dt,
    with f_r the stretch's own friction at rest of the Stribeck dip (f_m
    sgn v, plus a load) and x the integral of v.  The probe runs in the PI
    mode with whatever model mass the loop has, so it tracks well or not;
    the regression uses what the axis did, not what it was asked to do.
    Returns m = NaN (with why) when the axis barely slid."""
    t, v = s["tA"], s["v"]
    win = (t >= t0) & (t <= t1)
    tw, vw = t[win], v[win]
    if tw.size < PROBE_MIN_SAMPLES:
        return ProbeFit(math.nan, math.nan, 0, f"{tw.size} samples in the probe")
    uw = _at(s["tB"], s["u"], tw)
    slide = np.abs(vw) > PROBE_SLIDE_REL * abs(v_probe)
    n = int(np.count_nonzero(slide))
    runs = [(a, b) for a, b in _runs(slide) if b - a >= 5]
    if n < PROBE_MIN_SAMPLES or not runs:
        return ProbeFit(math.nan, math.nan, n,
                        f"the axis slid faster than {PROBE_SLIDE_REL * abs(v_probe):.3g} m/s "
                        f"in {n} samples: no motion to weigh")
    rows, rhs = [], []
    for j, (a, b) in enumerate(runs):
        tt, vv, uu = tw[a:b] - tw[a], vw[a:b], uw[a:b]
        dt = np.diff(tt)
        iu = np.concatenate([[0.0], np.cumsum(0.5 * (uu[1:] + uu[:-1]) * dt)])
        ix = np.concatenate([[0.0], np.cumsum(0.5 * (vv[1:] + vv[:-1]) * dt)])
        cols = np.zeros((tt.size, 2 + len(runs)))
        cols[:, 0] = vv - vv[0]
        cols[:, 1] = ix
        cols[:, 2 + j] = tt
        rows.append(cols[1:])
        rhs.append(iu[1:])
    X, y = np.vstack(rows), np.concatenate(rhs)
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    r = y - X @ coef
    dof = max(y.size - X.shape[1], 1)
    # the cumulative residuals are correlated along each stretch: the
    # error is judged as if each stretch gave a few independent samples
    cov = float(r @ r) / dof * np.linalg.pinv(X.T @ X) * (y.size / max(len(runs) * 4, 1))
    m = float(coef[0])
    se = math.sqrt(max(float(cov[0, 0]), 0.0))
    friction = float(np.max(np.abs(coef[2:])))
    if not m > 0.0:
        return ProbeFit(math.nan, se, n, f"the regression gave m = {m:.3g} kg")
    return ProbeFit(m, se, n, friction_n=friction)


#: a sliding stretch counts for the mass when the axis slides one way
#: faster than SLIDE_VS_MULT v_s and SLIDE_MIN_M_PER_S throughout (out of
#: the Stribeck dip and the pre-sliding range: there the friction lags
#: eq. (23)'s), for SLIDE_MIN_SAMPLES samples, and changes its speed by
#: SLIDE_MIN_DV_REL of the largest change of any stretch
SLIDE_VS_MULT = 3.0
SLIDE_MIN_M_PER_S = 0.01
SLIDE_MIN_SAMPLES = 8
SLIDE_MIN_DV_REL = 0.2
#: ... from where it has moved this many pre-sliding ranges (f_M / sigma0),
#: at least SLIDE_SETTLE_MIN_M [m]
SLIDE_SETTLE_RANGES = 5.0
SLIDE_SETTLE_MIN_M = 1.0e-4


def sliding_stretches(s: dict, fit: StaticFit, settle_m: float = 2.0e-3,
                      v_min: float = 0.0, use_vs: bool = True) -> list[tuple[int, int]]:
    """[a, b) sample ranges of TelemetryA where the axis slides one way
    (see SLIDE_VS_MULT, unless use_vs is False; and faster than v_min
    [m/s]), from where it has moved settle_m (the bristles settled: before
    that the friction lags eq. (23)'s)."""
    t, v = s["tA"], s["v"]
    vs = fit.value["vs"] if math.isfinite(fit.value["vs"]) and use_vs else 0.0
    thr = max(SLIDE_VS_MULT * vs, SLIDE_MIN_M_PER_S, v_min)
    out = []
    for sign in (1.0, -1.0):
        for a, b in _runs(sign * v > thr):
            x = np.concatenate([[0.0], np.cumsum(np.abs(0.5 * (v[a + 1:b] + v[a:b - 1]))
                                                 * np.diff(t[a:b]))])
            a2 = a + int(np.searchsorted(x, settle_m))
            if b - a2 >= SLIDE_MIN_SAMPLES:
                out.append((a2, b))
    return sorted(out)


def fit_mass(s: dict, fit: StaticFit, settle_m: float = 2.0e-3, v_min: float = 0.0,
             use_vs: bool = True) -> tuple[float, tuple, list[float], list[str]]:
    """m from every sliding stretch of the log (the probe, the holds' way
    to their speed and back, the acceleration segments), each in the
    integral form m (v - v_0) + c (t - t_0) = integral of (u - f_ss(v)) dt
    with the fitted static map f_ss (eq. (23), a load) and the stretch's own
    offset c (what the map misses at its speed); no derivative of the noisy
    velocity, and whatever the loop did (the regression takes what the axis
    did).  The estimates weigh by the square of their speed change (an error
    df of the map puts about df T / dv into one); the mean's 95 % interval
    from their spread (Student's t) and the map's own uncertainty carried
    through (the stretches share one map: it does not average out).
    Returns (m, ci95, the estimates, notes)."""
    notes: list[str] = []
    tA, v = s["tA"], s["v"]
    u_at = _at(s["tB"], s["u"], tA)
    stretches = sliding_stretches(s, fit, settle_m, v_min, use_vs)
    cand = []
    for a, b in stretches:
        dv = float(np.ptp(v[a:b]))
        cand.append((a, b, dv))
    big = max((c[2] for c in cand), default=0.0)
    est, weights, grads = [], [], []
    val = fit.value
    for a, b, dv in cand:
        if dv < SLIDE_MIN_DV_REL * big or dv <= 0.0:
            continue
        tt, vv, uu = tA[a:b], v[a:b], u_at[a:b]
        f = stribeck_force(vv, val["fc"], val["fs"], val["vs"], val["sigma2"],
                           load=fit.load_n)

        def cumint(y):
            return np.concatenate([[0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(tt))])

        X = np.column_stack([vv - vv[0], tt - tt[0]])[1:]
        pinv = np.linalg.pinv(X)
        coef = pinv @ cumint(uu - f)[1:]
        m_j = float(coef[0])
        est.append(m_j)
        weights.append(dv * dv)
        # d m_j / d (f_m, f_M - f_m, sigma2, load, log v_s)
        sg = np.sign(vv)
        e = np.exp(-(vv / val["vs"]) ** 2)
        dfs = val["fs"] - val["fc"]
        cols = [sg, sg * e, vv, np.ones_like(vv), dfs * sg * e * 2.0 * (vv / val["vs"]) ** 2]
        grads.append([-float((pinv @ cumint(c)[1:])[0]) for c in cols])
    if len(est) < 2:
        notes.append(f"{len(est)} sliding stretch(es) with a change of speed: the mass needs "
                     f"two for its interval")
        return (est[0] if est else math.nan), (math.nan, math.nan), est, notes
    e, w = np.array(est), np.array(weights)
    # a stretch whose speed changes at one rate throughout cannot tell the
    # mass from its offset (v - v_0 and t - t_0 in proportion): its
    # estimate is anything; such outliers (MASS_OUTLIER_MADS robust
    # standard deviations off the median) are left out
    med = float(np.median(e))
    mad = 1.4826 * float(np.median(np.abs(e - med)))
    keep = np.abs(e - med) <= max(MASS_OUTLIER_MADS * mad, MASS_OUTLIER_MIN_REL * abs(med))
    if np.count_nonzero(keep) >= 2 and not np.all(keep):
        notes_out = [f"{np.count_nonzero(~keep)} sliding stretch(es) left out of the mass: "
                     f"{', '.join(f'{q:.4g}' for q in e[~keep])} kg against the median "
                     f"{med:.4g} kg"]
        e, w = e[keep], w[keep]
        grads = [g for g, k in zip(grads, keep) if k]
    else:
        notes_out = []
    w = w / w.sum()
    m = float(w @ e)
    n_eff = 1.0 / float(w @ w)
    var = float(w @ (e - m) ** 2) * n_eff / max(n_eff - 1.0, 1.0)
    if fit.cov is not None:
        g = w @ np.array(grads)
        var_map = float(g @ fit.cov @ g)
    else:
        var_map = 0.0
    half = t975(max(int(round(n_eff)) - 1, 1)) * math.sqrt(var / n_eff + var_map)
    if np.any(e <= 0):
        notes.append("a sliding stretch gave a mass <= 0: the force is not the model's "
                     "m dv/dt + f_ss(v)")
    return m, (m - half, m + half), est, notes + notes_out


#: the mass's outliers: further than this many robust standard deviations
#: (1.4826 MAD) from the median of the stretches' estimates, and than this
#: fraction of it
MASS_OUTLIER_MADS = 5.0
MASS_OUTLIER_MIN_REL = 0.05


#: SetForce frames further apart than this [s] belong to different runs of
#: the force mode
FORCE_GAP_S = 0.1


def force_windows(t: np.ndarray, f: np.ndarray,
                  rate: np.ndarray | None = None) -> list[tuple[float, float]]:
    """The time windows [s, on the series' clock] of the force segments:
    stretches of the master's SetForce frames (times t, forces f and the
    rates the drive ramps to them at: the series' tF, force, force_rate),
    split where the force set-point comes back to 0 at once (each segment
    starts and ends at rest at 0 N; a frame asking for 0 N at a rate is a
    ramp down inside the segment)."""
    if t.size == 0:
        return []
    windows = []
    start = 0
    for i in range(1, t.size + 1):
        gap = i == t.size or t[i] - t[i - 1] > FORCE_GAP_S
        # a segment ends where the set-point is back at 0 after being off it
        back = (i < t.size and f[i] == 0.0 and (rate is None or rate[i] == 0.0)
                and np.any(f[start:i] != 0.0))
        if gap or back:
            nz = np.flatnonzero(f[start:i] != 0.0)
            if nz.size:
                # from the last 0 N before the force leaves it (frames at 0 N
                # before that are the drive settling, not the segment)
                first = start + max(int(nz[0]) - 1, 0)
                windows.append((float(t[first]), float(t[i - 1])))
            start = i
    return windows


#: the onset of sliding in a force window: the first speed above this [m/s]
#: (pre-sliding creeps at the ramp's rate over sigma0, under 1 cm/s at the
#: softest bristles of the model class)
ONSET_V = 0.02
#: the output-error fit takes a break-away ramp up to this long before the
#: onset [s]: the elastic and the plastic pre-sliding, not the slip (an
#: open-loop simulation of a slip diverges from the axis within samples)
ONSET_BEFORE_S = 0.01


@dataclasses.dataclass
class Breakaway:
    """A force window in which the axis slid: when [s] and at what force
    [N, signed] (the force set-point, the drive's U, at the onset)."""
    t0: float
    t_onset: float
    force_n: float
    rate_n_per_s: float


def find_breakaways(s: dict, windows) -> list[Breakaway]:
    """The force windows in which the axis slid (ONSET_V), each with the
    force at the onset of sliding and the rate the force rose at."""
    out = []
    for t0, t1 in windows:
        inside = (s["tA"] >= t0) & (s["tA"] <= t1)
        idx = np.flatnonzero(inside & (np.abs(s["v"]) > ONSET_V))
        if idx.size == 0:
            continue
        t_on = float(s["tA"][idx[0]])
        # the rate of the drive's own force (the frames of a ramp the drive
        # runs all ask for its end)
        rise = (s["tB"] >= t0) & (s["tB"] <= t_on)
        rate = abs(float(np.polyfit(s["tB"][rise], s["u"][rise], 1)[0])) \
            if np.count_nonzero(rise) > 2 else 0.0
        out.append(Breakaway(t0, t_on, float(_at(s["tB"], s["u"], np.array([t_on]))[0]), rate))
    return out


def _slew(f0: float, target: float, rate: float, tick: float, n: int) -> np.ndarray:
    """n ticks of the drive's force set-point from f0 toward target at rate
    [N/s] (0: at once): the force mode's law (epac_app.h)."""
    if not rate > 0.0:
        return np.full(n, target)
    k = np.arange(1, n + 1, dtype=float)
    step = rate * tick
    return np.where(target >= f0, np.minimum(f0 + step * k, target),
                    np.maximum(f0 - step * k, target))


def tick_forces(tb: np.ndarray, ub: np.ndarray, every: int, tf: np.ndarray,
                ff: np.ndarray, tick: float, frate: np.ndarray | None = None) -> np.ndarray:
    """The force [N] of every control tick from the first telemetry sample
    tb[0] to the last (every ticks a sample), from the samples' forces ub
    (the drive's U at tb, on the drive's clock) and the master's set-points
    ff at tf with the rates frate [N/s] the drive ramps to them at (0 or
    None, as in protocol 6's frames: at once).  Where two samples differ,
    the drive's law runs from the earlier sample's force with the set-point
    in force there; where the frames show another set-point coming inside
    the bracket, from the tick whose ramp lands nearest the later sample
    (a frame's time carries the bus's jitter).  Without rates the mode
    holds each set-point until the next (a staircase): the step is taken
    at the set-point's frame (the first tick after it, held inside the
    samples' bracket), or, without a frame of that value there, at the
    bracket's middle."""
    n = tb.size
    u = np.repeat(ub[:-1], every)
    u = np.concatenate([u, ub[-1:]])
    scale = max(float(np.max(np.abs(ub))), 1e-9)
    rated = frate is not None and tf.size > 0 and bool(np.any(frate > 0.0))

    def command_at(t: float) -> tuple[float, float] | None:
        last = int(np.searchsorted(tf, t, side="right")) - 1
        return (float(ff[last]), float(frate[last])) if last >= 0 else None

    for k in np.flatnonzero(ub[1:] != ub[:-1]):
        lo, hi = tb[k], tb[k + 1]
        if rated:
            old, new = command_at(lo), command_at(hi + tick)
            if old is not None and new is not None:
                if new == old:
                    u[k * every + 1:(k + 1) * every] = _slew(float(ub[k]), *old, tick, every)[:-1]
                    continue
                # the frame's own tick breaks a tie (a step lands anywhere)
                a0 = int(np.searchsorted(tf, lo - tick, side="right"))
                a1 = int(np.searchsorted(tf, hi + tick, side="right"))
                came = a0 + np.flatnonzero((ff[a0:a1] == new[0]) & (frate[a0:a1] == new[1]))
                j_frame = int(np.clip(math.ceil((tf[came[0]] - lo) / tick - 1e-6), 1, every)) \
                    if came.size else (every + 1) // 2
                best, best_key = None, (math.inf, math.inf)
                for j in range(1, every + 1):
                    a = _slew(float(ub[k]), *old, tick, j - 1)
                    b = _slew(float(a[-1]) if a.size else float(ub[k]), *new, tick,
                              every - j + 1)
                    trial = np.concatenate([a, b])
                    key = (round(abs(float(trial[-1]) - float(ub[k + 1])), 9), abs(j - j_frame))
                    if key < best_key:
                        best, best_key = trial, key
                u[k * every + 1:(k + 1) * every] = best[:-1]
                continue
        near = np.flatnonzero((tf > lo - (hi - lo)) & (tf <= hi + tick))
        j = (every + 1) // 2
        if near.size:
            best = near[np.argmin(np.abs(ff[near] - ub[k + 1]))]
            if abs(ff[best] - ub[k + 1]) <= 1e-3 * scale:
                j = int(np.clip(math.ceil((tf[best] - lo) / tick - 1e-6), 1, every))
        u[k * every + j:(k + 1) * every] = ub[k + 1]
    return u[:(n - 1) * every + 1]


def ticks_per_sample(dt: float, tick: float | None) -> int:
    """How many control ticks of tick [s] one telemetry sample of dt [s]
    spans; 1 without the tick or where dt is not a whole number of them."""
    if tick is None or not tick > 0.0:
        return 1
    every = max(int(round(dt / tick)), 1)
    return every if abs(every * tick - dt) <= 1e-3 * dt else 1


def window_forces(s: dict, t0: float, t1: float, dt: float, tick: float | None):
    """The forces of a force window [t0, t1] as the model is to integrate
    them: (u [N], their period [s], ticks a sample, the sample indices of
    the window in s["tB"], or None).  With the drive's tick, of which the
    telemetry's period dt is a whole number, one force a tick
    (``tick_forces``) from the last sample at or before t0 (at rest, at
    the force before the window: a sample just after the start can hold
    the first set-point already, its deflection not yet); else (or across
    a gap in the telemetry) the samples' forces interpolated on a grid of
    dt from t0 (held over a sample's period, they lag the drive's by half
    one, as much as a stiff axis's bristle damping delays the position,
    and a stiff plant's slip is not followed)."""
    every = ticks_per_sample(dt, tick)
    if every > 1:
        first = max(int(np.searchsorted(s["tB"], t0, side="right")) - 1, 0)
        ib = first + np.flatnonzero(s["tB"][first:] <= t1)
        if ib.size >= 2 and not np.any(np.abs(np.diff(s["tB"][ib]) - dt) > 0.25 * tick):
            u = tick_forces(s["tB"][ib], s["u"][ib], every, s["tF"], s["force"], tick,
                            s.get("force_rate"))
            return u, tick, every, ib
    grid = np.arange(t0, t1, dt)
    return np.interp(grid, s["tB"], s["u"]), dt, 1, None


def presliding_segments(s: dict, windows, dt: float, tick: float | None = None):
    """ident_oe segments of the windows: the applied force (TelemetryB's U,
    ``window_forces``) and the position (TelemetryD's, from the window's
    start) at the telemetry's samples, dt [s] apart."""
    from .ident_oe import Segment
    out = []
    pos_ok = np.isfinite(s["pos"])
    for t0, t1 in windows:
        inside = (s["tD"] >= t0 - dt) & (s["tD"] <= t1 + dt) & pos_ok
        if np.count_nonzero(inside) < 50:
            continue
        u, step, every, ib = window_forces(s, t0, t1, dt, tick)
        t_x = s["tB"][ib] if ib is not None else np.arange(t0, t1, dt)
        if t_x.size < 50:
            continue
        x = np.interp(t_x, s["tD"][inside], s["pos"][inside])
        out.append(Segment(u, x - x[0], step, every))
    return out


#: f_M's interval from the onsets, at least this fraction each side
ONSET_FS_CI_FLOOR_REL = 5.0e-3
#: sigma0's interval, at least this fraction each side: the output error
#: knows the drive's forces between the telemetry's samples (a live SIL at
#: --rtf 10 logs one sample in five ticks) only from the master's frames
#: (``tick_forces``), and a log without the tick only as the samples'
#: forces interpolated; measured bias of the latter up to 0.4 %
SIGMA0_CI_FLOOR_REL = 1.0e-2


def _floor_sigma0(params: dict) -> None:
    p = params["sigma0"]
    if p["value"] is not None and p["ci95"] is not None:
        v = p["value"]
        p["ci95"] = [min(p["ci95"][0], v * (1.0 - SIGMA0_CI_FLOOR_REL)),
                     max(p["ci95"][1], v * (1.0 + SIGMA0_CI_FLOOR_REL))]
#: a force window that did not slide but rose above this multiple of f_m
#: is a creep ramp that ran out of time: an onset above its peak
CENSORED_ABOVE_FC = 1.05
#: the rate a ramp is carried on at past its onset: its rise over the last
#: this long [s] (at least 5 samples)
RAMP_RATE_S = 0.05


def breakaway_ramps(s: dict, windows, bks: list[Breakaway], fc: float, dt: float,
                    tick: float | None = None):
    """ident_oe ramps of the force windows that slid (up to their onset)
    and of those that rose above CENSORED_ABOVE_FC f_m without sliding (up
    to their peak, censored), the force (TelemetryB's U) from the window's
    start as ``window_forces`` gives it (one a tick where the log tells
    the tick: on a stiff plant a force held over a sample's period does
    not slide where the drive's did)."""
    from .ident_oe import Ramp
    onset = {b.t0: b for b in bks}
    out = []
    for t0, t1 in windows:
        u, step, every, ib = window_forces(s, t0, t1, dt, tick)
        if u.size < 10 * every:
            continue
        start = float(s["tB"][ib[0]]) if ib is not None else t0
        b = onset.get(t0)
        if b is not None:
            n_on = int(round((b.t_onset - start) / step))
            censored = False
        else:
            n_on = int(np.argmax(np.abs(u)))
            censored = True
            if not abs(u[n_on]) > CENSORED_ABOVE_FC * fc:
                continue
        if not 5 * every <= n_on < u.size:
            continue
        k = max(5 * every, int(round(RAMP_RATE_S / step)))
        k = min(k, n_on)
        rate = (u[n_on] - u[n_on - k]) / (k * step)
        if not rate * u[n_on] > 0:
            continue
        if censored:
            out.append(Ramp(u[:n_on + 1], step, n_on, float(u[n_on]), float(rate), True,
                            seen_dt=dt))
        else:
            out.append(Ramp.from_measured(u, step, n_on, float(rate), seen_dt=dt))
    return out


def full_map(used: list[Hold]) -> bool:
    """Enough holds for the whole static map: 8, three each way."""
    v = np.array([h.v for h in used])
    return len(used) >= 8 and np.count_nonzero(v > 0) >= 3 and np.count_nonzero(v < 0) >= 3


def static_map(used: list[Hold]) -> StaticFit:
    """The static map of the steady holds: the whole (fit_holds) with 8 or
    more, three each way; else its part beyond the dip
    (ident.fit_static_sliding: f_m, sigma2), f_M and v_s left to the
    break-away ramps; BadInput with fewer."""
    if full_map(used):
        return fit_holds(used)
    try:
        return static_map_beyond_dip(used)
    except BadInput as exc:
        raise BadInput(f"at least 8, three each way, are needed for the static map, or "
                       f"{ident.SLIDING_MAP_MIN}, {ident.SLIDING_MAP_EACH_WAY} each way, for "
                       f"its part beyond the dip ({exc.message})") from None


def beyond_dip_if_no_friction(used: list[Hold], fit: StaticFit) -> tuple[StaticFit, str]:
    """The whole map (fit) kept unless its f_m is <= 0: then it traded f_m
    against a bump and a sigma2 that no hold bounds (slow holds whose mean
    force lies below f_m, a heavy axis's stick-slip at 1 mm/s, read as a dip
    upside down), and the map beyond the dip is what the holds show; with
    the note that says so (else '')."""
    if not full_map(used) or fit.value["fc"] > 0.0:
        return fit, ""
    note = (f"the whole static map gave f_m {fit.value['fc']:.4g} N, f_M "
            f"{fit.value['fs']:.4g} N, v_s {fit.value['vs']:.3g} m/s, sigma2 "
            f"{fit.value['sigma2']:.4g} N s/m (no friction at f_m <= 0): the map beyond "
            f"the dip instead")
    return static_map_beyond_dip(used), note


def static_map_beyond_dip(used: list[Hold]) -> StaticFit:
    """The static map's part beyond the dip (ident.fit_static_sliding) of
    the steady holds, weighed as fit_holds weighs."""
    return ident.fit_static_sliding(
        np.array([h.v for h in used]), np.array([h.f for h in used]),
        np.array([math.hypot(h.f_se, HOLD_SE_FLOOR_REL * abs(h.f)) for h in used]))


def fit_holds(used: list[Hold]) -> StaticFit:
    """The static map of the steady holds: each weighed by its standard
    error, never below HOLD_SE_FLOOR_REL of its force, then again with
    HOLD_SE_BUMP_REL of the bump the first fit finds at its speed (the
    holds on the dip's slope weigh by what they can know)."""
    v = np.array([h.v for h in used])
    f = np.array([h.f for h in used])
    se = np.array([math.hypot(h.f_se, HOLD_SE_FLOOR_REL * abs(h.f)) for h in used])
    fit = fit_static(v, f, se)
    bump = (fit.value["fs"] - fit.value["fc"]) * np.exp(-(v / fit.value["vs"]) ** 2)
    return fit_static(v, f, np.hypot(se, HOLD_SE_BUMP_REL * np.abs(bump)))


#: the Stribeck exponents the exponent test tries (eq. (23) has 2); an
#: exponent flagged is this far from 2 at least, besides 2 outside its
#: interval (a velocity loop's limit cycles in the dip bend the holds' mean
#: forces a little)
DELTA_GRID = np.linspace(0.5, 4.0, 36)
DELTA_MATERIAL = 0.2


def stribeck_exponent(used: list[Hold], fit: StaticFit,
                      drifting: list[Hold] = ()) -> tuple[float, tuple] | None:
    """The Stribeck exponent delta the holds prefer, f_ss = sgn(v) (f_m +
    (f_M - f_m) exp(-|v/v_s|^delta)) + sigma2 v (+ a load), with its 95 %
    interval from the profile (chi^2 + 3.84, scaled by the residual per
    degree of freedom when above 1): for each delta, v_s on a log grid and
    the linear parameters solved exactly, weighed as fit_holds weighs.  The
    holds left out only because their force still drifted count too, their
    error widened by half the drift (the slow holds, deep in the dip, are
    where the exponent shows).  None where the holds see too little of the
    dip to tell."""
    holds = list(used) + list(drifting)
    v = np.array([h.v for h in holds])
    f = np.array([h.f for h in holds])
    se = np.array([math.hypot(math.hypot(h.f_se, HOLD_SE_FLOOR_REL * abs(h.f)),
                              0.5 * h.drift_n) for h in holds])
    bump = (fit.value["fs"] - fit.value["fc"]) * np.exp(-(v / fit.value["vs"]) ** 2)
    w = 1.0 / np.hypot(se, HOLD_SE_BUMP_REL * np.abs(bump))    # as fit_holds weighs
    sg = np.sign(v)
    vs_grid = np.geomspace(np.min(np.abs(v)) / 10.0, np.max(np.abs(v)), 120)

    def chi2(delta: float) -> float:
        best = math.inf
        for vs in vs_grid:
            e = np.exp(-np.abs(v / vs) ** delta)
            x = np.column_stack([sg * (1.0 - e), sg * e, v, np.ones_like(v)]) * w[:, None]
            th, *_ = np.linalg.lstsq(x, f * w, rcond=None)
            r = f * w - x @ th
            best = min(best, float(r @ r))
        return best

    if np.count_nonzero(np.abs(bump) > 3.0 * se) < 3:
        return None
    c = np.array([chi2(d) for d in DELTA_GRID])
    scale = max(float(c.min()) / max(v.size - 5, 1), 1.0)
    k = int(np.argmin(c))
    inside = DELTA_GRID[c <= c[k] + 3.84 * scale]
    return float(DELTA_GRID[k]), (float(inside.min()), float(inside.max()))


#: position ripple: the periods tried [m] (log-spaced), the least amplitude
#: flagged relative to f_m, and how many standard errors it must stand out
RIPPLE_PERIODS = np.geomspace(1e-3, 0.1, 120)
RIPPLE_MIN_REL = 0.01
RIPPLE_SIGMAS = 6.0


def position_ripple(s: dict, used: list[Hold]) -> tuple[float, float, float] | None:
    """A force that depends on where the axis is (cogging, a lead screw's
    pitch): over the steady parts of the holds, the force less each hold's
    mean against the position (TelemetryD's), fitted with a sine and a cosine
    of 2 pi x / P for each period P of RIPPLE_PERIODS.  Returns (amplitude
    [N], period [m], amplitude / its standard error) of the strongest, or
    None without positions."""
    pos_ok = np.isfinite(s["pos"])
    xs, rs = [], []
    for h in used:
        inside = (s["tD"] >= h.t0) & (s["tD"] <= h.t1) & pos_ok
        if np.count_nonzero(inside) < 20:
            continue
        x = s["pos"][inside]
        u = _at(s["tB"], s["u"], s["tD"][inside])
        xs.append(x)
        rs.append(u - u.mean())
    if not xs:
        return None
    x, r = np.concatenate(xs), np.concatenate(rs)
    best = None
    for period in RIPPLE_PERIODS:
        ph = 2.0 * math.pi * x / period
        a = np.column_stack([np.sin(ph), np.cos(ph)])
        th, *_ = np.linalg.lstsq(a, r, rcond=None)
        res = r - a @ th
        s2 = float(res @ res) / max(r.size - 2, 1)
        amp = math.hypot(*th)
        # neighbouring samples of one hold are correlated: the error is
        # judged on a tenth of the samples
        se = math.sqrt(2.0 * s2 / max(r.size / 10.0, 1.0))
        if best is None or amp / se > best[2]:
            best = (amp, float(period), amp / max(se, 1e-30))
    return best


def drive_clock_of(s: dict, db) -> tuple[dict, dict]:
    """The series on the drive's clock (``to_drive_clock``, the sample
    period from the log's ParamResponses), and what ident.json says of it."""
    spec = next((m for m in db.messages if m.name == "ParamResponse"), None)
    choices = {} if spec is None else {str(v): int(k) for k, v in
                                       (spec.get_signal_by_name("ParamId").choices
                                        or {}).items()}
    periods = sample_period_s(s, choices.get("telemetry_hz", -1), choices.get("dt", -1))
    if not periods:
        return s, {"source": "log stamps", "rate": 1.0,
                   "note": "the log has no ParamResponse of telemetry_hz and dt: its own "
                           "stamps are taken for the drive's clock"}
    out, rate = to_drive_clock(s, periods)
    ticks = [v for _, pid, v in s.get("params", []) if pid == choices.get("dt", -1) and v > 0]
    doc = {"source": "telemetry Seq", "rate": rate, "sample_period_s": periods[-1][1]}
    if ticks:
        doc["tick_s"] = ticks[-1]
    return out, doc


def fit_log(path: Path, db, node: Optional[int] = None, settle_m: float = 2.0e-3,
            warn=None, position_res_m: float = 1.0e-6) -> tuple[dict, dict]:
    """ident.json's document from a log, and what the figures need."""
    from .logplot import series_from_log
    s = series_from_log(path, db, node=node, warn=warn)
    if s["node"] is None or s["tA"].size == 0 or s["tB"].size == 0:
        raise BadInput(f"{path}: no epac telemetry (TelemetryA and B) "
                       f"{'' if node is None else f'of node {node} '}in the log")
    s, clock = drive_clock_of(s, db)
    holds = find_holds(s, settle_m)
    used = [h for h in holds if h.used]
    notes = [f"hold at {h.vd:+.4g} m/s left out: {h.why}" for h in holds if not h.used]
    v = np.array([h.v for h in used])
    try:
        fit = static_map(used)
    except BadInput as exc:
        raise BadInput(f"{path}: {len(used)} steady holds of {len(holds)}: {exc.message}"
                       + ("".join(f"\n  {n}" for n in notes))) from None
    fit, fallback = beyond_dip_if_no_friction(used, fit)
    if fallback:
        notes.append(fallback)
    elif not full_map(used):
        notes.append(f"{len(used)} steady holds: the static map beyond the dip only (f_m, "
                     f"sigma2); f_M and v_s from the break-away ramps")
    shape_notes = []
    delta = stribeck_exponent(used, fit, [h for h in holds if not h.used
                                          and h.why.startswith("force still drifting")])
    if delta is not None and not delta[1][0] <= 2.0 <= delta[1][1] and \
            abs(delta[0] - 2.0) > DELTA_MATERIAL:
        shape_notes.append(f"the Stribeck exponent the holds give is {delta[0]:.2g} (95 % "
                           f"interval {delta[1][0]:.2g} .. {delta[1][1]:.2g}), not eq. "
                           f"(23)'s 2: the curve is not the model's")
    ripple = position_ripple(s, used)
    if ripple is not None and ripple[2] > RIPPLE_SIGMAS and \
            ripple[0] > RIPPLE_MIN_REL * abs(fit.value["fc"]):
        shape_notes.append(f"a force ripple of {ripple[0]:.3g} N with a period of "
                           f"{ripple[1] * 1e3:.3g} mm in the position ({ripple[2]:.0f} standard "
                           f"errors) over the holds: a force that depends on where the axis "
                           f"is is not the model's")
    # the force windows, once: the output-error fit's segments (a
    # break-away window up to the onset of sliding: the pre-sliding curve to
    # f_M, bent where eq. (7)'s blend begins, at k_ba f_M)
    windows = force_windows(s["tF"], s["force"], s.get("force_rate"))
    bks = find_breakaways(s, windows)
    dt = float(np.median(np.diff(s["tB"]))) if s["tB"].size > 1 else 1e-3
    onset = {b.t0: b.t_onset - ONSET_BEFORE_S for b in bks}
    segs = presliding_segments(s, [(t0, onset.get(t0, t1)) for t0, t1 in windows], dt,
                               clock.get("tick_s")) \
        if windows else []
    # the stretches for the mass start once the bristles have settled: a few
    # pre-sliding ranges f_M / sigma0 in (sigma0 from the elastic starts of
    # those segments, where the log has them), at most settle_m
    slide_settle_m = settle_m
    if segs:
        from .ident_oe import initial_guess
        s0 = initial_guess({"m": 1.0}, segs)["sigma0"]
        slide_settle_m = min(settle_m, max(SLIDE_SETTLE_RANGES * max(fit.value["fs"],
                                                                     fit.value["fc"]) / s0,
                                           SLIDE_SETTLE_MIN_M))
    v_slow = float(np.min(np.abs(v)))
    seen = math.exp(-(v_slow / fit.value["vs"]) ** 2) if fit.value["vs"] > 0 else 0.0
    # ... and it is a dip: f_M's interval above f_m (a fit with f_M at f_m
    # found no bump to place) and v_s's within DIP_VS_CI_RATIO (holds that
    # stuck and slipped in a narrower dip give a wide bump anywhere)
    vs_lo, vs_hi = fit.ci95["vs"]
    dip = (seen >= DIP_SEEN and fit.ci95["fs"][0] > fit.value["fc"]
           and vs_lo > 0 and vs_hi / vs_lo <= DIP_VS_CI_RATIO)
    # the mass needs the map where the axis slides: beyond 3 v_s where the
    # holds saw the dip; without one, from the slowest steady hold's speed
    # up, where the map is the holds' own (a bump a fit puts among fast
    # holds is not a v_s to keep 3x away from)
    m, m_ci, m_est, m_notes = fit_mass(s, fit, slide_settle_m,
                                       v_min=0.0 if dip else v_slow, use_vs=dip)
    full_notes, full_ok = list(fit.notes), fit.model_class_ok
    # outliers left out are the fit's business, not the model class's
    notes += [n for n in m_notes if "left out of the mass" in n]
    m_notes = [n for n in m_notes if "left out of the mass" not in n]
    if not m > 0.0:
        m_notes.append(f"the sliding stretches give a mass of {m:.4g} kg: not identified")
        m, m_ci = math.nan, (math.nan, math.nan)
    params: dict = {}
    for k in STATIC_NAMES:
        params[k] = {"value": fit.value[k], "ci95": list(fit.ci95[k]), "segment": "hold"}
    unidentified = []
    if not dip:
        for k in ("fs", "vs"):
            params[k] = {"value": None, "ci95": None, "segment": "hold"}
        unidentified.append(
            f"f_M and v_s: the holds do not show the Stribeck dip (the slowest steady one, "
            f"{v_slow:.3g} m/s, against the fit's v_s {fit.value['vs']:.3g} m/s, f_M "
            f"{fit.value['fs']:.4g} N, f_m {fit.value['fc']:.4g} N): slower steady holds "
            f"are needed (a stiffer loop, longer holds), or the break-away ramps; not "
            f"identified")
    params["m"] = {"value": m if math.isfinite(m) else None,
                   "ci95": list(m_ci) if all(math.isfinite(q) for q in m_ci) else None,
                   "segment": "sliding"}
    for k in ("sigma0", "sigma1", "kba"):
        params[k] = {"value": None, "ci95": None, "segment": "presliding"}
    class_notes = full_notes + shape_notes + m_notes
    # the break-away ramps: the force at the onset of sliding.  In the model
    # (eqs. (2)-(7)) a slow ramp deflects the bristles elastically up to
    # z_ba = k_ba z_ss, then they creep plastically; once the creep is
    # faster than v_s, z_ss(v) drops toward f_m / sigma0 and the axis breaks
    # away: the onset lies between k_ba f_M and f_M, near k_ba f_M when v_s
    # is small.  The output-error fit below takes the ramps up to just before
    # the onset (the segments above), so it weighs k_ba, f_M's part and v_s's
    # as the model does.
    oe = None
    # the plant model takes no negative damping and no f_M below f_m: a
    # sigma2 whose interval reaches below 0 is simulated as 0, an f_M the
    # holds did not see as f_m
    fs_sim = params["fs"]["value"] if params["fs"]["value"] is not None else fit.value["fs"]
    vs_sim = params["vs"]["value"] if params["vs"]["value"] is not None else fit.value["vs"]
    fixed = {"m": m, "sigma2": max(fit.value["sigma2"], 0.0), "fc": fit.value["fc"],
             "fs": max(fs_sim, fit.value["fc"]), "vs": vs_sim}
    missing = []
    joint = bk = None
    ramps: list = []
    ci_w: dict = {}
    widen_notes: list = []
    bristle_notes: list = []
    if not segs:
        missing.append("sigma0, sigma1 and kba need pre-sliding segments (force ramps at "
                       "rest, in the drive's force set-point mode); this log has none: not "
                       "identified")
    elif not math.isfinite(m):
        missing.append("sigma0, sigma1 and kba: the output-error fit needs the mass, which "
                       "the log does not give: not identified")
    else:
        from .ident_oe import fit_presliding
        # with break-away ramps to fit after, the segments below f_m only
        # (in a model whose f_M or v_s is wrong a ramp beyond f_m slides)
        ramps = breakaway_ramps(s, windows, bks, fit.value["fc"], dt, clock.get("tick_s"))
        below = [sg for sg in segs if float(np.max(np.abs(sg.u))) < fit.value["fc"]]
        first = below if below and any(not r.censored for r in ramps) else segs
        try:
            oe = fit_presliding(fixed, first, noise_floor_m=position_res_m)
        except (np.linalg.LinAlgError, ValueError, FloatingPointError) as exc:
            oe = None
            missing.append(f"sigma0, sigma1 and kba: the output-error fit did not converge "
                           f"({exc}); not identified")
    # the break-away ramps' onsets give f_M, v_s and k_ba; the bristles'
    # creep before an onset shows k_ba and v_s.  From the pre-sliding fit's
    # sigma0 and sigma1 (segments below f_m only: a ramp beyond it slides
    # in a model whose f_M is wrong), the onsets' best f_M, v_s, k_ba
    # (ident_oe.fit_breakaway), then all five by output error over every
    # segment and the onsets together (fit_joint), f_M's and v_s's
    # intervals checked on the onsets' profile (profile_widen).  f_M comes
    # from the onsets where they pin it, else from the holds' dip; v_s from
    # the onsets where they pin it, else from the holds' dip.
    if oe is not None and ramps and not all(r.censored for r in ramps):
        from .ident_oe import fit_breakaway, fit_joint, profile_widen, trim_sliding
        try:
            start = {k: oe.value[k] for k in ("sigma0", "sigma1")}
            bk = fit_breakaway(dict(fixed, **start, kba=oe.value["kba"] or 0.5), ramps)
            weight = max(oe.rms_residual_m, position_res_m) * math.sqrt(oe.corr_samples)
            joint_segs = trim_sliding(segs, start["sigma0"])

            def joint_pass(fixed_now: dict, start_now: dict):
                jf = fit_joint(fixed_now, joint_segs, ramps, ("fs", "vs"), weight, start_now)
                ci, wn = profile_widen(
                    {k: v for k, v in dict(fixed_now, **jf.best).items()
                     if k not in ("fs", "vs", "kba")},
                    ramps, {k: jf.best[k] for k in ("fs", "vs", "kba")}, jf.ci95)
                return jf, ci, wn

            joint, ci_w, widen_notes = joint_pass(dict(fixed, **bk.best),
                                                  dict(start, **bk.best))
        except (np.linalg.LinAlgError, ValueError, FloatingPointError, BadInput) as exc:
            missing.append(f"the break-away fit did not converge ({exc}); sigma0, sigma1 "
                           f"and kba from the pre-sliding alone")
            joint = None
    if joint is not None:
        from .ident_oe import BK_CI_OPEN
        # holds whose f_M the onsets contradict saw no dip: stick-slip in a
        # narrower one biases their forces (their v_s goes with it)
        fs_ci = ci_w.get("fs")
        if dip and joint.value["fs"] is not None and fs_ci is not None and not (
                fs_ci[0] <= fit.value["fs"] <= fs_ci[1]):
            dip = False
            for k in ("fs", "vs"):
                params[k] = {"value": None, "ci95": None, "segment": "hold"}
            notes.append(f"the holds' f_M {fit.value['fs']:.4g} N lies outside the "
                         f"break-away onsets' interval {fs_ci[0]:.4g} .. {fs_ci[1]:.4g} N: "
                         f"their dip is left out")

        def pinned_dip() -> dict:
            """f_M and v_s the onsets pin, with their intervals."""
            out = {}
            for k in ("fs", "vs"):
                ci_k = ci_w.get(k)
                if joint.value[k] is not None and ci_k is not None and (
                        ci_k[1] / ci_k[0] <= BK_CI_OPEN[k]):
                    if k == "fs":
                        # the onsets are seen on sampled telemetry, a
                        # sample's rise of speed late or early: f_M's
                        # interval at least +-ONSET_FS_CI_FLOOR_REL of it
                        v_k = joint.value[k]
                        ci_k = (min(ci_k[0], v_k * (1.0 - ONSET_FS_CI_FLOOR_REL)),
                                max(ci_k[1], v_k * (1.0 + ONSET_FS_CI_FLOOR_REL)))
                    out[k] = (joint.value[k], ci_k)
            return out

        # with the dip from the onsets, f_m and sigma2 again from every
        # hold under it (holds in the dip's tail bias a map without it),
        # and the joint fit once more on that map
        # (without both, the map beyond the dip: the holds' whole fit put
        # its bump where the onsets say there is none)
        got = pinned_dip()
        if not dip:
            try:
                under = ident.fit_static_sliding(
                    np.array([h.v for h in used]), np.array([h.f for h in used]),
                    np.array([math.hypot(h.f_se, HOLD_SE_FLOOR_REL * abs(h.f))
                              for h in used]),
                    dip=(got["fs"][0], got["vs"][0]) if len(got) == 2 else None)
                for k in ("fc", "sigma2"):
                    params[k] = {"value": under.value[k], "ci95": list(under.ci95[k]),
                                 "segment": "hold"}
                fit = under
                fixed = dict(fixed, fc=under.value["fc"], sigma2=max(under.value["sigma2"], 0.0))
                joint, ci_w, widen_notes = joint_pass(dict(fixed, **joint.best),
                                                      dict(joint.best))
                got = pinned_dip()
            except (BadInput, np.linalg.LinAlgError, ValueError, FloatingPointError):
                pass
        for k in ("sigma0", "sigma1", "kba"):
            params[k] = {"value": joint.value[k],
                         "ci95": None if joint.ci95[k] is None else list(joint.ci95[k]),
                         "segment": "presliding+breakaway"}
        _floor_sigma0(params)
        missing += [n for n in joint.notes if "not identified" in n
                    and not n.startswith(("fs", "vs"))]
        notes += [n for n in joint.notes if "work budget" in n]
        for k in ("fs", "vs"):
            if k in got:
                params[k] = {"value": got[k][0], "ci95": list(got[k][1]),
                             "segment": "breakaway"}
                notes += [n for n in widen_notes if n.startswith(k)]
            elif not dip:
                params[k] = {"value": None, "ci95": None, "segment": "breakaway"}
                why = next((n for n in joint.notes + widen_notes if n.startswith(k)), "")
                missing.append(f"{k}: neither the holds (no dip) nor the break-away onsets "
                               f"pin it ({why}); not identified")
        # the per-parameter outcome above replaces the holds' verdict
        unidentified[:] = [n for n in unidentified if not n.startswith("f_M and v_s")]
        if joint.rms_residual_m > 5.0 * position_res_m:
            bristle_notes.append(
                f"pre-sliding residual RMS {joint.rms_residual_m:.3g} m is "
                f"{joint.rms_residual_m / position_res_m:.0f}x the position's noise floor "
                f"{position_res_m:.3g} m: the bristle dynamics are not the model's "
                f"(eqs. (2)-(7))")
    if oe is not None and joint is None:
        for k in ("sigma0", "sigma1", "kba"):
            if oe.value[k] is not None:
                params[k] = {"value": oe.value[k], "ci95": list(oe.ci95[k]),
                             "segment": "presliding"}
        bristle_notes += [n for n in oe.notes if "not the model's" in n]
        missing += [n for n in oe.notes if "not identified" in n]
        _floor_sigma0(params)
    class_notes += bristle_notes
    doc = {"log": str(path), "node": s["node"],
           "params": {k: params[k] for k in PARAM_NAMES},
           "load_n": {"value": fit.load_n, "ci95": list(fit.load_ci95)},
           "residuals": {"static_rms_n": fit.rms_residual_n,
                         "holds": [dataclasses.asdict(h) for h in holds],
                         "mass_estimates_kg": m_est},
           "drive_clock": clock,
           "holds_used": len(used), "holds_left_out": len(holds) - len(used),
           "ramps_used": len(m_est),
           "presliding_segments": len(segs),
           "breakaways": [dataclasses.asdict(b) for b in bks],
           "breakaway_force_n": (float(np.mean([abs(b.force_n) for b in bks]))
                                 if bks else None),
           "breakaway_fit": None if joint is None else {
               "free": ["fs", "vs", "kba"],
               "ramps": [{"onset_n": r.f_on, "rate_n_per_s": r.rate_n_per_s,
                          "censored": r.censored, "residual_n": q}
                         for r, q in zip(ramps, joint.onset_residuals_n)]},
           "presliding_rms_m": (joint.rms_residual_m if joint is not None else
                                None if oe is None else oe.rms_residual_m),
           "stribeck_exponent": None if delta is None else {"value": delta[0],
                                                            "ci95": list(delta[1])},
           "position_ripple": None if ripple is None else {
               "amplitude_n": ripple[0], "period_m": ripple[1], "sigmas": ripple[2]},
           "model_class_ok": (full_ok and not m_notes and not shape_notes
                              and not bristle_notes),
           "model_class_notes": class_notes,
           "not_identified": unidentified + missing,
           "notes": notes}
    model = dict(fixed, **{k: params[k]["value"] for k in ("sigma0", "sigma1", "kba", "fs", "vs")
                           if params[k]["value"] is not None})
    if joint is not None:
        model.update(joint.best)            # drawn with its best, pinned or not
    return doc, {"holds": holds, "fit": fit, "presliding": segs, "oe": oe,
                 "onsets": [abs(r.f_on) for r in ramps if not r.censored],
                 "stribeck_model": ({k: params[k]["value"] for k in ("fs", "vs")}
                                    if all(params[k]["value"] is not None
                                           and params[k]["segment"] == "breakaway"
                                           for k in ("fs", "vs")) else None),
                 "rms_m": (joint.rms_residual_m if joint is not None else
                           None if oe is None else oe.rms_residual_m),
                 "fixed": None if oe is None else model}


def write_json(doc: dict, path: Path) -> None:
    """ident.json, written whole or not at all."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(doc, indent=2, allow_nan=False, default=_json_default) + "\n")
    tmp.replace(path)


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    raise TypeError(type(o).__name__)


def plot_presliding(figs: dict, loop_path: Path, overlay_path: Path) -> bool:
    """The pre-sliding force-displacement loops, measured and the model's,
    and the output-error overlay of the position against time; False when
    the log had no pre-sliding fit to draw."""
    oe, segs, fixed = figs.get("oe"), figs.get("presliding"), figs.get("fixed")
    if oe is None or not segs:
        return False
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from .ident_oe import simulate
    p = dict(fixed)
    p.setdefault("kba", 0.7169)                 # not identified: the paper's, for the drawing
    fig1, ax1 = plt.subplots(figsize=(7, 5))
    fig2, axes = plt.subplots(len(segs), 1, figsize=(8, 2.2 * len(segs)), squeeze=False)
    for i, sg in enumerate(segs):
        x_model, _ = simulate(p, sg.u, sg.dt)
        x_model = x_model[:-1][::sg.every][:sg.x.size]
        u = sg.u_samples
        ax1.plot(sg.x * 1e6, u, ".", ms=2, label=f"measured {i + 1}" if i < 4 else None)
        ax1.plot(x_model * 1e6, u, "-", lw=1, label=f"model {i + 1}" if i < 4 else None)
        t = np.arange(sg.x.size) * sg.dt * sg.every
        ax = axes[i, 0]
        ax.plot(t, sg.x * 1e6, ".", ms=2, label="measured")
        ax.plot(t, x_model * 1e6, "-", lw=1, label="model")
        ax.set_ylabel("x [um]")
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    axes[-1, 0].set_xlabel("t in the segment [s]")
    fig2.suptitle(f"output error: RMS {figs['rms_m'] * 1e6:.3g} um")
    ax1.set_xlabel("displacement from the segment's start [um]")
    ax1.set_ylabel("force [N]")
    ax1.set_title("pre-sliding: " + ", ".join(f"{k} {p[k]:.4g}"
                                              for k in ("sigma0", "sigma1", "kba")))
    ax1.legend(fontsize=7)
    ax1.grid(True, alpha=0.3)
    fig1.tight_layout()
    fig2.tight_layout(rect=(0.0, 0.0, 1.0, 0.985))   # the suptitle above the axes
    fig1.savefig(loop_path, dpi=100)
    fig2.savefig(overlay_path, dpi=100)
    plt.close(fig1)
    plt.close(fig2)
    return True


def plot_stribeck(figs: dict, path: Path) -> None:
    """The static map: each hold's mean force against its speed (used and
    left out), the fitted curve (and the model's, where the break-away
    ramps gave f_M and v_s, with their onsets), and the residuals below."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    holds, fit = figs["holds"], figs["fit"]
    fig, (ax, axr) = plt.subplots(2, 1, figsize=(8, 7), sharex=True,
                                  gridspec_kw={"height_ratios": [3, 1]})
    used = [h for h in holds if h.used]
    out = [h for h in holds if not h.used]
    for side, sg in (("+", 1.0), ("-", -1.0)):
        hu = [h for h in used if h.v * sg > 0]
        if hu:
            ax.errorbar([abs(h.v) for h in hu], [abs(h.f) for h in hu],
                        yerr=[2 * h.f_se for h in hu], fmt="o" if sg > 0 else "s",
                        label=f"holds, v {side}0")
    if out:
        ax.plot([abs(h.v) for h in out if h.v != 0], [abs(h.f) for h in out if h.v != 0],
                "x", color="grey", label="left out (not steady)")
    speeds = [abs(h.v) for h in holds if h.v != 0]
    grid = np.geomspace(min(speeds) / 2.0, max(speeds) * 2.0, 400)
    val = fit.value
    for sg in (1.0, -1.0):
        curve = stribeck_force(sg * grid, val["fc"], val["fs"], val["vs"], val["sigma2"],
                               load=fit.load_n)
        ax.plot(grid, np.abs(curve), "-", color="k", lw=1,
                label="fit, eq. (23)" if sg > 0 else None)
    # the model the fit reports, where the break-away ramps gave its f_M
    # and v_s, and their onsets (at the left edge: the ramps start at rest)
    model = figs.get("stribeck_model") or {}
    title = val
    if model:
        for sg in (1.0, -1.0):
            curve = stribeck_force(sg * grid, val["fc"], model["fs"], model["vs"],
                                   val["sigma2"], load=fit.load_n)
            ax.plot(grid, np.abs(curve), "--", color="C3", lw=1,
                    label="f_M, v_s from the break-away ramps" if sg > 0 else None)
        title = dict(val, fs=model["fs"], vs=model["vs"])
    onsets = figs.get("onsets") or []
    if onsets:
        ax.plot(np.full(len(onsets), grid[0]), onsets, ">", color="C3", ms=7,
                label="break-away onsets (at rest)")
    ax.set_xscale("log")
    ax.set_ylabel("|force| [N]")
    ax.set_title(f"static map: f_m {title['fc']:.4g} N, f_M {title['fs']:.4g} N, "
                 f"v_s {title['vs']:.3g} m/s, sigma2 {title['sigma2']:.3g} N s/m")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    res = [h.f - float(stribeck_force(np.array([h.v]), val["fc"], val["fs"], val["vs"],
                                      val["sigma2"], load=fit.load_n)[0]) for h in used]
    axr.errorbar([abs(h.v) for h in used], res, yerr=[2 * h.f_se for h in used], fmt="o")
    axr.axhline(0.0, color="k", lw=0.8)
    axr.set_xlabel("|v| [m/s]")
    axr.set_ylabel("residual [N]")
    axr.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
