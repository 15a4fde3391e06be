"""Observer and controller gain checks of section 3 of the paper.

Everything here is plain numpy and returns plain data, so tests and other
tools can call it without the CLI. Matrices follow ``model.state_space``:
state (v, z), b a 2x1 column, c a 1x2 row, L a 2x1 column.

Polynomials are numpy coefficient arrays, highest power first
(``np.polyval`` order).

The PI velocity loop (mode 4, ``pi``; ``epac-gains pi``)
--------------------------------------------------------
The firmware's PI mode applies u = m (v_d' - k v~ - k_i int v~ dt), v~ = v - v_d,
with m the configured (model) mass, k [1/s] and k_i [1/s^2]. With the plant's
mass equal to the model's, m cancels and the loop is

    L(s) = (k + k_i/s) / s * exp(-s T_d) / (1 + s tau)

where tau [s] is an actuator's first-order lag (0: none) and T_d [s] the
loop's delay: dt/2 for the zero-order hold on the force, plus dt/2 more when
the measured velocity is the mean over the last period (an encoder's count
difference), so T_d = dt for an encoder ("mean") and dt/2 for a velocity
sampled at the tick ("sample"). The phase margin is PM = 180 deg + arg
L(j w_c) at the crossover |L(j w_c)| = 1, the gain margin 1/|L(j w_180)| at
the phase crossover arg L(j w_180) = -180 deg above w_c.

arg L(jw) = -90 deg - atan(k_i/(k w)) - w T_d - atan(w tau), so for a requested
crossover w_c [rad/s] and PM [deg] the PI's zero may take

    phi = 90 deg - PM - w_c T_d - atan(w_c tau),   which must lie in (0, 90) deg,

and then k_i = k w_c tan(phi) and, from |L(j w_c)| = 1,
k = w_c sqrt(1 + w_c^2 tau^2) cos(phi). phi <= 0 means no PI reaches that
margin at that bandwidth (the largest PM there is 90 deg - w_c T_d -
atan(w_c tau), with k_i -> 0); ``pi_design_bandwidth`` says so and gives the
largest PM at w_c and the largest w_c for PM. Given k and PM instead,
w cos(phi(w)) sqrt(1 + w^2 tau^2) rises monotonically from 0 to its value at
phi = 0, so w_c is found by bisection (``pi_design_gain``) and then k_i. The
firmware's default ``ki`` (EPAC_DEFAULT_KI) is this rule at k = 100 1/s,
PM = 45 deg, dt = 1 ms, tau = 0 and an encoder (T_d = dt): 9794.13 1/s^2.
``pi_margins`` measures the margins of any (k, k_i) on L(jw) over a fine
log-spaced grid, independently of the rule.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Sequence

import numpy as np

from .model import Params, observer_gain, state_space

# Relative tolerance for "this coefficient / real part is zero".
ZERO_RTOL = 1e-12
# Two roots closer than this (relative) are taken as a pole-zero cancellation.
CANCEL_RTOL = 1e-6
# Points of the logarithmic frequency grid of the Re G(jw) test.
GRID_POINTS = 4001


class NumericRangeError(ValueError):
    """Parameters whose figures do not fit in double precision (overflow to
    infinity or underflow to a division by zero); the message names them."""


def _num(x) -> str:
    """A number for a message: 12 significant digits or the exact shortest
    form, whichever is shorter (1e-320, not 9.99988671826e-321)."""
    x = complex(x)
    if x.imag != 0:
        return f"{_num(x.real)}{'+' if x.imag >= 0 else '-'}{_num(abs(x.imag))}j"
    return min((f"{x.real:.12g}", repr(x.real)), key=len)


#: Largest magnitude of an element of A, b, L or A - L c the checks accept:
#: they square such figures (the KY-lemma Q, w^2 Re G_o(jw), the
#: discriminant of the poles), and a square beyond ~1.8e308 overflows.
MAX_MAGNITUDE = 1e150


def require_finite(what: str, value, cause: str) -> None:
    """NumericRangeError unless every element of ``value`` is finite and at
    most MAX_MAGNITUDE in magnitude."""
    arr = np.asarray(value, dtype=complex)
    if not np.all(np.isfinite(arr)):
        raise NumericRangeError(f"{what} is not finite in double precision "
                                f"({cause})")
    big = float(np.max(np.abs(arr))) if arr.size else 0.0
    if big > MAX_MAGNITUDE:
        raise NumericRangeError(f"{what} has an element of magnitude {_num(big)}, "
                                f"more than the {_num(MAX_MAGNITUDE)} whose square "
                                f"double precision holds ({cause})")


# ---- eqs. (14)-(15): the observer error matrix and its poles ---------------

def observer_matrix(a: np.ndarray, c: np.ndarray, l: np.ndarray) -> np.ndarray:
    """A - L c, the error dynamics matrix of the observer (eqs. (14), (16))."""
    return a - l @ c


def observability_matrix(a: np.ndarray, c: np.ndarray) -> np.ndarray:
    """[c; cA; ...; cA^(n-1)]; (c, A) is observable when it has full rank."""
    n = a.shape[0]
    rows = [c]
    for _ in range(n - 1):
        rows.append(rows[-1] @ a)
    return np.vstack(rows)


def observability_rank(obs: np.ndarray) -> int:
    """Rank of the observability matrix with each row scaled by its largest
    element.

    Scaling a row does not change the rank, but it keeps numpy's tolerance
    (relative to the largest singular value) from calling a matrix like
    [[1, 0], [-1, -1e299]] (sigma0 = 1e300 N/m) rank 1."""
    scale = np.max(np.abs(obs), axis=1, keepdims=True)   # no overflow, unlike a norm
    rows = obs[scale[:, 0] > 0] / scale[scale[:, 0] > 0]
    return int(np.linalg.matrix_rank(rows)) if rows.size else 0


def is_hurwitz(eigenvalues: Sequence[complex], scale: float = 1.0) -> bool:
    """True when every eigenvalue has a real part below -tol (tol relative)."""
    tol = ZERO_RTOL * max(1.0, scale)
    return bool(np.all(np.real(np.asarray(eigenvalues)) < -tol))


def place_observer_poles(a: np.ndarray, c: np.ndarray,
                         poles: Sequence[complex]) -> np.ndarray:
    """L such that eig(A - L c) = poles (Ackermann's formula, dual form).

    L = phi(A) O^-1 e_n with phi the monic polynomial with the given roots and
    O the observability matrix. Complex poles must come in conjugate pairs.
    Raises ValueError when that fails or (c, A) is not observable.
    """
    n = a.shape[0]
    poles = np.asarray(poles, dtype=complex)
    if poles.shape != (n,):
        raise ValueError(f"need {n} poles, got {poles.size}")
    if not np.all(np.isfinite(poles)):
        raise ValueError("poles must be finite")
    if not _is_conjugate_closed(poles):
        raise ValueError("complex poles must come as a conjugate pair, "
                         "e.g. -3+2j -3-2j")
    with np.errstate(over="ignore", invalid="ignore"):
        phi = np.real(np.poly(poles))
    text = ", ".join(_num(z) for z in poles)
    require_finite("the characteristic polynomial of the poles", phi,
                   f"poles {text}: too large")
    obs = observability_matrix(a, c)
    if observability_rank(obs) < n:
        raise ValueError("(c, A) is not observable: poles cannot be placed")
    phi_a = np.zeros_like(a)
    for coeff in phi:                     # Horner: phi(A)
        phi_a = phi_a @ a + coeff * np.eye(n)
    e_n = np.zeros((n, 1))
    e_n[-1, 0] = 1.0
    with np.errstate(over="ignore", invalid="ignore"):
        l = phi_a @ np.linalg.solve(obs, e_n)
    require_finite("the observer gain L", l, f"poles {text}: too large")
    return l


def _is_conjugate_closed(values: np.ndarray) -> bool:
    scale = max(1.0, float(np.max(np.abs(values))))
    tol = 1e-9 * scale
    left = sorted(values, key=lambda z: (z.real, z.imag))
    right = sorted(np.conj(values), key=lambda z: (z.real, z.imag))
    return all(abs(x - y) <= tol for x, y in zip(left, right))


# ---- G_o(s) = c (sI - A + Lc)^-1 b and its SPR test ---------------------------

def transfer_function(f: np.ndarray, b: np.ndarray,
                      c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and monic denominator of c (sI - F)^-1 b.

    Uses det(sI - F + b c) = det(sI - F) (1 + c (sI - F)^-1 b), so the
    numerator is poly(F - b c) - poly(F); its leading (s^n) term is zero and
    is dropped, leaving n coefficients (s^(n-1) ... s^0).
    """
    den = np.real(np.poly(f))
    num = np.real(np.poly(f - b @ c)) - den
    return num[1:], den


def strip_leading_zeros(poly: np.ndarray) -> np.ndarray:
    """Drop leading coefficients that are zero relative to the largest."""
    poly = np.asarray(poly, dtype=float)
    scale = float(np.max(np.abs(poly))) if poly.size else 0.0
    idx = 0
    while idx < poly.size - 1 and abs(poly[idx]) <= ZERO_RTOL * scale:
        idx += 1
    return poly[idx:]


def cancel_common_roots(num: np.ndarray, den: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray, list[complex]]:
    """Cancel numerator roots that coincide with denominator roots.

    Returns the reduced numerator, the reduced monic denominator and the
    cancelled roots. This is the minimal form of G_o, e.g. first order when
    one observer pole is placed on the zero -sigma0/sigma1.
    """
    num = strip_leading_zeros(num)
    zeros = list(np.roots(num))
    poles = list(np.roots(den))
    cancelled = []
    for z in list(zeros):
        for p in poles:
            if abs(z - p) <= CANCEL_RTOL * (1.0 + abs(p)):
                cancelled.append(complex(p))
                zeros.remove(z)
                poles.remove(p)
                break
    gain = num[0]
    red_num = gain * np.real(np.poly(zeros)) if zeros else np.array([gain])
    red_den = np.real(np.poly(poles)) if poles else np.array([1.0])
    return red_num, red_den, cancelled


def real_part(num: np.ndarray, den: np.ndarray,
              omega: np.ndarray) -> np.ndarray:
    """Re G(jw) on the given frequencies [rad/s]."""
    s = 1j * np.asarray(omega, dtype=float)
    return np.real(np.polyval(num, s) / np.polyval(den, s))


def real_part_numerator(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    """R(x), x = w^2, with Re G(jw) = R(w^2) / |den(jw)|^2.

    Re[n(jw) d(-jw)] is the even part of n(s) d(-s) at s = jw; its s^(2k)
    coefficient e_2k becomes (-1)^k e_2k on x^k.
    """
    d_neg = den * (-1.0) ** np.arange(den.size - 1, -1, -1)
    prod = np.polymul(num, d_neg)             # n(s) d(-s), highest first
    low_first = prod[::-1]
    coeffs = [(-1.0) ** k * low_first[2 * k]
              for k in range((low_first.size + 1) // 2)]
    return np.array(coeffs[::-1])


@dataclasses.dataclass
class SprResult:
    """Frequency-domain SPR test of a strictly proper G(s)."""

    relative_degree: int      # deg den - deg num
    hurwitz: bool             # denominator roots all in Re s < 0
    re_at_zero: float         # Re G(0) = G(0)
    grid_min_re: float        # min Re G(jw) over the log grid
    grid_argmin_w: float      # w [rad/s] where that minimum is
    grid_w_range: tuple[float, float]
    grid_points: int
    exact_positive: bool      # R(w^2) > 0 for all w >= 0 (roots of R)
    w2_re_limit: float        # lim w->inf w^2 Re G(jw) (relative degree 1)
    spr: bool

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def spr_frequency_test(num: np.ndarray, den: np.ndarray) -> SprResult:
    """G(s) = num/den strictly proper is SPR iff (Ioannou and Tao, 1987):

    * den is Hurwitz,
    * Re G(jw) > 0 for every real w, and
    * lim_{w->inf} w^2 Re G(jw) > 0, which needs relative degree 1.

    The second point is checked on a log grid around the poles and zeros
    (reported) and exactly, through the real roots of R(x), x = w^2.
    """
    num = strip_leading_zeros(num)
    den = np.asarray(den, dtype=float)
    den = den / den[0]
    rel_deg = (den.size - 1) - (num.size - 1)
    poles = np.roots(den)
    zeros = np.roots(num) if num.size > 1 else np.array([])
    hurwitz = is_hurwitz(poles, float(np.max(np.abs(den))))

    if abs(den[-1]) > 0.0:
        re0 = float(num[-1] / den[-1])
    else:
        re0 = math.nan

    corners = np.abs(np.concatenate([poles, zeros]))
    corners = corners[corners > 0.0]
    w_lo = 1e-3 * float(np.min(corners)) if corners.size else 1e-3
    w_hi = 1e3 * float(np.max(corners)) if corners.size else 1e3
    grid = np.logspace(math.log10(w_lo), math.log10(w_hi), GRID_POINTS)
    re = real_part(num, den, grid)
    i_min = int(np.argmin(re))

    r = real_part_numerator(num, den)
    exact = _positive_on_half_line(r)

    if rel_deg == 1:
        # Markov expansion G = g1/s + g2/s^2 + ... gives Re G(jw) =
        # -g2/w^2 + O(w^-4), so w^2 Re G -> -g2. With num = n1 s^(n-1) +
        # n2 s^(n-2) + ... and monic den = s^n + d1 s^(n-1) + ...:
        # g1 = n1, g2 = n2 - n1 d1, hence the limit n1 d1 - n2.
        n_top, n_next = num[0], (num[1] if num.size > 1 else 0.0)
        d1 = den[1]
        w2_limit = float(n_top * d1 - n_next)
    else:
        w2_limit = math.nan

    spr = bool(hurwitz and rel_deg == 1 and num[0] > 0.0 and exact
               and re[i_min] > 0.0 and w2_limit > 0.0)
    return SprResult(rel_deg, hurwitz, re0, float(re[i_min]),
                     float(grid[i_min]), (float(grid[0]), float(grid[-1])),
                     GRID_POINTS, exact, w2_limit, spr)


def _positive_on_half_line(r: np.ndarray) -> bool:
    """True when the polynomial r(x) > 0 for every x >= 0."""
    r = strip_leading_zeros(r)
    if not r[-1] > 0.0:                      # r(0)
        return False
    if r.size == 1:
        return True
    for root in np.roots(r):
        mag = abs(root)
        if abs(root.imag) <= 1e-9 * max(1.0, mag) and root.real >= 0.0:
            return False
    return bool(r[0] > 0.0)


# ---- KY lemma, eq. (15): P(A - Lc) + (A - Lc)^T P = -Q, P b = c^T ------------

@dataclasses.dataclass
class KypResult:
    """Best certificate found for the KY lemma of eq. (15)."""

    found: bool               # P > 0 and Q > 0 with P b = c^T
    P: np.ndarray
    Q: np.ndarray
    lambda_min_Q: float       # the paper's lambda_m for this P
    lambda_min_P: float
    free_parameter: float     # t in P = P0 + t N
    attained: bool            # the maximum of lambda_min(Q) is attained
    pb_residual: float        # max |P b - c^T|
    note: str

    def as_dict(self) -> dict:
        out = dataclasses.asdict(self)
        out["P"] = self.P.tolist()
        out["Q"] = self.Q.tolist()
        return out


def _sym_from_vec(theta: np.ndarray, n: int) -> np.ndarray:
    m = np.zeros((n, n))
    idx = np.triu_indices(n)
    m[idx] = theta
    return m + np.triu(m, 1).T


def kyp_certificate(f: np.ndarray, b: np.ndarray, c: np.ndarray) -> KypResult:
    """Search P = P^T with P b = c^T that maximises lambda_min(Q).

    P has n(n+1)/2 unknowns and P b = c^T gives n linear equations; for the
    2-state model that leaves one free parameter t: P(t) = P0 + t N, and
    Q(t) = -(P(t) F + F^T P(t)) is affine in t, so lambda_min(Q(t)) is
    concave and has one maximum (found by bracketing and golden section).
    Only Q is maximised: when F is Hurwitz, Q > 0 forces P > 0 (Lyapunov);
    when F is not, no P > 0 gives Q > 0 (inertia theorem), so P > 0 is
    checked afterwards, not searched for.
    """
    n = f.shape[0]
    iu = np.triu_indices(n)
    # Linear map theta -> P b, column by column of the unknowns.
    cols = []
    for j in range(len(iu[0])):
        e = np.zeros(len(iu[0]))
        e[j] = 1.0
        cols.append((_sym_from_vec(e, n) @ b).ravel())
    m_lin = np.column_stack(cols)
    rhs = c.ravel()
    theta0, *_ = np.linalg.lstsq(m_lin, rhs, rcond=None)
    residual0 = float(np.max(np.abs(m_lin @ theta0 - rhs)))
    if residual0 > 1e-9 * max(1.0, float(np.max(np.abs(rhs)))):
        p0 = _sym_from_vec(theta0, n)
        q0 = -(p0 @ f + f.T @ p0)
        return KypResult(False, p0, q0, float(np.min(np.linalg.eigvalsh(q0))),
                         float(np.min(np.linalg.eigvalsh(p0))), 0.0, False,
                         residual0, "P b = c^T has no symmetric solution")
    _, sv, vt = np.linalg.svd(m_lin)
    rank = int(np.sum(sv > 1e-12 * max(1.0, float(sv[0]))))
    null = vt[rank:]                          # rows span the null space
    if null.shape[0] == 0:
        t_best, attained = 0.0, True
        direction = np.zeros_like(theta0)
    elif null.shape[0] == 1:
        direction = null[0]
        def lam(t: float) -> float:
            p = _sym_from_vec(theta0 + t * direction, n)
            return float(np.min(np.linalg.eigvalsh(-(p @ f + f.T @ p))))
        t_best, attained = _maximise_concave(lam)
    else:
        raise ValueError("KYP search handles one free parameter (2 states); "
                         f"this system leaves {null.shape[0]}")
    p = _sym_from_vec(theta0 + t_best * direction, n)
    q = -(p @ f + f.T @ p)
    lam_q = float(np.min(np.linalg.eigvalsh(q)))
    lam_p = float(np.min(np.linalg.eigvalsh(p)))
    res = float(np.max(np.abs(p @ b - c.T)))
    found = lam_q > 0.0 and lam_p > 0.0
    if found and attained:
        note = ("P > 0 and Q > 0 with P b = c^T; P maximises lambda_min(Q) "
                "over all such P")
    elif found:
        note = ("P > 0 and Q > 0 with P b = c^T; lambda_min(Q) only tends "
                "to its supremum as P grows (a cancelled pole-zero pair), "
                f"this P is within {PLATEAU_RTOL:g} of it")
    else:
        note = ("no P with P b = c^T gives Q > 0 and P > 0 "
                f"(the best lambda_min(Q) over the family is {lam_q:.6g})")
    return KypResult(found, p, q, lam_q, lam_p, float(t_best), attained, res,
                     note)


# A doubling step that raises the concave objective by less than this
# (relative) means a plateau: the supremum is approached, not attained.
PLATEAU_RTOL = 1e-3


def _maximise_concave(fun, step: float = 1.0, max_doublings: int = 200,
                      iterations: int = 300) -> tuple[float, bool]:
    """Arg-max over the real line of a concave function (golden section).

    Returns (t, attained). When the function keeps rising towards an
    asymptote (a pole-zero cancellation does that to lambda_min(Q)), the
    search stops where one more doubling of t gains less than PLATEAU_RTOL
    and reports attained = False.
    """
    f0 = fun(0.0)
    if fun(step) > f0:
        direction = 1.0
    elif fun(-step) > f0:
        direction = -1.0
    else:
        lo, hi = -step, step
        direction = 0.0
    if direction != 0.0:
        prev, cur, f_cur = 0.0, direction * step, fun(direction * step)
        h = step
        for _ in range(max_doublings):
            h *= 2.0
            nxt = cur + direction * h
            f_nxt = fun(nxt)
            if f_nxt <= f_cur:
                break
            if f_cur > 0.0 and f_nxt - f_cur < PLATEAU_RTOL * abs(f_cur):
                return nxt, False
            prev, cur, f_cur = cur, nxt, f_nxt
        else:
            return cur, False
        lo, hi = sorted((prev, cur + direction * h))
    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    x1 = hi - ratio * (hi - lo)
    x2 = lo + ratio * (hi - lo)
    f1, f2 = fun(x1), fun(x2)
    for _ in range(iterations):
        if hi - lo <= 1e-13 * (1.0 + abs(lo) + abs(hi)):
            break
        if f1 < f2:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + ratio * (hi - lo)
            f2 = fun(x2)
        else:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - ratio * (hi - lo)
            f1 = fun(x1)
    return 0.5 * (lo + hi), True


# ---- the paper's sufficient stability inequalities (end of section 3) -------

@dataclasses.dataclass
class InequalityResult:
    """k_o > (s0 V_M/f_m)^2/(0.5 l_m), k > (s1 s0 V_M/(m f_m) + s0/m)^2/(0.25 l_m)."""

    vmax: float               # V_M [m/s], bound on |v|
    lambda_m: float           # smallest eigenvalue of Q used
    ko_numerator: float       # (s0 V_M / f_m)^2
    k_numerator: float        # (s1 s0 V_M / (m f_m) + s0/m)^2 [1/s^2]
    ko_bound: float           # right-hand side for k_o
    k_bound: float            # right-hand side for k [1/s]
    ko: float
    k: float
    ko_met: bool
    k_met: bool

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def stability_inequalities(p: Params, lambda_m: float,
                           vmax: float) -> InequalityResult:
    """The two sufficient conditions for W-dot <= 0 with |v| < V_M.

    They are sufficient only; the paper's own gains do not meet them. With
    lambda_m <= 0 there is no bound (reported as infinity, not met).
    """
    # x * x, not x ** 2: a float power raises OverflowError, a product
    # overflows to inf (a bound that cannot be met).
    ko_base = p.sigma0 * vmax / p.fc
    k_base = p.sigma1 * p.sigma0 * vmax / (p.m * p.fc) + p.sigma0 / p.m
    ko_num = ko_base * ko_base
    k_num = k_base * k_base
    if lambda_m > 0.0:
        ko_bound = ko_num / (0.5 * lambda_m)
        k_bound = k_num / (0.25 * lambda_m)
    else:
        ko_bound = k_bound = math.inf
    return InequalityResult(vmax, lambda_m, ko_num, k_num, ko_bound, k_bound,
                            p.ko, p.k, bool(p.ko > ko_bound),
                            bool(p.k > k_bound))


# ---- everything at once -------------------------------------------------------

@dataclasses.dataclass
class Analysis:
    """All figures of one gain check, as reported by epac-gains."""

    params: Params
    vmax: float
    A: np.ndarray
    b: np.ndarray
    c: np.ndarray
    L: np.ndarray
    obs_matrix: np.ndarray
    obs_rank: int
    observable: bool
    F: np.ndarray                 # A - L c
    poles: np.ndarray             # eig(A - L c)
    hurwitz: bool
    num: np.ndarray               # G_o numerator, s^(n-1) .. s^0
    den: np.ndarray               # G_o monic denominator
    zeros: np.ndarray
    min_num: np.ndarray           # after pole-zero cancellation
    min_den: np.ndarray
    cancelled: list
    spr: SprResult
    kyp: KypResult
    ineq: InequalityResult
    injection: dict               # the k_o sign of eq. (14), see injection_sign_check
    placed: list | None = None    # requested poles when L was placed

    def checks(self) -> dict[str, bool]:
        """The pass/fail checks that decide the exit code."""
        return {
            "observable": self.observable,
            "observer_hurwitz": self.hurwitz,
            "spr_frequency": self.spr.spr,
            "kyp_certificate": self.kyp.found,
        }

    def all_pass(self, strict: bool = False) -> bool:
        ok = all(self.checks().values())
        if strict:
            ok = ok and self.ineq.ko_met and self.ineq.k_met
        return ok

    def as_dict(self) -> dict:
        def cplx(values):
            return [[float(np.real(v)), float(np.imag(v))] for v in values]
        return {
            "params": self.params.as_dict(),
            "vmax_m_per_s": self.vmax,
            "placed_poles": cplx(self.placed) if self.placed else None,
            "A": self.A.tolist(),
            "b": self.b.ravel().tolist(),
            "c": self.c.ravel().tolist(),
            "L": self.L.ravel().tolist(),
            "observability_matrix": self.obs_matrix.tolist(),
            "observability_rank": self.obs_rank,
            "A_minus_Lc": self.F.tolist(),
            "observer_poles": cplx(self.poles),
            "G_o": {
                "num": self.num.tolist(),
                "den": self.den.tolist(),
                "zeros": cplx(self.zeros),
                "poles": cplx(self.poles),
                "minimal_num": self.min_num.tolist(),
                "minimal_den": self.min_den.tolist(),
                "cancelled_roots": cplx(self.cancelled),
            },
            "spr": self.spr.as_dict(),
            "kyp": self.kyp.as_dict(),
            "inequalities": self.ineq.as_dict(),
            "ko_injection": self.injection,
            "checks": self.checks(),
        }


def injection_sign_check(f: np.ndarray, b: np.ndarray, c: np.ndarray,
                         ko: float) -> dict:
    """The linear observer error dynamics in pre-sliding (alpha = 0,
    alpha_hat rho = 0) for both signs of the k_o e_o injection of eq. (14):
    e' = (A - Lc - s k_o b c) e, where s = +1 is the sign the paper's error
    equation and Lyapunov argument need (the firmware's default ko_sign) and
    s = -1 is eq. (14) as printed.  Informational: it does not decide the
    exit code."""
    out = {}
    for sign, name in ((1.0, "ko_sign_plus1"), (-1.0, "ko_sign_minus1_as_printed")):
        m = f - sign * ko * (b.reshape(-1, 1) @ c.reshape(1, -1))
        eig = np.linalg.eigvals(m)
        eig = eig[np.lexsort((np.imag(eig), -np.real(eig)))]
        out[name] = {
            "matrix": m.tolist(),
            "eigenvalues": [[float(np.real(v)), float(np.imag(v))] for v in eig],
            "hurwitz": bool(is_hurwitz(eig, float(np.max(np.abs(m))) or 1.0)),
        }
    return out


def analyse(p: Params, vmax: float = 10.0,
            placed: Sequence[complex] | None = None) -> Analysis:
    """Run every check on the parameters and gains in ``p``.

    Raises NumericRangeError when the parameters put a figure the checks
    need (A, b, L, A - L c, its poles, G_o) outside double precision."""
    model = (f"m = {_num(p.m)} kg, sigma0 = {_num(p.sigma0)} N/m, sigma1 = {_num(p.sigma1)} "
             f"N*s/m, sigma2 = {_num(p.sigma2)} N*s/m")
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        a, b, _, c = state_space(p)
    require_finite("A or b of eqs. (9)-(12)", np.concatenate([a.ravel(), b.ravel()]),
                   model)
    l = observer_gain(p)
    f = observer_matrix(a, c, l)
    require_finite("A - L c", f, f"{model}, l1 = {_num(p.l1)} 1/s, l2 = {_num(p.l2)}")
    try:
        with np.errstate(over="raise", invalid="raise"):
            return _analyse(p, vmax, placed, a, b, c, l, f)
    except (np.linalg.LinAlgError, FloatingPointError, OverflowError,
            ZeroDivisionError) as exc:
        raise NumericRangeError(f"the analysis overflows double precision "
                                f"({model}, l1 = {_num(p.l1)} 1/s, l2 = {_num(p.l2)}, "
                                f"V_M = {_num(vmax)} m/s: {exc})") from None


def _analyse(p: Params, vmax: float, placed, a, b, c, l, f) -> Analysis:
    obs = observability_matrix(a, c)
    rank = observability_rank(obs)
    poles = np.linalg.eigvals(f)
    poles = poles[np.lexsort((np.imag(poles), -np.real(poles)))]
    hurwitz = is_hurwitz(poles, float(np.max(np.abs(f))))
    num, den = transfer_function(f, b, c)
    num_s = strip_leading_zeros(num)
    zeros = np.roots(num_s) if num_s.size > 1 else np.array([])
    min_num, min_den, cancelled = cancel_common_roots(num, den)
    spr = spr_frequency_test(num, den)
    kyp = kyp_certificate(f, b, c)
    ineq = stability_inequalities(p, kyp.lambda_min_Q, vmax)
    injection = injection_sign_check(f, b, c, p.ko)
    return Analysis(p, vmax, a, b, c, l, obs, rank, rank == a.shape[0], f,
                    poles, hurwitz, num, den, zeros, min_num, min_den,
                    cancelled, spr, kyp, ineq, injection,
                    list(placed) if placed is not None else None)


def place(p: Params, poles: Sequence[complex]) -> Params:
    """Copy of ``p`` whose (l1, l2) put eig(A - L c) at ``poles``."""
    a, _, _, c = state_space(p)
    l = place_observer_poles(a, c, poles)
    return p.replace(l1=float(l[0, 0]), l2=float(l[1, 0]))


# ---- the PI velocity loop (mode 4, pi): see the module docstring ---------------

#: The measured velocity: "mean" over the last period (an encoder's count
#: difference, T_d = dt) or "sample" at the tick (T_d = dt/2).
PI_VELOCITY_KINDS = ("mean", "sample")
#: Points per decade of the frequency grid ``pi_margins`` measures on.
PI_GRID_POINTS_PER_DECADE = 4000
#: The grid spans at most this many decades (it starts 3 decades below the
#: slowest figure of the loop and ends 3 above the fastest).
PI_GRID_MAX_DECADES = 16.0
#: Bisection steps (far more than the 53 bits of a double need).
_BISECT_STEPS = 400


class PiDesignError(ValueError):
    """A PI request that no (k, k_i) meets; the message says how far one can
    go (the largest phase margin, crossover or k)."""


def pi_delay(dt: float, velocity: str) -> float:
    """T_d [s]: dt/2 for the zero-order hold, plus dt/2 for a velocity that
    is the mean over the last period."""
    if velocity not in PI_VELOCITY_KINDS:
        raise ValueError(f"velocity must be one of {', '.join(PI_VELOCITY_KINDS)}, "
                         f"got {velocity!r}")
    return 0.5 * dt + (0.5 * dt if velocity == "mean" else 0.0)


def pi_lag_deg(omega: float, td: float, tau: float) -> float:
    """The phase the delay and the actuator lag take at omega [rad/s]:
    omega T_d + atan(omega tau), in degrees."""
    return math.degrees(omega * td + math.atan(omega * tau))


def pi_max_pm_deg(omega: float, td: float, tau: float) -> float:
    """The largest phase margin [deg] a PI loop can have at the crossover
    omega (the supremum, approached as k_i -> 0)."""
    return 90.0 - pi_lag_deg(omega, td, tau)


def pi_max_bandwidth(pm_deg: float, td: float, tau: float) -> float:
    """The largest crossover [rad/s] at which a PI loop can still have the
    phase margin pm_deg (the supremum: there phi = 0, k_i = 0); 0 when
    pm_deg >= 90. omega T_d + atan(omega tau) rises monotonically with omega,
    so bisection finds it."""
    budget = 90.0 - pm_deg
    if not budget > 0.0:
        return 0.0
    hi = math.radians(budget) / td            # the delay alone takes it all here
    lo = 0.0
    for _ in range(_BISECT_STEPS):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        if pi_lag_deg(mid, td, tau) < budget:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _pi_k_at(omega: float, td: float, tau: float, pm_deg: float) -> float:
    """k = w sqrt(1 + w^2 tau^2) cos(phi(w)) of the rule at crossover w."""
    phi = math.radians(90.0 - pm_deg - pi_lag_deg(omega, td, tau))
    return omega * math.sqrt(1.0 + (omega * tau) ** 2) * math.cos(phi)


@dataclasses.dataclass
class PiDesign:
    """The PI gains the design rule gives, and what it was asked."""

    k: float            # velocity error gain [1/s]
    ki: float           # integral gain [1/s^2]
    omega_c: float      # the crossover the rule puts |L| = 1 at [rad/s]
    pm_deg: float       # the requested phase margin [deg]
    phi_deg: float      # phase lag of the PI's zero at omega_c, atan(k_i/(k w_c)) [deg]
    td: float           # loop delay T_d [s]
    tau: float          # actuator lag [s]
    given: str          # "bandwidth" (w_c asked) or "k" (k asked)

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def _pi_where(td: float, tau: float) -> str:
    return f"T_d = {_num(td)} s, tau = {_num(tau)} s"


def _check_pi_inputs(pm_deg: float, td: float, tau: float) -> None:
    if not (math.isfinite(pm_deg) and pm_deg > 0.0):
        raise ValueError(f"the phase margin must be a finite angle > 0 deg, got {pm_deg!r}")
    if not (math.isfinite(td) and td > 0.0):
        raise ValueError(f"T_d must be a finite delay > 0 s, got {td!r}")
    if not (math.isfinite(tau) and tau >= 0.0):
        raise ValueError(f"tau must be a finite lag >= 0 s, got {tau!r}")


def pi_design_bandwidth(omega_c: float, pm_deg: float, td: float,
                        tau: float = 0.0) -> PiDesign:
    """k and k_i for the crossover omega_c [rad/s] and the phase margin
    pm_deg: phi = 90 - PM - w_c T_d - atan(w_c tau) in (0, 90) deg,
    k_i = k w_c tan(phi), k = w_c sqrt(1 + w_c^2 tau^2) cos(phi).

    Raises PiDesignError when phi <= 0 (the message gives the largest PM at
    omega_c and the largest crossover for pm_deg), ValueError on inputs out
    of range."""
    _check_pi_inputs(pm_deg, td, tau)
    if not (math.isfinite(omega_c) and omega_c > 0.0):
        raise ValueError(f"the crossover must be a finite frequency > 0 rad/s, "
                         f"got {omega_c!r}")
    lag = pi_lag_deg(omega_c, td, tau)
    phi_deg = 90.0 - pm_deg - lag
    if not phi_deg > 0.0:
        best = 90.0 - lag
        w_max = pi_max_bandwidth(pm_deg, td, tau)
        at = (f"the largest phase margin at {_num(omega_c)} rad/s is {best:.4g} deg "
              "(k_i -> 0, a P loop)" if best > 0.0 else
              f"at {_num(omega_c)} rad/s no PI loop has a positive phase margin")
        reach = (f"the largest crossover for {_num(pm_deg)} deg is {w_max:.6g} rad/s"
                 if w_max > 0.0 else
                 f"no crossover reaches {_num(pm_deg)} deg (a PI loop's phase "
                 "margin stays below 90 deg)")
        raise PiDesignError(
            f"no PI reaches a phase margin of {_num(pm_deg)} deg at a crossover of "
            f"{_num(omega_c)} rad/s ({_pi_where(td, tau)}: the delay and the lag take "
            f"{lag:.4g} deg there): {at}; {reach}")
    phi = math.radians(phi_deg)
    k = omega_c * math.sqrt(1.0 + (omega_c * tau) ** 2) * math.cos(phi)
    ki = k * omega_c * math.tan(phi)
    return PiDesign(k, ki, omega_c, pm_deg, phi_deg, td, tau, "bandwidth")


def pi_design_gain(k: float, pm_deg: float, td: float,
                   tau: float = 0.0) -> PiDesign:
    """k_i (and the crossover) for the gain k [1/s] and the phase margin
    pm_deg: the crossover w_c solves w sqrt(1 + w^2 tau^2) cos(phi(w)) = k
    (bisection: the left side rises monotonically from 0 at w = 0 to its
    value at phi = 0, the largest crossover for pm_deg), then
    k_i = k w_c tan(phi).

    Raises PiDesignError when k is at or above that largest value (the
    message gives it, and the largest PM at k), ValueError on inputs out of
    range."""
    _check_pi_inputs(pm_deg, td, tau)
    if not (math.isfinite(k) and k > 0.0):
        raise ValueError(f"k must be a finite gain > 0 1/s, got {k!r}")
    w_max = pi_max_bandwidth(pm_deg, td, tau)
    k_max = w_max * math.sqrt(1.0 + (w_max * tau) ** 2)
    if not k < k_max:
        # the largest PM at k: k_i = 0, crossover w sqrt(1 + w^2 tau^2) = k
        if tau > 0.0:
            w_p = math.sqrt((math.sqrt(1.0 + 4.0 * (k * tau) ** 2) - 1.0)
                            / (2.0 * tau * tau))
        else:
            w_p = k
        best = pi_max_pm_deg(w_p, td, tau)
        at = (f"the largest phase margin at k = {_num(k)} 1/s is {best:.4g} deg "
              "(k_i -> 0, a P loop)" if best > 0.0 else
              f"at k = {_num(k)} 1/s no PI loop has a positive phase margin")
        limit = (f"k must stay below {k_max:.6g} 1/s for {_num(pm_deg)} deg "
                 "(there k_i -> 0)" if k_max > 0.0 else
                 f"no k reaches {_num(pm_deg)} deg (a PI loop's phase margin "
                 "stays below 90 deg)")
        raise PiDesignError(
            f"no PI reaches a phase margin of {_num(pm_deg)} deg with k = {_num(k)} 1/s "
            f"({_pi_where(td, tau)}): {limit}; {at}")
    lo, hi = 0.0, w_max
    for _ in range(_BISECT_STEPS):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        if _pi_k_at(mid, td, tau, pm_deg) < k:
            lo = mid
        else:
            hi = mid
    omega_c = 0.5 * (lo + hi)
    phi_deg = 90.0 - pm_deg - pi_lag_deg(omega_c, td, tau)
    ki = k * omega_c * math.tan(math.radians(phi_deg))
    return PiDesign(k, ki, omega_c, pm_deg, phi_deg, td, tau, "k")


def pi_loop(k: float, ki: float, td: float, tau: float,
            omega: np.ndarray) -> np.ndarray:
    """L(jw) = (k + k_i/(jw)) / (jw) * exp(-jw T_d) / (1 + jw tau) on the
    frequencies omega [rad/s]."""
    s = 1j * np.asarray(omega, dtype=float)
    return (k + ki / s) / s * np.exp(-s * td) / (1.0 + s * tau)


@dataclasses.dataclass
class PiMargins:
    """The margins of L(jw), measured on a log-spaced grid (linear
    interpolation in log w between its points)."""

    omega_c: float           # gain crossover |L| = 1 [rad/s]; nan if none on the grid
    pm_deg: float            # 180 + arg L(j w_c) [deg] (arg unwrapped from -180 at w -> 0)
    omega_180: float         # phase crossover arg L = -180 deg above w_c [rad/s]; inf if none
    gm: float                # 1 / |L(j w_180)| [-]; inf if no phase crossover
    gm_db: float             # 20 log10(gm) [dB]
    grid_points: int
    grid_w_range: tuple[float, float]

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def pi_margins(k: float, ki: float, td: float, tau: float = 0.0,
               points_per_decade: int = PI_GRID_POINTS_PER_DECADE) -> PiMargins:
    """Phase and gain margins of the PI loop L(jw) for any k > 0, k_i >= 0,
    found numerically on a log grid from 3 decades below the slowest of
    (k, sqrt(k_i), k_i/k, 1/tau) to 3 decades above the fastest of
    (k, sqrt(k_i), 1/T_d); nothing here uses the design rule.

    arg L is unwrapped and anchored at -180 deg as w -> 0 (the double
    integrator of the PI loop), so PM = 180 + arg L(j w_c) and the phase
    crossover is the first w > w_c where arg L falls through -180 deg."""
    fast = [k, math.sqrt(ki), 1.0 / td]
    slow = [x for x in (k, math.sqrt(ki), ki / k, (1.0 / tau) if tau > 0.0 else 0.0)
            if x > 0.0]
    w_hi = 1e3 * max(fast)
    w_lo = max(1e-3 * min(slow), w_hi * 10.0 ** -PI_GRID_MAX_DECADES)
    decades = math.log10(w_hi / w_lo)
    n = int(math.ceil(decades * points_per_decade)) + 1
    omega = np.logspace(math.log10(w_lo), math.log10(w_hi), n)
    loop = pi_loop(k, ki, td, tau, omega)
    log_mag = np.log(np.abs(loop))
    phase = np.degrees(np.unwrap(np.angle(loop)))
    phase -= 360.0 * np.round((phase[0] + 180.0) / 360.0)
    log_w = np.log(omega)

    def interp(i: int, x: np.ndarray) -> float:
        """Where x (falling) crosses 0 between grid points i and i+1, as a
        fraction of the step."""
        return float(x[i] / (x[i] - x[i + 1]))

    down = np.nonzero((log_mag[:-1] >= 0.0) & (log_mag[1:] < 0.0))[0]
    if down.size == 0:
        return PiMargins(math.nan, math.nan, math.nan, math.nan, math.nan, n,
                         (float(omega[0]), float(omega[-1])))
    i = int(down[0])
    t = interp(i, log_mag)
    w_c = float(np.exp(log_w[i] + t * (log_w[i + 1] - log_w[i])))
    pm = float(180.0 + phase[i] + t * (phase[i + 1] - phase[i]))

    above = phase + 180.0
    cross = np.nonzero((above[:-1] > 0.0) & (above[1:] <= 0.0)
                       & (omega[1:] > w_c))[0]
    if cross.size == 0:
        w_180, gm = math.inf, math.inf
    else:
        j = int(cross[0])
        t = interp(j, above)
        w_180 = float(np.exp(log_w[j] + t * (log_w[j + 1] - log_w[j])))
        gm = float(np.exp(-(log_mag[j] + t * (log_mag[j + 1] - log_mag[j]))))
    gm_db = 20.0 * math.log10(gm) if math.isfinite(gm) else math.inf
    return PiMargins(w_c, pm, w_180, gm, gm_db, n, (float(omega[0]), float(omega[-1])))
