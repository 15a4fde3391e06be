"""epac-gains pi: the gains of the PI velocity mode (mode 4, ``pi``).

The design rule and the numerical margins live in epac_tools.design
(``pi_design_bandwidth``, ``pi_design_gain``, ``pi_margins``); this module
only parses, checks the firmware's bounds and prints. ``gains.run`` hands
it every command line that starts with ``pi``.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from typing import Sequence

from . import fwcheck
from .cli import (EXIT_CHECK_FAILED, EXIT_OK, ArgumentParser, BadInput,
                  finite_float, positive_float, run_main)
from .design import (PI_VELOCITY_KINDS, PiDesign, PiDesignError, PiMargins,
                     pi_delay, pi_design_bandwidth, pi_design_gain, pi_margins)
from .model import (ctrl_rate_hz_default, firmware_defaults, format_value,
                    master_lines, sil_set_options)

#: The firmware's bounds on the PI gains (its parameter table and
#: validation): k dt <= 1 (a larger k dt is refused), k >= 0.1 1/s, k_i >= 0.
K_DT_MAX = 1.0
K_MIN = 0.1
KI_MIN = 0.0

DESCRIPTION = """\
Design the gains of the PI velocity mode (mode 4, pi):

  u = m (dv_d/dt - k v~ - k_i int v~ dt),   v~ = v - v_d [m/s]

with m [kg] the configured (model) mass, k [1/s] and k_i [1/s^2]. With the
plant's mass equal to the model's the loop is

  L(s) = (k + k_i/s) / s * exp(-s T_d) / (1 + s tau)

