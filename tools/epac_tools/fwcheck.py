"""The drive's own parameter validation, for the gain tools.

``check(values)`` hands the values (the parameter table's names, SI units)
to the firmware's validation through the in-process SIL library
(``sil.validate``: ``epac_settings_set`` for each value over the drive's
defaults, then ``epac_settings_validate`` on the whole), so that a gain
``epac-gains`` calls valid is one the drive accepts, and one the drive
refuses is refused here with the drive's reason. The figures of the coupled
bounds come from the same library, beside the bound each is held to
(``firmware/include/epac/epac_params.h``, epac_config_validate_f32).

``--set NAME=VALUE`` (``set_option``) gives the check any other parameter
of the table (``dt``, ``v_max``, ``mode``, ``ki``, ...).
"""

from __future__ import annotations

import argparse
import dataclasses
from typing import Mapping

from .errors import BadInput
from .model import format_value


@dataclasses.dataclass
class FwCheck:
    """The drive's verdict on a set of values."""

    values: dict[str, float]      # what was checked (over the drive's defaults)
    ok: bool
    bad: str | None               # the refused parameter, as the drive names it
    message: str                  # the drive's reason ("" when ok)
    figures: dict[str, float]     # sil.FIGURES -> value

    def bounds(self) -> list[tuple[str, str, bool, float]]:
        """(what, the bound, met, margin) per coupled bound; margin is the
        factor by which the figure could grow before the bound fails (inf
        for a figure of 0)."""
        f = self.figures

        def margin(x: float, limit: float) -> float:
            return float("inf") if x <= 0.0 else limit / x

        ki_room = f["ki_bound"]
        return [
            (f"k dt = {f['k_dt']:.6g}", "<= 1", f["k_dt"] <= 1.0, margin(f["k_dt"], 1.0)),
            (f"observer dt |M(q)|_inf = {f['observer_step']:.6g}", "<= 2",
             f["observer_step"] <= 2.0, margin(f["observer_step"], 2.0)),
            (f"adaptation loop N_a = dt gamma (sigma1/m)^2 phi_max^2 / k = "
             f"{f['adapt_loop']:.6g}", "< 1", f["adapt_loop"] < 1.0,
             margin(f["adapt_loop"], 1.0)),
            (f"k_i dt^2 = {f['ki_dt2']:.6g}", f"< 4 - 2 k dt = {ki_room:.6g}",
             f["ki_dt2"] < ki_room, margin(f["ki_dt2"], ki_room) if ki_room > 0 else 0.0),
            (f"rob_lo dt = {f['rob_lo_dt']:.6g}", "<= 1", f["rob_lo_dt"] <= 1.0,
             margin(f["rob_lo_dt"], 1.0)),
        ]

    def verdict_reason(self) -> str:
        """The drive's refusal with the bounds that fail."""
        failed = [f"{what}, must be {bound}" for what, bound, met, _ in self.bounds()
                  if not met]
        return self.message + (f" ({'; '.join(failed)})" if failed else "")


def check(values: Mapping[str, float]) -> FwCheck:
    """The drive's validation of its defaults with ``values`` written over
    them. BadInput when the SIL library is missing (run make)."""
    from . import sil
    try:
        r = sil.validate(values)
    except (FileNotFoundError, sil.SilError) as exc:
        raise BadInput(f"the firmware's validation needs the SIL library: {exc}") from None
    return FwCheck(dict(values), r["ok"], r["bad"], r["message"], r["figures"])


def unit(name: str) -> str:
    """The parameter table's unit of ``name`` ("-" for none), through the
    library; "" when the library or the name is missing."""
    from . import sil
    try:
        info = sil.param_info(name)
    except (FileNotFoundError, sil.SilError):
        return ""
    return "" if info is None else info["unit"]


def set_option(text: str) -> tuple[str, float]:
    """argparse type of ``--set NAME=VALUE``: a firmware parameter's name
    and a number (its SI unit)."""
    name, sep, value = text.partition("=")
    name = name.strip()
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    try:
        number = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{name}: not a number: {value!r}") from None
    return name, number


def add_set_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--set", dest="fw_set", type=set_option, action="append", default=[],
                        metavar="NAME=VALUE",
                        help="any other parameter of the drive's table for the firmware's "
                             "validation (SI units, e.g. --set dt=5e-4 --set v_max=0); "
                             "the rest are the drive's defaults")


def format_check(res: FwCheck, title: str = "the drive's own validation") -> list[str]:
    """The report's lines of a check."""
    lines = [f"firmware validation ({title}: epac_settings_validate through "
             "build/host/libepacsil.so; the drive's defaults for the rest):"]
    given = ", ".join(f"{n}={format_value(v)}" for n, v in res.values.items())
    lines.append(f"  checked: {given}")
    lines.append(f"  dt = {res.figures['dt_s']:.6g} s, V_M = "
                 f"{res.figures['speed_bound_m_per_s']:.6g} m/s (v_max, or the "
                 "firmware's bound with v_max off)")
    for what, bound, met, margin in res.bounds():
        room = "" if not met else (f" (margin x{margin:.3g})" if margin != float("inf") else "")
        lines.append(f"  {what} {bound}: {'ok' if met else 'FAILS'}{room}")
    if res.ok:
        lines.append("  the drive accepts these values")
    else:
        lines.append(f"  the drive REFUSES these values: {res.verdict_reason()}")
    return lines
