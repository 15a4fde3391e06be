"""The paper's parameters, shared by every epac tool.

The defaults are not written here: they are read from the firmware's
``firmware/include/epac/epac_defaults.h`` (Tables 1 and 2 of the paper, and
eqs. (23), (24) for v_s and k_ba), the one place the firmware config, the
SIL plant and these tools take them from. The header is found like the DBC
(``paths.find_repo_file``): $EPAC_DEFAULTS, then the repository that holds
this package, then upwards from the current directory; it is read on first
use, and a missing or malformed header is a BadInput naming the file (and
line).

Names are the ones the SIL harness (``--set NAME=VALUE``) and the drive's
parameter table (``param-write NAME VALUE``) use, so a value can travel
between tools without renaming.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import pathlib
import re
from typing import Iterable

import numpy as np

from .errors import BadInput
from .paths import CONFIG_RELATIVE, DEFAULTS_RELATIVE, find_repo_file

#: Environment variable that overrides the location of epac_defaults.h.
DEFAULTS_ENV = "EPAC_DEFAULTS"

#: One default in the header: ``#define EPAC_DEFAULT_<NAME> <decimal literal>``
#: (the format its header comment fixes), then an optional comment.
_DEFINE = re.compile(r"^\s*#\s*define\s+EPAC_DEFAULT_(\w+)\s+(.*?)\s*(?:/[*/].*)?$")
_DECIMAL = re.compile(r"^[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?$")


def find_defaults(path: str | os.PathLike | None = None) -> pathlib.Path:
    """epac_defaults.h: ``path`` if given, then $EPAC_DEFAULTS, then the
    repository's firmware/include/epac/epac_defaults.h (BadInput if none)."""
    return find_repo_file(DEFAULTS_RELATIVE, DEFAULTS_ENV, path, "defaults header")


def read_defaults(path: str | os.PathLike) -> dict[str, float]:
    """Every ``EPAC_DEFAULT_<NAME>`` of the header, as lower-case name ->
    value (SI units). BadInput names the file and line of a value that is
    not a plain decimal literal or not finite, and a name defined twice."""
    path = pathlib.Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise BadInput(f"{path}: cannot read the defaults header ({exc})") from None
    out: dict[str, float] = {}
    for lineno, line in enumerate(lines, 1):
        m = _DEFINE.match(line)
        if m is None:
            continue
        name, literal = m.group(1).lower(), m.group(2)
        if not _DECIMAL.match(literal) or not math.isfinite(float(literal)):
            raise BadInput(f"{path}:{lineno}: EPAC_DEFAULT_{m.group(1)} must be a plain "
                           f"decimal literal (no suffix, no expression), got {literal!r}")
        if name in out:
            raise BadInput(f"{path}:{lineno}: EPAC_DEFAULT_{m.group(1)} defined twice")
        out[name] = float(literal)
    return out


@functools.lru_cache(maxsize=None)
def firmware_defaults() -> dict[str, float]:
    """The defaults header's values (read once), checked to hold every
    parameter of PARAM_SPECS."""
    path = find_defaults()
    values = read_defaults(path)
    missing = [s.name for s in PARAM_SPECS if s.name not in values]
    if missing:
        raise BadInput(f"{path}: no EPAC_DEFAULT_ line for "
                       + ", ".join(n.upper() for n in missing))
    return values


#: Environment variable that overrides the location of epac_config.h.
CONFIG_ENV = "EPAC_CONFIG"

#: The control rate's default in epac_config.h (an integer number of Hz).
_CTRL_RATE = re.compile(r"^\s*#\s*define\s+EPAC_CTRL_RATE_HZ_DEFAULT\s+(\S+)")