with T_d = dt/2 for the zero-order hold on the force, plus dt/2 when the
velocity is the mean over the last period (an encoder's count difference):
T_d = dt for --velocity mean, dt/2 for --velocity sample; tau [s] is an
actuator's first-order lag.

Design rule, for a crossover w_c [rad/s] (|L(j w_c)| = 1) and a phase
margin PM [deg] (PM = 180 + arg L(j w_c)):

  phi = 90 - PM - w_c T_d - atan(w_c tau)  [deg], which must lie in (0, 90)
  k_i = k w_c tan(phi),   k = w_c sqrt(1 + w_c^2 tau^2) cos(phi)

With --k instead of --bandwidth the crossover is solved for (bisection),
then k_i. A request no PI meets is an error that says the largest phase
margin at that crossover (or k) and the largest crossover (or k) for that
margin.

The report gives k and k_i, the crossover, the phase margin and the gain
margin (at the phase crossover arg L = -180 deg) measured on L(jw) over a
fine log-spaced grid (numpy, not the formulas above), and checks the
firmware's bounds: k dt <= 1 (the drive refuses k dt > 1), k >= 0.1 1/s,
k_i >= 0.
"""

EPILOG = """\
units: --bandwidth [rad/s], --k [1/s], --pm [deg], --dt [s], --tau [s],
--m [kg]; k [1/s], k_i = ki [1/s^2], as in the drive's parameter table.

--emit [FORMAT] prints the two gains, k then ki, for another tool on stdout
instead of the report (the verdict goes to stderr), in epac-gains' formats,
values with up to 12 significant digits:
  master  (the default) "param-write k VALUE" and "param-write ki VALUE",
          the format epac-master's "param apply FILE" reads (ki needs a
          DBC and a drive that have the PI mode's parameter)
  sil     one line: --set k=VALUE --set ki=VALUE

example: epac-gains pi --k 100 --pm 45   (the firmware's default ki)

exit status: 0 all bounds met, 1 a firmware bound violated (report still
printed, the verdict names the bound), 2 bad input or a request no PI
meets (message names the option).
"""


def build_parser() -> argparse.ArgumentParser:
    dt_default = 1.0 / ctrl_rate_hz_default()
    m_default = firmware_defaults()["m"]
    parser = ArgumentParser(
        prog="epac-gains pi", description=DESCRIPTION, epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    what = parser.add_mutually_exclusive_group(required=True)
    what.add_argument("--bandwidth", type=positive_float, metavar="W",
                      help="the crossover w_c to design for [rad/s]")
    what.add_argument("--k", type=positive_float, metavar="K",
                      help="the velocity error gain k to design k_i for [1/s]")
    parser.add_argument("--pm", type=finite_float, default=45.0, metavar="DEG",
                        help="phase margin [deg] (default 45)")
    parser.add_argument("--dt", type=positive_float, default=dt_default,
                        metavar="S",
                        help="control period [s] (default the firmware's, "
                             f"1/EPAC_CTRL_RATE_HZ_DEFAULT = {dt_default:g})")
    parser.add_argument("--tau", type=finite_float, default=0.0, metavar="S",
                        help="actuator first-order lag [s] (default 0: none)")
    parser.add_argument("--velocity", choices=PI_VELOCITY_KINDS, default="mean",
                        help="the measured velocity: the mean over the last "
                             "period (an encoder, T_d = dt) or a sample at the "
                             "tick (T_d = dt/2) (default mean)")
    parser.add_argument("--m", type=positive_float, default=m_default,
                        metavar="KG",
                        help="the configured (model) mass [kg], for the force "
                             f"gains m k and m k_i (default {m_default:g})")
    parser.add_argument("--emit", nargs="?", const="master",
                        choices=("master", "sil"), metavar="FORMAT",
                        help="print k and ki as 'param-write' lines (master, "
                             "the default) or --set options (sil) instead of "
                             "the report")
    parser.add_argument("-q", "--quiet", action="store_true",
                        help="no verdict line on stderr with --emit")
    fwcheck.add_set_option(parser)
    return parser


@dataclasses.dataclass
class PiResult:
    """One run of epac-gains pi: the design, its measured margins and the
    firmware's bounds."""

    design: PiDesign
    margins: PiMargins
    dt: float             # control period [s]
    velocity: str         # "mean" or "sample"
    m: float              # model mass [kg]
    fw: fwcheck.FwCheck | None = None   # the drive's own validation of k, ki, dt, m

    def bounds(self) -> dict[str, tuple[bool, str]]:
        """The firmware's bounds: name -> (met, the figure against it)."""
        d = self.design
        kdt = d.k * self.dt
        return {
            "k*dt <= 1": (kdt <= K_DT_MAX, f"k dt = {kdt:.6g}"),
            "k >= 0.1": (d.k >= K_MIN, f"k = {d.k:.6g} 1/s"),
            "ki >= 0": (d.ki >= KI_MIN, f"k_i = {d.ki:.6g} 1/s^2"),
        }

    def failed(self) -> list[str]:
        out = [name for name, (ok, _) in self.bounds().items() if not ok]
        if self.fw is not None and not self.fw.ok and not out:
            out.append("firmware validation")
        return out


def design_from_args(args: argparse.Namespace) -> PiResult:
    """The design the options ask for, or BadInput saying why none exists."""
    if not args.pm > 0.0:
        raise BadInput(f"--pm must be a phase margin > 0 deg, got {args.pm!r}")
    if not args.tau >= 0.0:
        raise BadInput(f"--tau must be a lag >= 0 s, got {args.tau!r}")
    td = pi_delay(args.dt, args.velocity)
    try:
        if args.bandwidth is not None:
            design = pi_design_bandwidth(args.bandwidth, args.pm, td, args.tau)
        else:
            design = pi_design_gain(args.k, args.pm, td, args.tau)
    except PiDesignError as exc:
        raise BadInput(str(exc)) from None
    margins = pi_margins(design.k, design.ki, design.td, design.tau)
    fw = fwcheck.check({"m": args.m, "dt": args.dt, "k": design.k, "ki": design.ki,
                        **dict(args.fw_set)})
    return PiResult(design, margins, args.dt, args.velocity, args.m, fw)


def _verdict(res: PiResult) -> str:
    failed = res.failed()
    if failed:
        figures = res.bounds()
        shown = [figures[n][1] for n in failed if n in figures]
        if res.fw is not None and not res.fw.ok and not shown:
            shown.append("the drive refuses: " + res.fw.verdict_reason())
        return ("verdict: FAIL (" + ", ".join(failed) + ": " + ", ".join(shown) + ")")
    return "verdict: PASS"


def _secs(seconds: float) -> str:
    return f"{format_value(seconds)} s"


def format_report(res: PiResult) -> str:
    """The human-readable report."""
    d, g = res.design, res.margins
    lines = []
    add = lines.append
    add("epac-gains pi: PI velocity loop, u = m (dv_d/dt - k v~ - k_i int v~ dt)")
    add("")
    kind = ("mean over the period (an encoder), T_d = dt" if res.velocity == "mean"
            else "sample at the tick, T_d = dt/2")
    add("loop: L(s) = (k + k_i/s)/s * exp(-s T_d)/(1 + s tau)")
    add(f"  dt = {_secs(res.dt)}; velocity: {kind} = {_secs(d.td)}")
    add(f"  tau = {_secs(d.tau)}; m = {format_value(res.m)} kg (the plant's mass "
        "taken equal to it)")
    if d.given == "bandwidth":
        asked = f"crossover {format_value(d.omega_c)} rad/s"
    else:
        asked = f"k = {format_value(d.k)} 1/s"
    add(f"asked: {asked}, phase margin {format_value(d.pm_deg)} deg")
    add(f"  phi = 90 - PM - w_c T_d - atan(w_c tau) = {d.phi_deg:.6g} deg "
        f"at w_c = {d.omega_c:.6g} rad/s")
    add("")
    add("gains:")
    add(f"  k   = {d.k:<12.6g} 1/s     m k   = {res.m * d.k:.6g} N*s/m")
    add(f"  k_i = {d.ki:<12.6g} 1/s^2   m k_i = {res.m * d.ki:.6g} N/m")
    add(f"  PI zero k_i/k = {d.ki / d.k:.6g} rad/s")
    add("")
    lo, hi = g.grid_w_range
    add(f"measured on L(jw), {g.grid_points} log points, w in [{lo:.3g}, {hi:.3g}] rad/s:")
    add(f"  crossover        w_c   = {g.omega_c:.6g} rad/s "
        f"({g.omega_c / (2.0 * math.pi):.6g} Hz)")
    add(f"  phase margin     PM    = {g.pm_deg:.4f} deg")
    if math.isfinite(g.gm):
        add(f"  phase crossover  w_180 = {g.omega_180:.6g} rad/s")
        add(f"  gain margin      GM    = {g.gm:.6g} ({g.gm_db:.4g} dB)")
    else:
        add("  phase crossover  none above w_c: gain margin GM = inf")
    add("")
    add("firmware bounds:")
    for name, (ok, figure) in res.bounds().items():
        add(f"  {name:<10} {figure}: {'ok' if ok else 'VIOLATED'}")
    if res.fw is not None:
        add("")
        lines.extend(fwcheck.format_check(res.fw))
    add("")
    add(_verdict(res))
    return "\n".join(lines) + "\n"


def emit_text(res: PiResult, fmt: str) -> str:
    """k then ki in the 'master' or 'sil' format of epac-gains --emit."""
    values = {"k": res.design.k, "ki": res.design.ki}
    if fmt == "master":
        return "\n".join(master_lines(values)) + "\n"
    if fmt == "sil":
        return sil_set_options(values) + "\n"
    raise ValueError(f"unknown emit format {fmt!r}")


def body(args: argparse.Namespace) -> int:
    res = design_from_args(args)
    ok = not res.failed()
    if args.emit is not None:
        sys.stdout.write(emit_text(res, args.emit))
        if not args.quiet or not ok:
            print(f"epac-gains pi: {_verdict(res)}", file=sys.stderr)
    else:
        sys.stdout.write(format_report(res))
    return EXIT_OK if ok else EXIT_CHECK_FAILED


def run(argv: Sequence[str]) -> int:
    """``epac-gains pi ARGS``: the exit status (for tests). Errors print as
    ``epac-gains: error: ...``, as the rest of epac-gains' do."""
    return run_main("epac-gains", build_parser, body, argv)
