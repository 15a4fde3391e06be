"""Desired-velocity scenarios, the same specs and values as sil/sil_scenario.c.

``parse_scenario(spec)`` turns ``sine[:AMP[:OMEGA]]``,
``square[:AMP[:PERIOD]]``, ``step[:AMP[:T0]]`` or ``file:PATH`` (CSV
``t,vd[,vd_dot]``) into a ``Scenario``: a function of time t [s] giving
(v_d [m/s], v_d' [m/s^2]). epac-master streams it as SetVelocity frames.
"""

from __future__ import annotations

import bisect
import dataclasses
import math
from typing import Callable

from .paths import numbered_lines


class ScenarioError(ValueError):
    """A scenario spec or file that cannot be used (message names it)."""


@dataclasses.dataclass(frozen=True)
class Scenario:
    """A desired trajectory: ``scenario(t_s) -> (vd m/s, vd_dot m/s^2)``."""

    spec: str                                   # as given
    text: str                                   # formula, for reports
    func: Callable[[float], tuple[float, float]]

    def __call__(self, t_s: float) -> tuple[float, float]:
        return self.func(t_s)


def _params(spec: str, tail: str, defaults: tuple[float, float]
            ) -> tuple[float, float]:
    if tail == "":
        return defaults
    if not tail.startswith(":"):
        raise ScenarioError(f"scenario {spec!r}: unknown kind (expected "
                            "sine, square, step or file:PATH)")
    fields = tail[1:].split(":")
    if len(fields) > 2:
        raise ScenarioError(f"scenario {spec!r}: too many parameters "
                            "(at most 2)")
    out = list(defaults)
    for i, f in enumerate(fields):
        try:
            v = float(f.strip())
        except ValueError:
            v = math.nan
        if not math.isfinite(v) or not f.strip():
            raise ScenarioError(f"scenario {spec!r}: parameter {i + 1} is not "
                                "a finite number")
        out[i] = v
    return out[0], out[1]


def sine(amp: float = 10.0, omega: float = 10.0):
    """v_d = AMP sin(OMEGA t), v_d' = AMP OMEGA cos(OMEGA t)."""
    def f(t: float) -> tuple[float, float]:
        return amp * math.sin(omega * t), amp * omega * math.cos(omega * t)
    return f


def square(amp: float = 10.0, period: float = 2.0):
    """+AMP for the first half of each period, -AMP for the second; v_d' 0."""
    def f(t: float) -> tuple[float, float]:
        ph = t - period * math.floor(t / period)
        return (amp if ph < 0.5 * period else -amp), 0.0
    return f


def step(amp: float = 1.0, t0: float = 0.5):
    """0 before T0, AMP from T0 on; v_d' 0."""
    def f(t: float) -> tuple[float, float]:
        return (amp if t >= t0 else 0.0), 0.0
    return f


def load_csv_scenario(path: str):
    """CSV ``t,vd[,vd_dot]`` (header line first) -> trajectory function.

    Linear interpolation; without vd_dot the segment slope; before the first
    and after the last row the end value is held with v_d' = 0. t must be
    strictly increasing. Errors name the file and line.
    """
    if not path:
        raise ScenarioError("scenario 'file:': missing path")
    ts: list[float] = []
    vs: list[float] = []
    ds: list[float] = []
    ncols = 0
    header_seen = False
    for lineno, line in numbered_lines(path, ScenarioError):
        text = line.strip()
        fields = text.split(",")
        if not header_seen:
            if not text:
                raise ScenarioError(f"{path}:{lineno}: expected a header "
                                    "line (t,vd[,vd_dot])")
            if len(fields) >= 2 and all(_is_number(f) for f in fields[:2]):
                raise ScenarioError(f"{path}:{lineno}: expected a header "
                                    "line (t,vd[,vd_dot]), found numbers")
            header_seen = True
            continue
        if not text:
            continue
        vals = []
        for col, f in enumerate(fields[:3], 1):
            if not _is_number(f):
                raise ScenarioError(f"{path}:{lineno}: bad number in "
                                    f"column {col}")
            vals.append(float(f))
        n = len(fields)
        if n < 2 or n > 3:
            raise ScenarioError(f"{path}:{lineno}: expected 2 or 3 columns "
                                f"(t,vd[,vd_dot]), found {n}")
        if ncols == 0:
            ncols = n
        elif n != ncols:
            raise ScenarioError(f"{path}:{lineno}: expected {ncols} columns "
                                f"like the first row, found {n}")
        if ts and not vals[0] > ts[-1]:
            raise ScenarioError(f"{path}:{lineno}: t = {vals[0]!r} is not "
                                f"greater than the previous t = {ts[-1]!r}")
        ts.append(vals[0])
        vs.append(vals[1])
        if n == 3:
            ds.append(vals[2])
    if not header_seen:
        raise ScenarioError(f"{path}: empty file (expected a header line and "
                            "data rows)")
    if not ts:
        raise ScenarioError(f"{path}: no data rows after the header")
    has_dot = ncols == 3

    def f(t: float) -> tuple[float, float]:
        if len(ts) == 1 or t < ts[0]:
            return vs[0], 0.0
        if t > ts[-1]:
            return vs[-1], 0.0
        i = min(bisect.bisect_right(ts, t) - 1, len(ts) - 2)
        dt = ts[i + 1] - ts[i]
        r = (t - ts[i]) / dt
        vd = vs[i] + r * (vs[i + 1] - vs[i])
        if has_dot:
            return vd, ds[i] + r * (ds[i + 1] - ds[i])
        return vd, (vs[i + 1] - vs[i]) / dt
    return f


def _is_number(text: str) -> bool:
    try:
        return math.isfinite(float(text.strip()))
    except ValueError:
        return False


def parse_scenario(spec: str) -> Scenario:
    """A Scenario from ``sine[:AMP[:OMEGA]]`` (default 10 m/s, 10 rad/s),
    ``square[:AMP[:PERIOD]]`` (10 m/s, 2 s), ``step[:AMP[:T0]]`` (1 m/s,
    0.5 s) or ``file:PATH``. Raises ScenarioError with a readable message.
    """
    if spec.startswith("file:"):
        path = spec[5:]
        return Scenario(spec, f"file {path}", load_csv_scenario(path))
    if spec.startswith("sine"):
        a, w = _params(spec, spec[4:], (10.0, 10.0))
        if not w > 0.0:
            raise ScenarioError(f"scenario {spec!r}: OMEGA must be > 0 rad/s")
        return Scenario(spec, f"vd = {a:g} sin({w:g} t) m/s, "
                        f"vd_dot = {a * w:g} cos({w:g} t) m/s^2", sine(a, w))
    if spec.startswith("square"):
        a, p = _params(spec, spec[6:], (10.0, 2.0))
        if not p > 0.0:
            raise ScenarioError(f"scenario {spec!r}: PERIOD must be > 0 s")
        return Scenario(spec, f"vd = +{a:g} m/s for the first half of each "
                        f"{p:g} s period, then -{a:g}; vd_dot = 0",
                        square(a, p))
    if spec.startswith("step"):
        a, t0 = _params(spec, spec[4:], (1.0, 0.5))
        return Scenario(spec, f"vd = 0 before {t0:g} s, then {a:g} m/s; "
                        "vd_dot = 0", step(a, t0))
    raise ScenarioError(f"scenario {spec!r}: unknown kind (expected sine, "
                        "square, step or file:PATH)")