@functools.lru_cache(maxsize=None)
def ctrl_rate_hz_default() -> float:
    """EPAC_CTRL_RATE_HZ_DEFAULT [Hz] of the firmware's epac_config.h
    ($EPAC_CONFIG, then the repository's firmware/include/epac/), read once;
    the firmware's default control period is its inverse. BadInput names
    the file (and line) when the define is missing or not a plain integer."""
    path = find_repo_file(CONFIG_RELATIVE, CONFIG_ENV, None, "config header")
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise BadInput(f"{path}: cannot read the config header ({exc})") from None
    for lineno, line in enumerate(lines, 1):
        m = _CTRL_RATE.match(line)
        if m is None:
            continue
        if not re.fullmatch(r"\d+", m.group(1)) or int(m.group(1)) <= 0:
            raise BadInput(f"{path}:{lineno}: EPAC_CTRL_RATE_HZ_DEFAULT must be a "
                           f"plain positive integer, got {m.group(1)!r}")
        return float(m.group(1))
    raise BadInput(f"{path}: no #define EPAC_CTRL_RATE_HZ_DEFAULT line")


@dataclasses.dataclass(frozen=True)
class ParamSpec:
    """How one parameter is named, measured and bounded (its default comes
    from the firmware's defaults header)."""

    name: str          # key used by --set / param-write
    unit: str          # SI unit, for --help and reports
    symbol: str        # the paper's symbol
    text: str          # one-line meaning
    rule: str          # validity rule: "pos", "nonneg", "any", "unit_open"
    is_gain: bool      # True for compensator gains (L, k, k_o, gamma)

    @property
    def default(self) -> float:
        """The paper's value, from epac_defaults.h."""
        return firmware_defaults()[self.name]


PARAM_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("m", "kg", "m", "moving mass", "pos", False),
    ParamSpec("sigma0", "N/m", "sigma0", "bristle (elastic) stiffness", "pos", False),
    ParamSpec("sigma1", "N*s/m", "sigma1", "bristle damping", "nonneg", False),
    ParamSpec("sigma2", "N*s/m", "sigma2", "viscous coefficient", "nonneg", False),
    ParamSpec("fc", "N", "f_m", "Coulomb friction level", "pos", False),
    ParamSpec("fs", "N", "f_M", "static (break-away) friction level", "pos", False),
    ParamSpec("vs", "m/s", "v_s", "Stribeck velocity, eq. (23)", "pos", False),
    ParamSpec("kba", "1", "k_ba",
              "break-away ratio z_ba = k_ba*z_ss, eq. (24); 0 <= k_ba < 1",
              "unit_open", False),
    ParamSpec("l1", "1/s", "l1",
              "observer gain on the velocity row (adds l1*e_o to dv-hat/dt)",
              "any", True),
    ParamSpec("l2", "1", "l2",
              "observer gain on the bristle row (adds l2*e_o to dz-hat/dt)",
              "any", True),
    ParamSpec("k", "1/s", "k", "velocity error gain", "pos", True),
    ParamSpec("ko", "1", "k_o", "observer nonlinear injection gain", "pos", True),
    ParamSpec("gamma", "s/m^2", "gamma", "adaptation gain", "pos", True),
)

PARAM_NAMES: tuple[str, ...] = tuple(s.name for s in PARAM_SPECS)
GAIN_NAMES: tuple[str, ...] = tuple(s.name for s in PARAM_SPECS if s.is_gain)
SPEC_BY_NAME = {s.name: s for s in PARAM_SPECS}


def _default(name: str):
    return dataclasses.field(default_factory=lambda: firmware_defaults()[name])


@dataclasses.dataclass(frozen=True)
class Params:
    """Plant/model parameters and compensator gains, SI units.

    Field names match ``PARAM_NAMES``; a field not given takes its default
    from epac_defaults.h (the paper's values).
    """

    m: float = _default("m")
    sigma0: float = _default("sigma0")
    sigma1: float = _default("sigma1")
    sigma2: float = _default("sigma2")
    fc: float = _default("fc")
    fs: float = _default("fs")
    vs: float = _default("vs")
    kba: float = _default("kba")
    l1: float = _default("l1")
    l2: float = _default("l2")
    k: float = _default("k")
    ko: float = _default("ko")
    gamma: float = _default("gamma")

    def replace(self, **changes: float) -> "Params":
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, float]:
        return {n: float(getattr(self, n)) for n in PARAM_NAMES}


def __getattr__(name: str):
    """``PAPER``: Params() with every default, made on first use (so that a
    missing header is an error of the command that needs it, not of the
    import)."""
    if name == "PAPER":
        return Params()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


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
