"""The dynamic friction parameters (sigma0, sigma1, k_ba) by output error:
the project's plant model (sil/sil_plant.c, through libepacsil.so's
``sil_plant_simulate``) is driven by the forces a drive applied during the
pre-sliding segments (force ramps at rest, below break-away), and its
position is compared with the measured one (docs/tools.md "epac-ident").

With the static map and the mass from the holds and ramps held fixed, the
three are found by Levenberg-Marquardt on log sigma0, log sigma1 and
logit k_ba (every value the search can reach is a valid plant).  The
break-away ramps add f_M and v_s: the force at which the model slides
under each ramp's forces is compared with the measured onset
(``fit_breakaway``), then all five are fitted to the positions and the
onsets together (``fit_joint``), f_M's and v_s's intervals checked on the
onsets' profile (``profile_widen``). Each
segment starts at rest, where the force balance gives the bristles'
deflection z0 = u(0) / sigma0 (eqs. (2), (8) at v = 0). The intervals are
the Gauss-Newton covariance of the residuals, widened by the residuals'
correlation length (samples of a drive's position are not independent),
times 1.96.
"""

from __future__ import annotations

import ctypes
import dataclasses
import math
from typing import Sequence

import numpy as np

from .errors import BadInput

#: sil_plant_simulate's parameter order (sil/sil_plant_sim.h)
SIM_ORDER = ("m", "sigma0", "sigma1", "sigma2", "fc", "fs", "vs", "kba")
#: what the output-error fit finds
OE_NAMES = ("sigma0", "sigma1", "kba")
#: how much better than the blend beyond the largest force a fitted k_ba
#: must explain the data to be reported (a chi^2 of one parameter)
KBA_EVIDENCE_CHI2 = 25.0
#: RK4 steps per period of the force, at least (the SIL's own a control
#: tick, sil_world.h: a model integrated more coarsely than the plant it
#: is fitted to differs from it in the bristles' creep)
SUBSTEPS = 10
#: ... and more where the plant is stiffer: h |lambda| within this, lambda
#: the fastest of the bristles' rates at rest (the roots of m s^2 +
#: (sigma1 + sigma2) s + sigma0) and in sliding up to SIM_V_REF (sigma0 |v|
#: / f_m, eq. (2)); a trial plant of a fit that slides faster than that may
#: diverge, which simulate reports
SIM_H_LAMBDA = 1.0
SIM_V_REF_M_PER_S = 0.02
SIM_SUBSTEPS_MAX = 640


def substeps_for(params: dict, dt: float) -> int:
    """RK4 steps per period dt [s] for the plant params: SUBSTEPS times a
    power of two (so that nearby plants of a fit share it), at most
    SIM_SUBSTEPS_MAX."""
    m, s0 = float(params["m"]), float(params["sigma0"])
    tr = (float(params["sigma1"]) + max(float(params["sigma2"]), 0.0)) / m
    disc = 0.25 * tr * tr - s0 / m
    ring = 0.5 * tr + math.sqrt(disc) if disc > 0 else math.sqrt(s0 / m)
    slide = s0 * SIM_V_REF_M_PER_S / float(params["fc"])
    need = max(ring, slide) * dt / SIM_H_LAMBDA
    if not math.isfinite(need):
        return SIM_SUBSTEPS_MAX
    n = SUBSTEPS
    while n < need and 2 * n <= SIM_SUBSTEPS_MAX:
        n *= 2
    return n


def _lib():
    from .sil import _load
    lib = _load()
    if not hasattr(lib, "_plant_sim_bound"):
        dp = ctypes.POINTER(ctypes.c_double)
        lib.sil_plant_simulate.restype = ctypes.c_int
        lib.sil_plant_simulate.argtypes = [dp, ctypes.c_double, ctypes.c_double, dp,
                                           ctypes.c_size_t, ctypes.c_double, ctypes.c_int,
                                           dp, dp]
        lib._plant_sim_bound = True
    return lib


#: RK4 steps simulated so far in this process (simulate adds each call's):
#: what a fit's work budget counts, the same on any machine, unlike time
_WORK = {"steps": 0}


def work_steps() -> int:
    """RK4 steps simulate has run in this process."""
    return _WORK["steps"]


