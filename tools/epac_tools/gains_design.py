"""epac-gains design: gains for a plant, proposed and checked.

For a plant (m and the friction parameters), a control period and an
actuator lag, it proposes every gain the drive has, each by a stated rule,
and checks the whole set with the firmware's own validation (``fwcheck``:
the drive's epac_settings_validate through the SIL library), so that the
tool and the drive cannot disagree:

* k and k_i (the PI mode; k is also the other modes' velocity gain): the PI
  rule of epac_tools.design at the phase margin --pm, for k = 0.1/dt (the
  firmware's k dt at its defaults) or the largest k that margin allows;
* L = (l1, l2): observer poles at the zero of G_o, -sigma0/sigma1 (the
  paper's design note: G_o becomes first order, so strictly positive real),
  and at -p_o, p_o = 5 max(sigma0/sigma1, (sigma1+sigma2)/m) (five times the
  plant's own figures), halved while the firmware's observer accuracy bound
  has less than a factor 2 of margin;
* k_o: twice the paper's sufficient bound (sigma0 V_M/f_m)^2 / (0.5 lambda_m)
  at the drive's V_M, halved while the observer bound has less than a
  factor 2 of margin;
* gamma: the paper's adaptation loop number N_a = dt gamma (sigma1/m)^2
  phi_max^2 / k (that of the paper's plant and gains at the same V_M and dt),
  or --na.

Every figure is reported with its margin: the PI loop's phase and gain
margins measured on L(jw), the observer's poles, the SPR test and the KY
certificate, the firmware's coupled bounds.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from typing import Sequence

from . import fwcheck
from .cli import (EXIT_CHECK_FAILED, EXIT_OK, ArgumentParser, BadInput,
                  finite_float, positive_float, run_main, write_json)
from .design import (PI_VELOCITY_KINDS, NumericRangeError, PiDesignError, analyse,
                     pi_delay, pi_design_bandwidth, pi_design_gain, pi_margins,
                     pi_max_bandwidth, place)
from .model import (PARAM_SPECS, Params, format_value, master_lines, sil_set_options,
                    validate)

#: k dt of the design when the phase margin allows it (the firmware's
#: defaults: k = 100 1/s at dt = 1 ms).
K_DT_TARGET = 0.1
#: The observer's fast pole, in multiples of the plant's own figures.
OBSERVER_FACTOR = 5.0
#: The margin kept on the firmware's observer accuracy bound (dt |M| <= 2).
OBSERVER_MARGIN = 2.0
#: k_o in multiples of the paper's sufficient bound.
KO_FACTOR = 2.0
#: Halvings tried before the design gives up on a bound.
HALVINGS = 60

PLANT_NAMES = tuple(s.name for s in PARAM_SPECS if not s.is_gain)

DESCRIPTION = __doc__.split("\n\n", 1)[1].replace("``", "")

EPILOG = """\
units (the drive's parameter table, epac-sil --help): m [kg], sigma0 [N/m],
sigma1 and sigma2 [N*s/m], fc = f_m and fs = f_M [N], vs [m/s], kba [-],
--dt [s], --tau [s], --v-max [m/s], --pm [deg]; the gains: l1 [1/s], l2
[-], k [1/s], ko [-], gamma [s/m^2], ki [1/s^2].

examples:
  epac-gains design --m 2                      # a lighter axis
  epac-gains design --m 2 --tau 1e-3 --emit    # param-write lines for epac-master
  epac-gains design --dt 5e-4 --v-max 1 --json design.json

exit status: 0 the design passes every check (the firmware accepts it), 1 a
check failed (the report says which), 2 bad input or no design (the message
says why).
"""


def build_parser() -> argparse.ArgumentParser:
    from . import sil
    try:
        dt_default = sil.param_info("dt")["default"]
        vmax_default = sil.param_info("v_max")["default"]
    except (FileNotFoundError, sil.SilError) as exc:
        raise BadInput(f"epac-gains design needs the SIL library: {exc}") from None
    parser = ArgumentParser(prog="epac-gains design", description=DESCRIPTION,
                            epilog=EPILOG,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
    group = parser.add_argument_group("the plant (SI units; default: the paper's Table 1)")
    for spec in PARAM_SPECS:
        if spec.is_gain:
            continue
        group.add_argument(f"--{spec.name}", dest=f"param_{spec.name}", type=finite_float,
                           default=None, metavar="VALUE",
                           help=f"{spec.text} [{'-' if spec.unit == '1' else spec.unit}] "
                                f"(default {spec.default:g})")
    parser.add_argument("--dt", type=positive_float, default=float(f"{dt_default:.6g}"),
                        metavar="S", help=f"control period [s] (default the drive's, "
                                          f"{dt_default:.6g})")
    parser.add_argument("--tau", type=finite_float, default=0.0, metavar="S",
                        help="actuator first-order lag [s] (default 0)")
    parser.add_argument("--v-max", type=finite_float, default=vmax_default, metavar="M/S",
                        help="the drive's velocity limit v_max, the V_M of the bounds "
                             f"[m/s] (default the drive's, {vmax_default:g}; 0 = off)")
    parser.add_argument("--velocity", choices=PI_VELOCITY_KINDS, default="mean",
                        help="the measured velocity: mean over the period (an encoder) "
                             "or a sample (default mean)")
    parser.add_argument("--pm", type=positive_float, default=45.0, metavar="DEG",
                        help="the PI loop's phase margin [deg] (default 45)")
    what = parser.add_mutually_exclusive_group()
    what.add_argument("--k", type=positive_float, metavar="K",
                      help="the velocity gain to design around [1/s] (default 0.1/dt, "
                           "or the largest k the phase margin allows)")
    what.add_argument("--bandwidth", type=positive_float, metavar="W",
                      help="the PI loop's crossover [rad/s] instead of k")
    parser.add_argument("--observer-pole", type=positive_float, metavar="P",
                        help="the observer's fast pole -P [1/s] (default "
                             "5 max(sigma0/sigma1, (sigma1+sigma2)/m))")
    parser.add_argument("--na", type=positive_float, metavar="N",
                        help="the adaptation loop number N_a < 1 to design gamma for "
                             "(default the paper's at the same V_M and dt)")
    parser.add_argument("--emit", nargs="?", const="master", choices=("master", "sil"),
                        metavar="FORMAT",
                        help="print the model and gains as param-write lines (master, "
                             "the default) or --set options (sil) instead of the report")
    parser.add_argument("--json", metavar="PATH", help="every figure as JSON ('-': stdout)")
    parser.add_argument("-q", "--quiet", action="store_true",
                        help="no verdict line on stderr with --emit/--json -")
    return parser


@dataclasses.dataclass
class Design:
    params: Params                 # the plant (the drive's model) and the proposed gains
    ki: float                      # [1/s^2]
    dt: float
    tau: float
    v_max: float
    pi: object                     # design.PiDesign
    pi_margins: object             # design.PiMargins
    observer_poles: list           # the placed poles [1/s]
    ko_bound: float                # the paper's sufficient bound at V_M
    na: float                      # the adaptation loop number designed for
    analysis: object               # design.Analysis of params
    fw: fwcheck.FwCheck
    notes: list

    def values(self) -> dict[str, float]:
        out = {n: float(getattr(self.params, n)) for n in PLANT_NAMES}
        out.update({"l1": self.params.l1, "l2": self.params.l2, "k": self.params.k,
                    "ko": self.params.ko, "gamma": self.params.gamma, "ki": self.ki})
        return out

    def checks(self) -> dict[str, bool]:
        out = dict(self.analysis.checks())
        out["firmware_accepts"] = self.fw.ok
        out["pi_phase_margin"] = self.pi_margins.pm_deg > 0.0
        return out


def _ko_max() -> float:
    """The largest k_o the firmware's parameter table takes."""
    from . import sil
    return float(sil.param_info("ko")["max"])


def _fw_values(p: Params, ki: float, dt: float, v_max: float) -> dict[str, float]:
    vals = {n: float(getattr(p, n)) for n in PLANT_NAMES}
    vals.update({"l1": p.l1, "l2": p.l2, "k": p.k, "ko": p.ko, "gamma": p.gamma, "ki": ki,
                 "dt": dt, "v_max": v_max})
    return vals


def _pi(args, td: float):
    notes = []
    try:
        if args.bandwidth is not None:
            return pi_design_bandwidth(args.bandwidth, args.pm, td, args.tau), notes
        if args.k is not None:
            return pi_design_gain(args.k, args.pm, td, args.tau), notes
        k = K_DT_TARGET / args.dt
        try:
            return pi_design_gain(k, args.pm, td, args.tau), notes
        except PiDesignError:
            w_max = pi_max_bandwidth(args.pm, td, args.tau)
            k_max = w_max * math.sqrt(1.0 + (w_max * args.tau) ** 2)
            k = 0.8 * k_max
            notes.append(f"k = 0.1/dt = {format_value(K_DT_TARGET / args.dt)} 1/s exceeds "
                         f"what {format_value(args.pm)} deg allows with this lag "
                         f"(k < {k_max:.6g} 1/s): k = 0.8 of that")
            return pi_design_gain(k, args.pm, td, args.tau), notes
    except PiDesignError as exc:
        raise BadInput(str(exc)) from None


def design(args: argparse.Namespace) -> Design:
    changes = {n: getattr(args, f"param_{n}") for n in PLANT_NAMES
               if getattr(args, f"param_{n}") is not None}
    base = Params().replace(**changes)
    try:
        validate(base)
    except ValueError as exc:
        raise BadInput(str(exc)) from None
    if not args.tau >= 0.0:
        raise BadInput(f"--tau must be a lag >= 0 s, got {args.tau!r}")
    if not args.v_max >= 0.0:
        raise BadInput(f"--v-max must be >= 0 m/s (0 = off), got {args.v_max!r}")
    if args.na is not None and not args.na < 1.0:
        raise BadInput(f"--na must be < 1 (the firmware's bound), got {args.na!r}")
    td = pi_delay(args.dt, args.velocity)
    pi, notes = _pi(args, td)
    margins = pi_margins(pi.k, pi.ki, pi.td, pi.tau)
    p = base.replace(k=pi.k)

    # the observer: a pole on the zero -sigma0/sigma1, the other at -p_o
    zero = -p.sigma0 / p.sigma1
    p_o = args.observer_pole or OBSERVER_FACTOR * max(p.sigma0 / p.sigma1,
                                                      (p.sigma1 + p.sigma2) / p.m)
    ko = p.ko
    for _ in range(HALVINGS):
        poles = [complex(zero), complex(-p_o)]
        if abs(p_o + zero) < 1e-9 * p_o:        # a double pole: move it off the zero
            poles[1] = complex(-1.5 * p_o)
        try:
            p = place(p.replace(ko=ko), poles)
            res = analyse(p, max(args.v_max, 1e-9), poles)
        except (ValueError, NumericRangeError) as exc:
            raise BadInput(f"no observer for this plant: {exc}") from None
        ko_bound = res.ineq.ko_bound
        # k_o: twice the paper's bound, where the observer's accuracy bound allows
        ko = KO_FACTOR * ko_bound if math.isfinite(ko_bound) and ko_bound > 0 else p.ko
        ko = min(ko, _ko_max())             # the firmware's range
        step = math.inf
        for _ in range(HALVINGS):
            fw = fwcheck.check(_fw_values(p.replace(ko=ko), pi.ki, args.dt, args.v_max))
            step = fw.figures["observer_step"]
            if step <= 2.0 / OBSERVER_MARGIN or ko <= 1e-3:
                break
            ko *= 0.5
        p = p.replace(ko=float(f"{ko:.6g}"))
        if step <= 2.0 / OBSERVER_MARGIN or args.observer_pole is not None:
            break
        p_o *= 0.5
        notes.append(f"observer pole halved to -{p_o:.6g} 1/s (the firmware's observer "
                     "accuracy bound)")
    if ko < KO_FACTOR * ko_bound:
        why = ("its parameter range ends at " + format_value(_ko_max())
               if ko >= _ko_max() * (1 - 1e-6) else
               "the firmware's observer accuracy bound at this dt and V_M allows no more")
        notes.append(f"k_o = {ko:.6g} is below the paper's sufficient bound x{KO_FACTOR:g} "
                     f"({KO_FACTOR * ko_bound:.6g}): {why}")

    # gamma for the adaptation loop number
    na = args.na
    if na is None:
        paper = fwcheck.check({"dt": args.dt, "v_max": args.v_max})
        na = paper.figures["adapt_loop"]
    unit = fwcheck.check(_fw_values(p.replace(gamma=1.0), pi.ki, args.dt, args.v_max))
    per_gamma = unit.figures["adapt_loop"]
    gamma = float(f"{na / per_gamma:.6g}") if per_gamma > 0 else p.gamma
    p = p.replace(gamma=gamma)
    res = analyse(p, max(args.v_max, 1e-9), poles)
    fw = fwcheck.check(_fw_values(p, pi.ki, args.dt, args.v_max))
    return Design(p, pi.ki, args.dt, args.tau, args.v_max, pi, margins, poles,
                  res.ineq.ko_bound, na, res, fw, notes)


def _c(z: complex) -> str:
    z = complex(z)
    return f"{z.real:.6g}" if abs(z.imag) < 1e-12 else f"{z.real:.6g}{z.imag:+.6g}j"


def format_report(d: Design) -> str:
    p, g, a = d.params, d.pi_margins, d.analysis
    lines = []
    add = lines.append
    add("epac-gains design: gains for the plant below, checked by the firmware's validation")
    add("")
    add("plant (the drive's model):")
    add("  m=%s kg  sigma0=%s N/m  sigma1=%s N*s/m  sigma2=%s N*s/m" % tuple(
        format_value(getattr(p, n)) for n in ("m", "sigma0", "sigma1", "sigma2")))
    add("  f_m=%s N  f_M=%s N  v_s=%s m/s  k_ba=%s" % tuple(
        format_value(getattr(p, n)) for n in ("fc", "fs", "vs", "kba")))
    add(f"  dt = {format_value(d.dt)} s, actuator lag tau = {format_value(d.tau)} s, "
        f"v_max = {format_value(d.v_max)} m/s" + (" (off)" if d.v_max == 0 else ""))
    add("")
    add("proposed gains:")
    add(f"  k     = {p.k:<12.6g} 1/s     PI rule at PM {format_value(d.pi.pm_deg)} deg: "
        f"crossover {g.omega_c:.6g} rad/s, measured PM {g.pm_deg:.2f} deg, GM "
        + (f"{g.gm:.4g} ({g.gm_db:.3g} dB)" if math.isfinite(g.gm) else "inf"))
    add(f"  ki    = {d.ki:<12.6g} 1/s^2   (the PI mode)")
    add(f"  l1    = {p.l1:<12.6g} 1/s     observer poles " + ", ".join(_c(z) for z in a.poles)
        + " 1/s (one on the zero -sigma0/sigma1)")
    add(f"  l2    = {p.l2:<12.6g} -       G_o SPR: {'yes' if a.spr.spr else 'NO'}, "
        f"KY certificate: {'yes' if a.kyp.found else 'NO'} "
        f"(lambda_m = {a.kyp.lambda_min_Q:.6g})")
    add(f"  ko    = {p.ko:<12.6g} -       paper's sufficient bound at V_M: "
        f"{d.ko_bound:.6g} ({'met' if p.ko > d.ko_bound else 'not met'})")
    add(f"  gamma = {p.gamma:<12.6g} s/m^2   adaptation loop number N_a = {d.na:.6g} "
        "(< 1)")
    for n in d.notes:
        add(f"  note: {n}")
    add("")
    lines.extend(fwcheck.format_check(d.fw))
    add("")
    add(_verdict(d))
    return "\n".join(lines) + "\n"


def _verdict(d: Design) -> str:
    failed = [n for n, ok in d.checks().items() if not ok]
    if failed:
        extra = f": {d.fw.verdict_reason()}" if not d.fw.ok else ""
        return "verdict: FAIL (" + ", ".join(failed) + extra + ")"
    return "verdict: PASS"


def as_dict(d: Design) -> dict:
    return {"values": d.values(), "dt_s": d.dt, "tau_s": d.tau, "v_max_m_per_s": d.v_max,
            "pi": {**d.pi.as_dict(), "margins": d.pi_margins.as_dict()},
            "observer_poles": [[z.real, z.imag] for z in map(complex, d.analysis.poles)],
            "ko_bound": d.ko_bound, "na": d.na, "checks": d.checks(),
            "firmware": dataclasses.asdict(d.fw), "notes": d.notes,
            "pass": all(d.checks().values())}


def body(args: argparse.Namespace) -> int:
    d = design(args)
    ok = all(d.checks().values())
    out_taken = args.emit is not None or args.json == "-"
    if args.json is not None:
        write_json(args.json, as_dict(d))
    if args.emit == "master":
        sys.stdout.write("\n".join(master_lines(d.values())) + "\n")
    elif args.emit == "sil":
        sys.stdout.write(sil_set_options(d.values()) + "\n")
    if out_taken:
        if not args.quiet or not ok:
            print(f"epac-gains design: {_verdict(d)}", file=sys.stderr)
    else:
        sys.stdout.write(format_report(d))
    return EXIT_OK if ok else EXIT_CHECK_FAILED


def run(argv: Sequence[str]) -> int:
    """``epac-gains design ARGS``: the exit status (for tests)."""
    return run_main("epac-gains", build_parser, body, argv)
