"""The paper's parameters, shared by every epac tool.

Defaults are Tables 1 and 2 of the paper (see shared/MODEL.md). Names are the
ones the SIL harness (``--set NAME=VALUE``) and the drive's parameter table
(``param-write NAME VALUE``) use, so a value can travel between tools without
renaming.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Iterable

import numpy as np


@dataclasses.dataclass(frozen=True)
class ParamSpec:
    """How one parameter is named, measured and bounded."""

    name: str          # key used by --set / param-write
    default: float     # paper value
    unit: str          # SI unit, for --help and reports
    symbol: str        # the paper's symbol
    text: str          # one-line meaning
    rule: str          # validity rule: "pos", "nonneg", "any", "unit_open"
    is_gain: bool      # True for compensator gains (L, k, k_o, gamma)


PARAM_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("m", 10.0, "kg", "m", "moving mass", "pos", False),
    ParamSpec("sigma0", 100.0, "N/m", "sigma0",
              "bristle (elastic) stiffness", "pos", False),
    ParamSpec("sigma1", 10.0, "N*s/m", "sigma1", "bristle damping",
              "nonneg", False),
    ParamSpec("sigma2", 0.4, "N*s/m", "sigma2", "viscous coefficient",
              "nonneg", False),
    ParamSpec("fc", 50.0, "N", "f_m", "Coulomb friction level", "pos", False),
    ParamSpec("fs", 200.0, "N", "f_M", "static (break-away) friction level",
              "pos", False),
    ParamSpec("vs", 1e-3, "m/s", "v_s", "Stribeck velocity, eq. (23)", "pos",
              False),
    ParamSpec("kba", 0.7169, "1", "k_ba",
              "break-away ratio z_ba = k_ba*z_ss, eq. (24); 0 <= k_ba < 1",
              "unit_open", False),
    ParamSpec("l1", 13.96, "1/s", "l1",
              "observer gain on the velocity row (adds l1*e_o to dv-hat/dt)",
              "any", True),
    ParamSpec("l2", 0.6667, "1", "l2",
              "observer gain on the bristle row (adds l2*e_o to dz-hat/dt)",
              "any", True),
    ParamSpec("k", 100.0, "1/s", "k", "velocity error gain", "pos", True),
    ParamSpec("ko", 10.0, "1", "k_o", "observer nonlinear injection gain",
              "pos", True),
    ParamSpec("gamma", 0.1, "1", "gamma", "adaptation gain", "pos", True),
)

PARAM_NAMES: tuple[str, ...] = tuple(s.name for s in PARAM_SPECS)
GAIN_NAMES: tuple[str, ...] = tuple(s.name for s in PARAM_SPECS if s.is_gain)
SPEC_BY_NAME = {s.name: s for s in PARAM_SPECS}


@dataclasses.dataclass(frozen=True)
class Params:
    """Plant/model parameters and compensator gains, SI units.

    Field names match ``PARAM_NAMES``; defaults are the paper's.
    """

    m: float = 10.0
    sigma0: float = 100.0
    sigma1: float = 10.0
    sigma2: float = 0.4
    fc: float = 50.0
    fs: float = 200.0
    vs: float = 1e-3
    kba: float = 0.7169
    l1: float = 13.96
    l2: float = 0.6667
    k: float = 100.0
    ko: float = 10.0
    gamma: float = 0.1

    def replace(self, **changes: float) -> "Params":
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, float]:
        return {n: float(getattr(self, n)) for n in PARAM_NAMES}


PAPER = Params()


def validate(p: Params) -> None:
    """Raise ValueError naming the first parameter that is out of range.

    Every value must be finite; the mass, sigma0 (observability and z_ss need
    it), the friction levels, v_s and the gains k, k_o, gamma must be > 0;
    sigma1, sigma2 >= 0; 0 <= k_ba < 1 (eq. (7) divides by z_ss - z_ba).
    """
    for spec in PARAM_SPECS:
        value = getattr(p, spec.name)
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"{spec.name}: not a number: {value!r}") from None
        if not math.isfinite(value):
            raise ValueError(f"{spec.name} ({spec.text}) must be finite, "
                             f"got {value!r}")
        if spec.rule == "pos" and not value > 0.0:
            raise ValueError(f"{spec.name} ({spec.text}) must be > 0 "
                             f"{spec.unit}, got {value!r}")
        if spec.rule == "nonneg" and not value >= 0.0:
            raise ValueError(f"{spec.name} ({spec.text}) must be >= 0 "
                             f"{spec.unit}, got {value!r}")
        if spec.rule == "unit_open" and not 0.0 <= value < 1.0:
            raise ValueError(f"{spec.name} ({spec.text}) must be in [0, 1), "
                             f"got {value!r}")
    if p.fs < p.fc:
        raise ValueError(f"fs (static friction, {p.fs!r} N) must be >= "
                         f"fc (Coulomb friction, {p.fc!r} N)")


def state_space(p: Params) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                    np.ndarray]:
    """A, b, b_c, c of eqs. (9)-(12) with state (v, z).

    A = [[-(s1+s2)/m, -s0/m], [1, 0]], b = (s1/m, -1), b_c = (1/m, 0),
    c = (1, 0). b and b_c are column vectors (2x1), c a row (1x2).
    """
    a = np.array([[-(p.sigma1 + p.sigma2) / p.m, -p.sigma0 / p.m],
                  [1.0, 0.0]])
    b = np.array([[p.sigma1 / p.m], [-1.0]])
    bc = np.array([[1.0 / p.m], [0.0]])
    c = np.array([[1.0, 0.0]])
    return a, b, bc, c


def observer_gain(p: Params) -> np.ndarray:
    """L = (l1, l2) as a 2x1 column."""
    return np.array([[p.l1], [p.l2]])


def format_value(x: float) -> str:
    """Shortest readable decimal for a parameter value (12 significant)."""
    text = f"{float(x):.12g}"
    return "0" if text == "-0" else text


def sil_set_options(values: dict[str, float]) -> str:
    """``--set NAME=VALUE`` options for the SIL harness, one line."""
    return " ".join(f"--set {n}={format_value(v)}" for n, v in values.items())


def master_lines(values: dict[str, float]) -> list[str]:
    """``param-write NAME VALUE`` lines for the master tool, one each."""
    return [f"param-write {n} {format_value(v)}" for n, v in values.items()]


def parse_master_line(line: str) -> tuple[str, float] | None:
    """Inverse of ``master_lines`` for one line.

    Blank lines and lines starting with ``#`` give None. Raises ValueError on
    anything else that is not ``param-write NAME VALUE`` with a known NAME.
    """
    text = line.strip()
    if not text or text.startswith("#"):
        return None
    fields = text.split()
    if len(fields) != 3 or fields[0] != "param-write":
        raise ValueError(f"expected 'param-write NAME VALUE', got {text!r}")
    if fields[1] not in SPEC_BY_NAME:
        raise ValueError(f"unknown parameter {fields[1]!r}")
    return fields[1], float(fields[2])


def select(p: Params, names: Iterable[str]) -> dict[str, float]:
    """Ordered name -> value for the given parameter names."""
    return {n: float(getattr(p, n)) for n in names}