def simulate(params: dict, u: np.ndarray, dt: float, v0: float = 0.0,
             z0: float | None = None, check: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """The plant's x and v [m, m/s] at the start of each of the forces u [N]
    (each held over dt [s]) and after the last, from x = 0; z0 defaults to
    u[0] / sigma0, the deflection at rest under the first force.  A
    simulation that diverged (a plant sliding faster than its substeps
    follow) raises BadInput, unless check is False."""
    u = np.ascontiguousarray(u, dtype=float)
    if u.ndim != 1 or u.size == 0:
        raise BadInput("the forces must be a non-empty sequence")
    p = np.array([float(params[k]) for k in SIM_ORDER])
    if z0 is None:
        z0 = float(u[0]) / p[1]
    x = np.empty(u.size + 1)
    v = np.empty(u.size + 1)
    dp = ctypes.POINTER(ctypes.c_double)
    substeps = substeps_for(params, dt)
    _WORK["steps"] += u.size * substeps
    rc = _lib().sil_plant_simulate(p.ctypes.data_as(dp), float(v0), float(z0),
                                   u.ctypes.data_as(dp), u.size, float(dt), substeps,
                                   x.ctypes.data_as(dp), v.ctypes.data_as(dp))
    if rc != 0:
        raise BadInput(f"the plant refuses these parameters or forces: {params}")
    if check and not (np.all(np.isfinite(x)) and np.all(np.isfinite(v))):
        raise BadInput(f"the simulation diverged: {params}")
    return x, v


@dataclasses.dataclass
class Segment:
    """One pre-sliding segment: forces u [N] held over dt [s] (the drive's
    control ticks where the log gives them), and the measured position x
    [m] from the segment's start at the start of every every-th period
    (one a telemetry sample: x has u.size // every values)."""
    u: np.ndarray
    x: np.ndarray
    dt: float
    every: int = 1

    @property
    def u_samples(self) -> np.ndarray:
        """The forces at the position's samples."""
        return self.u[::self.every][:self.x.size]


@dataclasses.dataclass
class OEFit:
    value: dict
    ci95: dict
    rms_residual_m: float
    noise_floor_m: float
    corr_samples: float
    iterations: int
    notes: list

    @property
    def model_class_ok(self) -> bool:
        return not any("not the model's" in n for n in self.notes)


#: a k_ba above this is the fit at its bound, not an estimate
KBA_AT_BOUND = 0.999


def _to_theta(p: dict) -> np.ndarray:
    k = min(max(p["kba"], 1e-6), 1.0 - 1e-6)
    return np.array([math.log(p["sigma0"]), math.log(p["sigma1"]), math.log(k / (1.0 - k))])


#: the bounds of the fit's coordinates: log sigma0, log sigma1 (1 N/m ..
#: 1e12 N/m, 1e-6 .. 1e9 N s/m) and logit k_ba (a step of Levenberg-Marquardt
#: far from the data must not overflow the exponentials)
THETA_LO = np.array([0.0, math.log(1e-6), -30.0])
THETA_HI = np.array([math.log(1e12), math.log(1e9), 30.0])


def _from_theta(th: np.ndarray) -> dict:
    th = np.clip(th, THETA_LO, THETA_HI)
    return {"sigma0": math.exp(th[0]), "sigma1": math.exp(th[1]),
            "kba": 1.0 / (1.0 + math.exp(-th[2]))}


#: a simulated position that diverged counts as this far off [m]
DIVERGED_M = 1.0
#: the joint fit's position residuals, in units of their weight, at most
RESIDUAL_CLIP = 1.0e4


def _sim_x(p: dict, s: Segment) -> np.ndarray:
    """The model's position over a segment; where a trial plant slides
    faster than its substeps follow and diverges, DIVERGED_M off (a
    residual the fit steps away from)."""
    x, _ = simulate(p, s.u, s.dt, check=False)
    return np.nan_to_num(x[:-1][::s.every][:s.x.size], nan=DIVERGED_M, posinf=DIVERGED_M,
                         neginf=-DIVERGED_M)


def _residuals(th: np.ndarray, fixed: dict, segs: Sequence[Segment]) -> np.ndarray:
    p = dict(fixed, **_from_theta(th))
    return np.concatenate([_sim_x(p, s) - s.x for s in segs])


#: a segment's positions are compared up to where the axis has moved
#: plastically by more than this many of its elastic deflections |u| /
#: sigma0 (beyond it slides: an open-loop simulation of a slip leaves the
#: axis within samples, and the onset residuals weigh the slip)
TRIM_PLASTIC_REL = 2.0
#: ... and at least this far [m] (the encoder's counts)
TRIM_MIN_M = 2.0e-5


def trim_sliding(segs: Sequence[Segment], sigma0: float) -> list[Segment]:
    """The segments cut where the axis begins to slide (TRIM_PLASTIC_REL);
    one left with fewer than 50 samples is dropped."""
    out = []
    for s in segs:
        u = s.u_samples
        reach = np.maximum.accumulate(np.abs(u)) / sigma0
        plastic = np.abs(s.x - (u - u[0]) / sigma0)
        over = np.flatnonzero(plastic > np.maximum(TRIM_PLASTIC_REL * reach, TRIM_MIN_M))
        n = int(over[0]) if over.size else s.x.size
        if n >= 50:
            out.append(Segment(s.u[:n * s.every], s.x[:n], s.dt, s.every))
    return out


def _jacobian(fun, th: np.ndarray, r: np.ndarray, rel_step: float) -> np.ndarray:
    """Forward differences of fun at th (r = fun(th)); a step the plant
    refuses or that diverges is taken backwards, and a column neither way
    gives is 0 (the fit does not move that coordinate, its interval is
    open)."""
    jac = np.zeros((r.size, th.size))
    for j in range(th.size):
        step = rel_step * max(1.0, abs(th[j]))
        for h in (step, -step):
            t2 = th.copy()
            t2[j] += h
            try:
                col = (fun(t2) - r) / h
            except BadInput:
                continue
            if np.all(np.isfinite(col)):
                jac[:, j] = col
                break
    return jac


def _corr_length(r: np.ndarray) -> float:
    """Samples per independent residual: 1 + 2 sum of the autocorrelation
    up to its first drop below 0 (at least 1)."""
    r = r - r.mean()
    d = float(r @ r)
    if d <= 0:
        return 1.0
    total = 1.0
    for lag in range(1, min(len(r) // 4, 2000)):
        rho = float(r[:-lag] @ r[lag:]) / d
        if rho <= 0:
            break
        total += 2.0 * rho
    return max(total, 1.0)


def initial_guess(fixed: dict, segs: Sequence[Segment]) -> dict:
    """sigma0 from the elastic start of the segments (x ~ u / sigma0 below
    z_ba), sigma1 at half the bristles' critical damping, k_ba 0.5."""
    du, dx = [], []
    for s in segs:
        u = s.u_samples
        n = max(3, u.size // 5)
        du.append(u[:n] - u[0])
        dx.append(s.x[:n] - s.x[0])
    du_a, dx_a = np.concatenate(du), np.concatenate(dx)
    sigma0 = float(du_a @ du_a / (du_a @ dx_a)) if du_a @ dx_a > 0 else 1e5
    sigma0 = min(max(sigma0, 1e2), 1e9)
    return {"sigma0": sigma0, "sigma1": math.sqrt(sigma0 * fixed["m"]), "kba": 0.5}


def fit_presliding(fixed: dict, segs: Sequence[Segment], noise_floor_m: float = 1e-6,
                   start: dict | None = None, max_iter: int = 40) -> OEFit:
    """sigma0, sigma1, k_ba by output error over the segments, with the
    static map and the mass in ``fixed`` (m, sigma2, fc, fs, vs)."""
    if not segs:
        raise BadInput("no pre-sliding segment to fit")
    for k in ("m", "sigma2", "fc", "fs", "vs"):
        if not (k in fixed and math.isfinite(fixed[k])):
            raise BadInput(f"the output-error fit needs {k} (from the static fit)")
    th = _to_theta(start or initial_guess(fixed, segs))
    r = _residuals(th, fixed, segs)
    cost = float(r @ r)
    lam = 1e-3
    it = 0
    for it in range(1, max_iter + 1):
        jac = _jacobian(lambda q: _residuals(q, fixed, segs), th, r, 1e-4)
        jtj = jac.T @ jac
        g = jac.T @ r
        improved = False
        for _ in range(12):
            delta = np.linalg.solve(jtj + lam * np.diag(np.diag(jtj) + 1e-30), -g)
            cand = np.clip(th + delta, THETA_LO, THETA_HI)
            try:
                rc = _residuals(cand, fixed, segs)
            except BadInput:
                lam *= 10.0
                continue
            with np.errstate(over="ignore", invalid="ignore"):
                c = float(rc @ rc)
            if not math.isfinite(c):          # a simulation that ran away
                lam *= 10.0
                continue
            if c < cost:
                th, r, lam, improved = cand, rc, max(lam / 10.0, 1e-9), True
                done = cost - c < 1e-10 * cost
                cost = c
                break
            lam *= 10.0
        if not improved or done:
            break
    n, p = r.size, th.size
    s2 = cost / max(n - p, 1)
    corr = _corr_length(r)
    cov = s2 * corr * np.linalg.pinv(jac.T @ jac)
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    value = _from_theta(th)
    lo_th = np.clip(th - 1.96 * sd, THETA_LO, THETA_HI)
    hi_th = np.clip(th + 1.96 * sd, THETA_LO, THETA_HI)
    ci = {"sigma0": (math.exp(lo_th[0]), math.exp(hi_th[0])),
          "sigma1": (math.exp(lo_th[1]), math.exp(hi_th[1])),
          "kba": (1.0 / (1.0 + math.exp(-lo_th[2])), 1.0 / (1.0 + math.exp(-hi_th[2])))}
    rms = math.sqrt(cost / n)
    notes = []
    # k_ba shows only where the bristles pass z_ba = k_ba z_ss, i.e. where
    # the force passes k_ba f_M at rest (eq. (7)'s blend starts): below,
    # alpha = 0 and the fit is flat in k_ba
    u_max = max(float(np.max(np.abs(sg.u))) for sg in segs)
    # a k_ba that puts the blend just beyond the largest force explains the
    # data nearly as well (within 5 standard deviations, a chi^2 of 25 on
    # the correlation-scaled residual: a live drive's residuals are not the
    # white noise of the 95 % test, and a blend that grazes the largest
    # forces absorbs their misfit): the data only bound it from below
    k_edge = min(1.0 - 1e-6, 1.02 * u_max / fixed["fs"])
    flat = False
    if value["kba"] < k_edge:
        th_edge = th.copy()
        th_edge[2] = math.log(k_edge / (1.0 - k_edge))
        r_edge = _residuals(th_edge, fixed, segs)
        flat = float(r_edge @ r_edge) - cost <= KBA_EVIDENCE_CHI2 * s2 * corr
    if value["kba"] > KBA_AT_BOUND:
        notes.append(f"k_ba: the fit ran to its bound ({value['kba']:.6g}): the data put the "
                     f"blend of eq. (7) nowhere the model can; not identified")
        value["kba"] = None
        ci["kba"] = None
    elif flat or u_max < 1.02 * value["kba"] * fixed["fs"]:
        notes.append(f"k_ba: the forces (up to {u_max:.4g} N) stay where the data are "
                     f"explained as well without eq. (7)'s blend, which begins at k_ba f_M: "
                     f"only k_ba > {u_max / fixed['fs']:.3g} is known; not identified")
        value["kba"] = None
        ci["kba"] = None
    if rms > 5.0 * noise_floor_m:
        notes.append(f"pre-sliding residual RMS {rms:.3g} m is {rms / noise_floor_m:.0f}x the "
                     f"position's noise floor {noise_floor_m:.3g} m: the bristle dynamics are "
                     f"not the model's (eqs. (2)-(7))")
    return OEFit(value, ci, rms, noise_floor_m, corr, it, notes)


# ---- the break-away ramps ------------------------------------------------------
#
# In the model a force ramp at rest deflects the bristles elastically up to
# z_ba = k_ba z_ss(v) (eq. (24)); beyond, they creep (eq. (7)'s blend), and
# the creep speeds up until it passes v_s, where z_ss(v) drops toward
# f_m / sigma0 and the axis breaks away.  A slow ramp (rate << sigma0 v_s)
# breaks away near f_M, a fast one soon after the blend begins, near
# max(k_ba f_M, f_m): the onset force against the ramp's rate traces f_M,
# k_ba and v_s (through sigma0 v_s) together, where neither the holds (a
# Stribeck dip too narrow for a velocity loop to hold steady in) nor the
# elastic part of a ramp can.

#: the onset of sliding in the simulated ramps: the speed that marks it in
#: the measured ones (ident_fit.ONSET_V) [m/s]
RAMP_ONSET_V = 0.02
#: a ramp is simulated on past its measured onset, at its rate, by this
#: fraction of the onset force more (beyond: the model's onset is "later")
RAMP_EXTEND_REL = 0.6
#: the onset force's own uncertainty beyond the sampling [fraction]
RAMP_FORCE_REL = 2.0e-3
#: what the break-away fit may free, in its coordinates' order
BK_NAMES = ("fs", "vs", "kba")
#: the bounds of those coordinates: log(f_M - f_m) [N], log v_s [m/s],
#: logit k_ba
BK_LO = np.array([math.log(1e-6), math.log(1e-7), -12.0])
BK_HI = np.array([math.log(1e7), math.log(10.0), 12.0])


@dataclasses.dataclass
class Ramp:
    """One break-away ramp: the forces u [N] applied from rest, one per dt
    [s], up to and including the sample at which the axis was first seen
    sliding (index n_on, its force f_on [N]), then the ramp carried on at
    its rate (rate_n_per_s, signed) by RAMP_EXTEND_REL of f_on."""
    u: np.ndarray
    dt: float
    n_on: int
    f_on: float
    rate_n_per_s: float
    #: the axis did not slide up to f_on (a creep ramp's peak): the model
    #: must not slide below it either
    censored: bool = False
    #: the period [s] at which the onset was seen (the telemetry's, when
    #: the forces are the drive's ticks); dt when None
    seen_dt: float | None = None

    @classmethod
    def from_measured(cls, u: np.ndarray, dt: float, n_on: int,
                      rate_n_per_s: float, seen_dt: float | None = None) -> "Ramp":
        u = np.asarray(u, dtype=float)
        if not 0 < n_on < u.size:
            raise BadInput("a ramp's onset must lie inside its forces")
        f_on = float(u[n_on])
        extra = RAMP_EXTEND_REL * abs(f_on)
        n_ext = max(2, int(math.ceil(extra / max(abs(rate_n_per_s) * dt, 1e-12))))
        n_ext = min(n_ext, 200000)
        tail = f_on + rate_n_per_s * dt * np.arange(1, n_ext + 1)
        return cls(np.concatenate([u[:n_on + 1], tail]), dt, n_on, f_on, rate_n_per_s,
                   seen_dt=seen_dt)

    @property
    def sigma_n(self) -> float:
        """The onset force's standard uncertainty [N]: a sample of the
        ramp (the onset is seen at a sample) and RAMP_FORCE_REL of it."""
        seen = self.dt if self.seen_dt is None else self.seen_dt
        return math.hypot(abs(self.rate_n_per_s) * seen, RAMP_FORCE_REL * abs(self.f_on))


def ramp_onset_n(params: dict, ramp: Ramp) -> float:
    """The force [N] at which the model slides (speed RAMP_ONSET_V) under
    the ramp's forces, interpolated between samples; the ramp's last force
    when it does not."""
    # past the onset the model slides: where its substeps no longer follow
    # it, it diverges, which is sliding too.  First up to a little past the
    # measured onset (the simulation is causal: an onset found there is
    # the whole ramp's), the rest only where the model has not slid by then
    n_first = min(ramp.u.size, ramp.n_on + 1 + max(ramp.n_on // 10, 10))
    for n in (n_first, ramp.u.size):
        _, v = simulate(params, ramp.u[:n], ramp.dt, check=False)
        speed = np.nan_to_num(np.abs(v[:-1]), nan=np.inf)
        idx = np.flatnonzero(speed > RAMP_ONSET_V)
        if idx.size or n == ramp.u.size:
            break
    if idx.size == 0:
        return float(ramp.u[-1])
    k = int(idx[0])
    if k == 0:
        return float(ramp.u[0])
    frac = (RAMP_ONSET_V - speed[k - 1]) / (speed[k] - speed[k - 1])
    return float(ramp.u[k - 1] + frac * (ramp.u[k] - ramp.u[k - 1]))


@dataclasses.dataclass
class BreakawayFit:
    value: dict
    ci95: dict
    #: the best values, also of those the onsets do not pin
    best: dict
    residuals_n: list
    chi2: float
    notes: list


def _bk_theta(p: dict, free: Sequence[str]) -> np.ndarray:
    full = {"fs": math.log(max(p["fs"] - p["fc"], 1e-6)),
            "vs": math.log(p["vs"]),
            "kba": math.log(min(max(p["kba"], 1e-5), 1 - 1e-5)
                            / (1.0 - min(max(p["kba"], 1e-5), 1 - 1e-5)))}
    return np.array([full[k] for k in free])


def _bk_params(th: np.ndarray, fixed: dict, free: Sequence[str]) -> dict:
    lo = np.array([BK_LO[BK_NAMES.index(k)] for k in free])
    hi = np.array([BK_HI[BK_NAMES.index(k)] for k in free])
    th = np.clip(th, lo, hi)
    p = dict(fixed)
    for k, t in zip(free, th):
        if k == "fs":
            p["fs"] = fixed["fc"] + math.exp(t)
        elif k == "vs":
            p["vs"] = math.exp(t)
        else:
            p["kba"] = 1.0 / (1.0 + math.exp(-t))
    return p


def _bk_residual(p: dict, r: Ramp) -> float:
    f = ramp_onset_n(p, r)
    if r.censored:
        # only a model that slides before the peak is wrong
        return min(abs(f) - abs(r.f_on), 0.0) / r.sigma_n
    return (f - r.f_on) / r.sigma_n


def _bk_residuals(th, fixed, free, ramps) -> np.ndarray:
    p = _bk_params(th, fixed, free)
    return np.array([_bk_residual(p, r) for r in ramps])


#: the starting grid of the break-away fit: v_s [m/s], k_ba, and f_M as a
#: multiple of the largest onset force (a fast ramp breaks away below f_M)
BK_GRID_VS = np.geomspace(3e-5, 3e-2, 7)
BK_GRID_KBA = (0.3, 0.6, 0.9)
BK_GRID_FS = (1.0, 1.2, 1.6)
#: an interval wider than this is no estimate: hi / lo for f_M and v_s,
#: hi - lo for k_ba
BK_CI_MAX = {"fs": 1.2, "vs": 2.0, "kba": 0.2}
#: ... and one wider than this is none (the value is not reported)
BK_CI_OPEN = {"fs": 2.0, "vs": 30.0, "kba": 0.6}


def _intervals(params, th: np.ndarray, cov: np.ndarray, tq: float, lo: np.ndarray,
               hi: np.ndarray, names: Sequence[str], source: str) -> tuple[dict, dict, list]:
    """Values, 95 % intervals (coordinate j at +-tq standard deviations,
    mapped by params(theta) -> dict) and notes of the fitted names: a
    coordinate at its bound, with no finite deviation, or an interval wider
    than BK_CI_OPEN (hi / lo; k_ba's hi - lo) gives None and "not
    identified"; one wider than BK_CI_MAX a note that it is pinned
    loosely."""
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    best = params(th)
    value, ci, notes = {}, {}, []
    for j, k in enumerate(names):
        step = np.where(np.arange(th.size) == j, tq * sd[j], 0.0)
        pa, pb = params(th - step)[k], params(th + step)[k]
        lo_k, hi_k = min(pa, pb), max(pa, pb)
        at_bound = th[j] <= lo[j] + 1e-9 or th[j] >= hi[j] - 1e-9
        if k == "kba":
            spread = hi_k - lo_k
        else:
            spread = hi_k / lo_k if lo_k > 0 else math.inf
        if at_bound or not (sd[j] > 0 and math.isfinite(sd[j])) or \
                not spread <= BK_CI_OPEN.get(k, math.inf):
            notes.append(f"{k}: {source} do not pin it (best {best[k]:.4g}, 95 % interval "
                         f"{lo_k:.4g} .. {hi_k:.4g}); not identified")
            value[k], ci[k] = None, None
        else:
            if not spread <= BK_CI_MAX.get(k, math.inf):
                notes.append(f"{k}: {source} pin it loosely ({best[k]:.4g}, 95 % interval "
                             f"{lo_k:.4g} .. {hi_k:.4g})")
            value[k], ci[k] = best[k], (lo_k, hi_k)
    return value, ci, notes


def fit_breakaway(fixed: dict, ramps: Sequence[Ramp], free: Sequence[str] = BK_NAMES,
                  max_iter: int = 40, start: dict | None = None) -> BreakawayFit:
    """f_M, v_s and k_ba (those of ``free``) from the onset forces of the
    break-away ramps, by least squares on the model's onsets (the plant
    model simulated over each ramp), the rest of the model in ``fixed``
    (m, sigma0, sigma1, sigma2, fc, and fs, vs, kba where not free).  A
    grid over the free parameters starts Levenberg-Marquardt; the 95 %
    intervals are the Gauss-Newton covariance, its scale the larger of the
    residuals' variance and the onsets' own (Ramp.sigma_n).  A parameter
    the onsets do not pin (its interval is wider than BK_CI_MAX,
    or is open) is returned as None with a note."""
    free = tuple(k for k in BK_NAMES if k in free)
    if not ramps:
        raise BadInput("no break-away ramp to fit")
    if not free:
        raise BadInput("nothing to fit")
    need = ("m", "sigma0", "sigma1", "sigma2", "fc") + tuple(
        k for k in BK_NAMES if k not in free)
    for k in need:
        if not (k in fixed and fixed[k] is not None and math.isfinite(fixed[k])):
            raise BadInput(f"the break-away fit needs {k}")
    if all(r.censored for r in ramps):
        raise BadInput("no break-away ramp slid: the onsets give no force to fit")
    f_top = max(abs(r.f_on) for r in ramps if not r.censored)
    grid = {"fs": [max(g * f_top, fixed["fc"] * 1.0001) for g in BK_GRID_FS],
            "vs": list(BK_GRID_VS), "kba": list(BK_GRID_KBA)}
    base = dict(fixed)
    base.setdefault("fs", f_top)
    base.setdefault("vs", 1e-3)
    base.setdefault("kba", 0.5)
    import itertools
    combos = list(itertools.product(*(grid[k] for k in free)))
    if start is not None:
        combos.insert(0, tuple(start[k] for k in free))
    best, _ = _least_cost(lambda q: _bk_residuals(q, fixed, free, ramps),
                          (_bk_theta(dict(base, **dict(zip(free, combo))), free)
                           for combo in combos))
    if best is None:
        raise BadInput("the plant refuses every starting point of the break-away fit")
    lo = np.array([BK_LO[BK_NAMES.index(k)] for k in free])
    hi = np.array([BK_HI[BK_NAMES.index(k)] for k in free])
    fixed_all = dict(base, **{k: fixed[k] for k in fixed})
    th, r, jac, cost, _ = _lm(lambda q: _bk_residuals(q, fixed_all, free, ramps), best,
                              lo, hi, max_iter, rel_step=1e-3)
    n, npar = r.size, th.size
    s2 = max(cost / (n - npar), 1.0) if n > npar else 1.0
    from .ident import t975
    tq = t975(n - npar) if n > npar else 1.96
    cov = s2 * np.linalg.pinv(jac.T @ jac)
    p_best = _bk_params(th, fixed_all, free)
    value, ci, notes = _intervals(lambda q: _bk_params(q, fixed_all, free), th, cov, tq,
                                  lo, hi, free, "the break-away onsets")
    res = [float(q) * rr.sigma_n for q, rr in zip(r, ramps)]
    return BreakawayFit(value, ci, {k: p_best[k] for k in free}, res, cost, notes)


def _least_cost(fun, candidates) -> tuple[np.ndarray | None, float]:
    """The candidate theta of least cost (the squared residuals fun gives)
    and its cost; one the plant refuses is passed over; (None, inf) when it
    refuses them all."""
    best, best_c = None, math.inf
    for th in candidates:
        try:
            r = fun(th)
        except BadInput:
            continue
        c = float(r @ r)
        if c < best_c:
            best, best_c = th, c
    return best, best_c


def _lm(fun, th: np.ndarray, lo: np.ndarray, hi: np.ndarray, max_iter: int,
        rel_step: float = 1e-4, spent=None):
    """Levenberg-Marquardt on residuals fun(theta) inside [lo, hi]:
    (theta, residuals, Jacobian, cost, iterations).  A candidate the plant
    refuses, or whose cost is not finite, is a failed step.  spent() true
    (a work budget used up) ends it before the next iteration, with the
    Jacobian at the point it returns."""
    th = np.clip(th, lo, hi)
    r = fun(th)
    cost = float(r @ r)
    lam = 1e-3
    jac = np.zeros((r.size, th.size))
    it = 0
    for it in range(1, max_iter + 1):
        jac = _jacobian(fun, th, r, rel_step)
        if spent is not None and spent():
            break
        jtj, g = jac.T @ jac, jac.T @ r
        improved = done = False
        for _ in range(12):
            cand = np.clip(th + np.linalg.solve(jtj + lam * np.diag(np.diag(jtj) + 1e-30), -g),
                           lo, hi)
            try:
                rc = fun(cand)
            except BadInput:
                lam *= 10.0
                continue
            with np.errstate(over="ignore", invalid="ignore"):
                c = float(rc @ rc)
            if not math.isfinite(c):
                lam *= 10.0
                continue
            if c < cost:
                done = cost - c < 1e-10 * cost
                th, r, cost, lam, improved = cand, rc, c, max(lam / 10.0, 1e-9), True
                break
            lam *= 10.0
        if not improved or done:
            break
    return th, r, jac, cost, it


#: what the joint fit may free beyond OE_NAMES
JOINT_EXTRA = ("fs", "vs")
#: its starting grid: k_ba, and f_M - f_m as multiples of the start's (the
#: break-away fit's best); f_M also at BK_GRID_FS times the largest onset
#: force, as the break-away fit's own grid (its best can lie in a corner,
#: f_M at its bound over a v_s under a micrometre a second, where no
#: multiple reaches the onsets')
JOINT_GRID_KBA = (0.3, 0.5, 0.7, 0.9)
JOINT_GRID_FS = (0.7, 1.0, 1.5)
#: the joint fit starts from the first fit's sigma1 times each of these
JOINT_SIGMA1_STARTS = (1.0, 3.0, 0.33)
#: and from the sigma1 of each of these damping ratios of the bristles on
#: the mass (sigma1 = 2 zeta sqrt(sigma0 m), sigma0 the first fit's), each
#: with a grid of its own, where no start lies within JOINT_SIGMA1_APART of
#: it: the valley of the plant in f_M, v_s and k_ba is found from a grid at
#: a sigma1 within some 0.8 to 1.3 times the plant's, and the first fit
#: (below f_m) can be off by more than ten times
JOINT_SIGMA1_ZETAS = (0.1, 0.15, 0.22, 0.33, 0.5, 0.75, 1.0)
JOINT_SIGMA1_APART = 1.4
#: its work budget: RK4 steps of the plant model (simulate), some 10 s of
#: one core per 1e8.  A joint fit of the sweep's plants took up to 1.3e9
#: (work_steps) from the multiples' starts; the damping ratios' starts
#: take 1e9 more on plant 2038 (10.4 kg, sigma0 1.07e6 N/m) and bring 2037
#: (31 kg, 1.35e6 N/m) to the budget after 6 of its 7 starts; the stiffest
#: (seed 2033, sigma0 6.2e6 N/m on 0.74 kg, 640 substeps a tick) some
#: 1e10, 15 min.  Past the budget the fit stops where it is (no further
#: start, no further iteration), with a note
JOINT_WORK_MAX_STEPS = 3e9


def sigma1_starts(start: dict, fixed: dict,
                  zetas: Sequence[float] | None = None) -> list[tuple[float, bool]]:
    """The joint fit's sigma1 starts [N s/m], each with whether it searches
    a grid of its own: start's sigma1 times each of JOINT_SIGMA1_STARTS
    (the first's grid serves them all), then 2 zeta sqrt(sigma0 m) for
    each zeta of zetas (None: JOINT_SIGMA1_ZETAS; sigma0 start's, m
    fixed's) that lies more than JOINT_SIGMA1_APART from every start
    before it."""
    out = [(start["sigma1"] * f, False) for f in JOINT_SIGMA1_STARTS]
    crit = 2.0 * math.sqrt(start["sigma0"] * fixed["m"])
    for z in JOINT_SIGMA1_ZETAS if zetas is None else zetas:
        s1 = z * crit
        if all(abs(math.log(s1 / s)) > math.log(JOINT_SIGMA1_APART) for s, _ in out):
            out.append((s1, True))
    return out


@dataclasses.dataclass
class JointFit:
    value: dict
    ci95: dict
    #: the best values, also of those not pinned
    best: dict
    rms_residual_m: float
    onset_residuals_n: list
    notes: list


def fit_joint(fixed: dict, segs: Sequence[Segment], ramps: Sequence[Ramp],
              extra: Sequence[str], weight_m: float, start: dict,
              max_iter: int = 40, work_max_steps: float = JOINT_WORK_MAX_STEPS,
              zetas: Sequence[float] | None = None) -> JointFit:
    """sigma0, sigma1, k_ba and those of ``extra`` (f_M, v_s) by output
    error over the pre-sliding segments (their positions, each residual
    over weight_m [m]: the first fit's residual scale) and the break-away
    ramps' onsets (each over its Ramp.sigma_n) together, from start (k_ba,
    f_M and v_s first alone, from the best of a grid, sigma0 and sigma1
    held, from the best cell of a grid and from the best of the descents
    from each k_ba's best cell; then all from each, the lowest cost
    kept), from each sigma1 of sigma1_starts(start, fixed, zetas) (the
    lowest cost kept; zetas () leaves the damping ratios' starts out).
    The onsets give f_M and v_s where the holds did not
    see the dip; the creep of the bristles before them shows k_ba and v_s.
    95 % intervals from the Gauss-Newton covariance (its scale below); a
    parameter whose interval is wider than BK_CI_OPEN is returned as None,
    with a note.  Past work_max_steps RK4 steps of the model the fit stops
    where it is (the best so far, its intervals at that point), with a
    note."""
    extra = tuple(k for k in JOINT_EXTRA if k in extra)
    work_start = work_steps()

    def spent() -> bool:
        return work_steps() - work_start > work_max_steps
    names = OE_NAMES + extra
    if not segs:
        raise BadInput("no pre-sliding segment to fit")
    if not (weight_m > 0 and math.isfinite(weight_m)):
        raise BadInput("the position residuals' weight must be > 0")
    lo = np.concatenate([THETA_LO, [BK_LO[BK_NAMES.index(k)] for k in extra]])
    hi = np.concatenate([THETA_HI, [BK_HI[BK_NAMES.index(k)] for k in extra]])

    def params(th: np.ndarray) -> dict:
        th = np.clip(th, lo, hi)
        p = dict(fixed, **_from_theta(th[:3]))
        return _bk_params(th[3:], p, extra) if extra else p

    def fun(th: np.ndarray) -> np.ndarray:
        p = params(th)
        # a trial plant that slides where the axis did not is off by the
        # slide: bounded, so that one such segment cannot swamp the rest
        out = [np.clip((_sim_x(p, s) - s.x) / weight_m, -RESIDUAL_CLIP, RESIDUAL_CLIP)
               for s in segs]
        out.append(np.array([_bk_residual(p, r) for r in ramps]))
        return np.concatenate(out)

    sub = [2] + list(range(3, 3 + len(extra)))
    import itertools
    slid = [abs(r.f_on) for r in ramps if not r.censored]
    f_top = max(slid) if slid else fixed["fc"] * 1.5

    def descend(start_now: dict, cells: list | None):
        """k_ba (and f_M, v_s) alone, sigma0 and sigma1 held where
        start_now puts them, by Levenberg-Marquardt from each of cells
        (None: from the grid's best cell and from the best of the descents
        from each k_ba's best cell); then all together from each, the
        lowest cost kept.  Returns _lm's and the cells."""
        p0 = dict(fixed, **start_now)
        th0 = np.concatenate([_to_theta(p0), _bk_theta(p0, extra) if extra else []])

        def fun_sub(q: np.ndarray) -> np.ndarray:
            full = th0.copy()
            full[sub] = q
            return fun(full)

        descended = {}
        if cells is None:
            grid = {"kba": [math.log(k / (1 - k)) for k in JOINT_GRID_KBA],
                    "fs": [th0[3 + extra.index("fs")] + math.log(f) for f in JOINT_GRID_FS]
                    + [math.log(max(g * f_top - fixed["fc"], 1e-6)) for g in BK_GRID_FS]
                    if "fs" in extra else [],
                    "vs": [math.log(v) for v in BK_GRID_VS] if "vs" in extra else []}
            # k_ba's and v_s's axes with the start's own value too (the
            # onsets can pin v_s between the grid's points, where its
            # neighbours fit badly); f_M's holds it (a factor 1).  The
            # grid's cost is a poor guide across k_ba: a cell that fits
            # badly can lie in the valley of the plant, the best cell in
            # another (the sweep's plant 2035: k_ba 0.86 from the best
            # cell, 0.63 = the plant's from k_ba 0.3's, a fourth of the
            # cost), so each k_ba's best cell descends too, and the best
            # of those goes on beside the grid's best
            axes = [grid[k] + ([] if k == "fs" else [th0[3 + i]]) for i, k in enumerate(extra)]
            grid_best, grid_c = None, math.inf
            kba_best, kba_c = None, math.inf
            for kba in grid["kba"] + [th0[2]]:
                if spent() and grid_best is not None:
                    break
                cell_q, cell_c = _least_cost(fun_sub, (np.array((kba,) + combo)
                                                       for combo in itertools.product(*axes)))
                if cell_q is None:
                    continue
                q_k, _, _, c_k, _ = _lm(fun_sub, cell_q, lo[sub], hi[sub], max_iter, spent=spent)
                descended[id(cell_q)] = q_k
                if cell_c < grid_c:
                    grid_best, grid_c = cell_q, cell_c
                if c_k < kba_c:
                    kba_best, kba_c = cell_q, c_k
            if grid_best is None:
                grid_best = th0[sub]
            cells = [grid_best] + ([kba_best] if kba_best is not None
                                   and kba_best is not grid_best else [])
        best = None
        for cell in cells:
            if best is not None and spent():
                break
            q = descended.get(id(cell))
            if q is None:
                q, _, _, _, _ = _lm(fun_sub, cell, lo[sub], hi[sub], max_iter, spent=spent)
            th_now = th0.copy()
            th_now[sub] = q
            got = _lm(fun, th_now, lo, hi, max_iter, spent=spent)
            if best is None or got[3] < best[3]:
                best = got
        return best, cells

    # from the start's sigma1 and from multiples of it: the fit below f_m
    # sees the bristles' damping only as a lag of sigma1 / sigma0 behind the
    # slow ramps (under a sample on stiff bristles) and with f_M and k_ba
    # not yet known, so its sigma1 can lie in another valley of the joint
    # cost than the onsets and the creep put it; the lowest cost wins (the
    # grid of k_ba, f_M and v_s at the first: the later multiples descend
    # from its cells; the damping ratios' starts each search a grid of
    # their own)
    starts = sigma1_starts(start, fixed, zetas)
    found = None
    cells = None
    starts_run = 0
    for s1, own_grid in starts:
        if found is not None and spent():
            break
        starts_run += 1
        try:
            got, got_cells = descend(dict(start, sigma1=s1), None if own_grid else cells)
        except BadInput:
            continue
        if cells is None:
            cells = got_cells
        if found is None or got[3] < found[3]:
            found = got
    if found is None:
        raise BadInput("the joint fit found no plant that follows the segments")
    th, r, jac, cost, _ = found
    n, npar = r.size, th.size
    # the scale of the covariance: the larger of the weights' own, the
    # positions' residual variance times their correlation length (as the
    # first fit's, fit_presliding) and the onsets' mean chi^2
    n_x = sum(s.x.size for s in segs)
    r_x, r_on = r[:n_x], r[n_x:]
    s2 = max(1.0, float(r_x @ r_x) / max(n_x - npar, 1) * _corr_length(r_x),
             float(r_on @ r_on) / r_on.size if r_on.size else 0.0)
    cov = s2 * np.linalg.pinv(jac.T @ jac)
    best = params(th)
    value, ci, notes = _intervals(params, th, cov, 1.96, lo, hi, names,
                                  "the pre-sliding and the break-away onsets")
    if spent():
        notes.append(f"the joint fit stopped at its work budget ({work_max_steps:.3g} RK4 steps "
                     f"of the model, {work_steps() - work_start:.3g} run; "
                     f"{starts_run} of {len(starts)} sigma1 starts): its values "
                     f"are where it stopped, not a converged fit")
    rms = float(np.sqrt(np.mean(r_x ** 2))) * weight_m
    onsets = [float(q) * rr.sigma_n for q, rr in zip(r[n_x:], ramps)]
    return JointFit(value, ci, {k: best[k] for k in names}, rms, onsets, notes)


#: the profile check of the onsets: each of f_M and v_s held at these
#: multiples of its best, the others refitted
PROFILE_FACTORS = {"fs": (0.6, 0.8, 1.25, 1.6, 2.5), "vs": (0.1, 0.3, 0.6, 1.6, 3.0, 10.0)}
#: chi^2 of one parameter at 95 %
CHI2_95_1 = 3.84


def profile_widen(fixed: dict, ramps: Sequence[Ramp], best: dict,
                  ci: dict) -> tuple[dict, list]:
    """The intervals of f_M and v_s widened to every multiple of their
    best (PROFILE_FACTORS) that the onsets cannot tell from it: with it
    held, the others refitted, the onsets' chi^2 rises by less than
    CHI2_95_1 times their variance.  The Gauss-Newton interval is the
    curvature at the best; where the onsets trade f_M against v_s along a
    curved valley it is too narrow.  Returns the intervals and a note per
    widened one."""
    p_best = dict(fixed, **best)
    r0 = np.array([_bk_residual(p_best, r) for r in ramps])
    n_free = 3
    s2 = max(float(r0 @ r0) / (len(ramps) - n_free), 1.0) if len(ramps) > n_free else 1.0
    out, notes = dict(ci), []
    for k in ("fs", "vs"):
        if ci.get(k) is None:
            continue
        lo, hi = ci[k]
        others = tuple(q for q in BK_NAMES if q != k)
        base = float(r0 @ r0)
        for f in PROFILE_FACTORS[k]:
            held = best[k] * f
            if k == "fs" and held <= fixed["fc"]:
                continue
            try:
                fit = fit_breakaway(dict(dict(fixed, **best), **{k: held}), ramps, others,
                                    max_iter=15, start=best)
            except (BadInput, np.linalg.LinAlgError):
                continue
            if fit.chi2 - base <= CHI2_95_1 * s2:
                lo, hi = min(lo, held), max(hi, held)
        if (lo, hi) != tuple(ci[k]):
            notes.append(f"{k}: the onsets fit as well with {k} from {lo:.4g} to {hi:.4g} "
                         f"(the others refitted): its interval widened to that")
        out[k] = (lo, hi)
    return out, notes
