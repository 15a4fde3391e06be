"""The dynamic friction parameters (sigma0, sigma1, k_ba) by output error:
the project's plant model (sil/sil_plant.c, through libepacsil.so's
``sil_plant_simulate``) is driven by the forces a drive applied during the
pre-sliding segments (force ramps at rest, below break-away), and its
position is compared with the measured one (docs/tools.md "epac-ident").

With the static map and the mass from the holds and ramps held fixed, the
three are found by Levenberg-Marquardt on log sigma0, log sigma1 and
logit k_ba (every value the search can reach is a valid plant). Each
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
#: RK4 steps per period of the force (the SIL's own, sil_world.h)
SUBSTEPS = 10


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


def simulate(params: dict, u: np.ndarray, dt: float, v0: float = 0.0,
             z0: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The plant's x and v [m, m/s] at the start of each of the forces u [N]
    (each held over dt [s]) and after the last, from x = 0; z0 defaults to
    u[0] / sigma0, the deflection at rest under the first force."""
    u = np.ascontiguousarray(u, dtype=float)
    if u.ndim != 1 or u.size == 0:
        raise BadInput("the forces must be a non-empty sequence")
    p = np.array([float(params[k]) for k in SIM_ORDER])
    if z0 is None:
        z0 = float(u[0]) / p[1]
    x = np.empty(u.size + 1)
    v = np.empty(u.size + 1)
    dp = ctypes.POINTER(ctypes.c_double)
    rc = _lib().sil_plant_simulate(p.ctypes.data_as(dp), float(v0), float(z0),
                                   u.ctypes.data_as(dp), u.size, float(dt), SUBSTEPS,
                                   x.ctypes.data_as(dp), v.ctypes.data_as(dp))
    if rc != 0:
        raise BadInput(f"the plant refuses these parameters or forces: {params}")
    return x, v


@dataclasses.dataclass
class Segment:
    """One pre-sliding segment: forces u [N] held over dt [s], and the
    measured position x [m] at the start of each period, from the
    segment's start."""
    u: np.ndarray
    x: np.ndarray
    dt: float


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


def _residuals(th: np.ndarray, fixed: dict, segs: Sequence[Segment]) -> np.ndarray:
    p = dict(fixed, **_from_theta(th))
    out = []
    for s in segs:
        x, _ = simulate(p, s.u, s.dt)
        out.append(x[:-1] - s.x)
    return np.concatenate(out)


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
        n = max(3, s.u.size // 5)
        du.append(s.u[:n] - s.u[0])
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
        jac = np.empty((r.size, th.size))
        for j in range(th.size):
            step = 1e-4 * max(1.0, abs(th[j]))
            t2 = th.copy()
            t2[j] += step
            jac[:, j] = (_residuals(t2, fixed, segs) - r) / step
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
