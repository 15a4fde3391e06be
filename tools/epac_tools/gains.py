"""epac-gains: check (or place) the observer and controller gains.

Implements the design checks of section 3 of the paper on the state-space
form of eqs. (9)-(12): observability of (c, A), the observer error matrix
A - L c and its poles, strict positive realness of
G_o(s) = c (sI - A + L c)^-1 b (frequency test and a KY-lemma certificate,
eq. (15)), and the paper's sufficient stability inequalities for k_o and k.
The math lives in epac_tools.design; this module only parses and prints.
``epac-gains pi ...`` (the PI velocity mode's designer) is handed to
epac_tools.gains_pi; every other command line is read as it always was.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from typing import Sequence

import numpy as np

from . import __version__
from .cli import (EXIT_CHECK_FAILED, EXIT_OK, ArgumentParser, BadInput,
                  add_param_options, params_from_args, run_main, write_json)
from . import fwcheck
from .design import Analysis, NumericRangeError, analyse, place
from .model import (GAIN_NAMES, PARAM_NAMES, Params, format_value,
                    master_lines, select, sil_set_options)

DESCRIPTION = """\
Check the adaptive compensator's gains against the conditions of section 3
of the paper, for the state x = (v, z) with v [m/s] the measured velocity and
z [m] the bristle deflection:

  A = [[-(sigma1+sigma2)/m, -sigma0/m], [1, 0]], b = (sigma1/m, -1), c = (1, 0)

  1. (c, A) observable (rank of [c; cA] is 2);
  2. A - L c Hurwitz (observer poles, 1/s, in the open left half plane);
  3. G_o(s) = c (sI - A + L c)^-1 b strictly positive real: Hurwitz
     denominator, Re G_o(jw) > 0 for every w [rad/s] (log grid and an exact
     polynomial test), and w^2 Re G_o(jw) -> a positive limit;
  4. a KY-lemma certificate: P = P^T > 0 with P b = c^T and
     Q = -(P (A - L c) + (A - L c)^T P) > 0; P is chosen to maximise
     lambda_m = lambda_min(Q) (P has 3 unknowns, P b = c^T fixes 2).

It also reports the paper's sufficient inequalities at |v| < V_M (--vmax):
  k_o > (sigma0 V_M / f_m)^2 / (0.5 lambda_m)
  k   > (sigma1 sigma0 V_M / (m f_m) + sigma0/m)^2 / (0.25 lambda_m)
These are informational (the paper's own gains do not meet them) unless
--strict is given. Gains are never changed silently: only --place changes L.

epac-gains pi designs the PI velocity mode's k and k_i for a phase margin
(its own options: epac-gains pi --help).
"""

EPILOG = """\
units: m [kg], sigma0 [N/m], sigma1 and sigma2 [N*s/m], fc = f_m and
fs = f_M [N], vs [m/s], kba [-], l1 [1/s], l2 [-], k [1/s], ko [-],
gamma [s/m^2] (the units of the drive's parameter table, epac-sil --help),
--vmax [m/s], --place poles [1/s].

The firmware's own validation decides too: the values go through the
drive's epac_settings_validate (build/host/libepacsil.so, the very code the
drive runs on a ParamWrite), over the drive's defaults (dt = 1 ms, v_max =
2 m/s, ...; --set NAME=VALUE changes any of them); a set the drive refuses
is a FAIL naming the drive's reason. epac-gains design proposes gains for a
plant.

--place P1 P2: observer poles, real (e.g. --place -10 -5) or a complex
conjugate pair in Python notation (--place -3+2j -3-2j); the word "zero"
stands for the zero of G_o, -sigma0/sigma1: placing a pole there cancels it
and leaves G_o first order (the paper's design note).

--emit FORMAT prints the gains for another tool on stdout instead of the
report (the verdict goes to stderr); values use up to 12 significant digits:
  sil     one line: --set l1=13.96 --set l2=0.6667 --set k=100 --set ko=10
          --set gamma=0.1   (options for the SIL harness)
  master  one line per parameter: "param-write NAME VALUE", NAME one of
          m sigma0 sigma1 sigma2 fc fs vs kba l1 l2 k ko gamma, VALUE a
          decimal number in SI units (input for the master tool)
  Only the gains (l1 l2 k ko gamma) are emitted unless --emit-all is given,
  which adds the model parameters in the same order.

--json PATH writes every figure (matrices, poles, G_o, SPR test, P, Q,
lambda_m, bounds, checks) as JSON; PATH "-" means stdout. Complex numbers
are [re, im] pairs; a figure that does not exist (no bound when
lambda_m <= 0) is null.

exit status: 0 all checks pass, 1 a check failed (report still printed),
2 bad input (message names the option).
"""


def build_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(
        prog="epac-gains", description=DESCRIPTION, epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version",
                        version=f"%(prog)s {__version__}")
    add_param_options(parser)
    parser.add_argument("--vmax", type=float, default=10.0, metavar="M/S",
                        help="V_M, bound on |v| for the inequalities [m/s] "
                             "(default 10)")
    parser.add_argument("--place", nargs=2, metavar=("P1", "P2"),
                        help="place the observer poles (eig of A - L c) "
                             "[1/s] and check the resulting L")
    parser.add_argument("--strict", action="store_true",
                        help="count the sufficient inequalities as checks")
    parser.add_argument("--json", metavar="PATH",
                        help="write all figures as JSON to PATH ('-': stdout)")
    parser.add_argument("--emit", choices=("sil", "master"),
                        help="print the gains for the SIL harness or the "
                             "master tool instead of the report")
    parser.add_argument("--emit-all", action="store_true",
                        help="with --emit: all 13 parameters, not only gains")
    parser.add_argument("-q", "--quiet", action="store_true",
                        help="no verdict line on stderr with --emit/--json -")
    fwcheck.add_set_option(parser)
    return parser


def parse_pole(text: str, params: Params) -> complex:
    """One --place value: a number, a complex like -3+2j, or 'zero'."""
    word = text.strip().lower()
    if word == "zero":
        if params.sigma1 <= 0.0:
            raise BadInput("--place zero: G_o has no finite zero when "
                           "sigma1 = 0")
        return complex(-params.sigma0 / params.sigma1)
    try:
        value = complex(word.replace("i", "j"))
    except ValueError:
        raise BadInput(f"--place: not a number: {text.strip()!r} "
                       "(use e.g. -5, -3+2j or zero)") from None
    if not (math.isfinite(value.real) and math.isfinite(value.imag)):
        raise BadInput(f"--place: pole must be finite, got {text.strip()!r}")
    return value


def _cplx(z: complex, digits: int = 6) -> str:
    z = complex(z)
    if abs(z.imag) <= 1e-12 * max(1.0, abs(z)):
        return f"{z.real:.{digits}g}"
    sign = "+" if z.imag >= 0 else "-"
    return f"{z.real:.{digits}g}{sign}{abs(z.imag):.{digits}g}j"


def _poly(coeffs: Sequence[float], var: str = "s") -> str:
    coeffs = list(coeffs)
    n = len(coeffs) - 1
    terms = []
    for i, a in enumerate(coeffs):
        power = n - i
        if a == 0.0 and len(coeffs) > 1:
            continue
        mag = f"{abs(a):.6g}"
        if power > 0 and mag == "1":
            mag = ""
        pw = "" if power == 0 else (var if power == 1 else f"{var}^{power}")
        body = (mag + (" " if mag and pw else "") + pw) or "0"
        sign = "-" if a < 0 else "+"
        terms.append((sign, body))
    if not terms:
        return "0"
    first_sign, first = terms[0]
    text = ("-" if first_sign == "-" else "") + first
    for sign, body in terms[1:]:
        text += f" {sign} {body}"
    return text


def _matrix(m: np.ndarray, indent: str = "    ") -> str:
    rows = ["[" + ", ".join(f"{x:11.6g}" for x in row) + "]" for row in m]
    return "\n".join(indent + r for r in rows)


def _yes(flag: bool) -> str:
    return "yes" if flag else "NO"


def format_report(res: Analysis, strict: bool = False,
                  fw: fwcheck.FwCheck | None = None) -> str:
    """The human-readable report."""
    p = res.params
    lines = []
    add = lines.append
    add("epac-gains: observer and controller gain check (paper, section 3)")
    add("")
    add("parameters (SI):")
    add("  plant  m=%s kg  sigma0=%s N/m  sigma1=%s N*s/m  sigma2=%s N*s/m"
        % tuple(format_value(getattr(p, n))
                for n in ("m", "sigma0", "sigma1", "sigma2")))
    add("         f_m=%s N  f_M=%s N  v_s=%s m/s  k_ba=%s"
        % tuple(format_value(getattr(p, n)) for n in ("fc", "fs", "vs",
                                                      "kba")))
    add("  gains  l1=%s 1/s  l2=%s  k=%s 1/s  k_o=%s  gamma=%s"
        % tuple(format_value(getattr(p, n)) for n in GAIN_NAMES))
    if res.placed is not None:
        add("  L placed for observer poles: "
            + ", ".join(_cplx(z) for z in res.placed))
    add("")
    add("state space, eqs. (9)-(12), x = (v, z):")
    add("  A =")
    add(_matrix(res.A))
    add("  b = (%s)^T   c = (%s)" % (", ".join(f"{x:.6g}" for x in res.b.ravel()),
                                     ", ".join(f"{x:.6g}" for x in res.c.ravel())))
    add("")
    add(f"[1] (c, A) observable: {_yes(res.observable)} "
        f"(rank [c; cA] = {res.obs_rank})")
    add(f"[2] A - L c Hurwitz: {_yes(res.hurwitz)}")
    add("  A - L c =")
    add(_matrix(res.F))
    add("  poles: " + ", ".join(_cplx(z) for z in res.poles) + "  [1/s]")
    add(f"[3] G_o(s) = c (sI - A + Lc)^-1 b strictly positive real: "
        f"{_yes(res.spr.spr)}")
    add(f"  G_o(s) = ({_poly(res.num)}) / ({_poly(res.den)})")
    if res.zeros.size:
        add("  zeros: " + ", ".join(_cplx(z) for z in res.zeros))
    if res.cancelled:
        add("  pole-zero cancellation at "
            + ", ".join(_cplx(z) for z in res.cancelled)
            + f": minimal G_o(s) = ({_poly(res.min_num)}) / "
              f"({_poly(res.min_den)})")
    s = res.spr
    add(f"  relative degree {s.relative_degree}; denominator Hurwitz: "
        f"{_yes(s.hurwitz)}")
    add(f"  Re G_o(j0) = {s.re_at_zero:.6g}; min Re G_o(jw) on "
        f"{s.grid_points} log points, w in [{s.grid_w_range[0]:.3g}, "
        f"{s.grid_w_range[1]:.3g}] rad/s: {s.grid_min_re:.6g} at "
        f"w = {s.grid_argmin_w:.6g}")
    add(f"  Re G_o(jw) > 0 for all w (exact, roots in w^2): "
        f"{_yes(s.exact_positive)}")
    add(f"  lim w^2 Re G_o(jw) (w -> inf) = {s.w2_re_limit:.6g}"
        + ("" if s.w2_re_limit > 0 else "  (must be > 0)"))
    k = res.kyp
    add(f"[4] KY lemma certificate, eq. (15): {_yes(k.found)}")
    add("  P =")
    add(_matrix(k.P))
    add("  Q = -(P (A - Lc) + (A - Lc)^T P) =")
    add(_matrix(k.Q))
    add(f"  lambda_min(P) = {k.lambda_min_P:.6g}, lambda_m = lambda_min(Q) "
        f"= {k.lambda_min_Q:.6g}, |P b - c^T| = {k.pb_residual:.2g}")
    add(f"  {k.note}")
    q = res.ineq
    add("")
    add(f"sufficient inequalities at V_M = {format_value(q.vmax)} m/s "
        f"(lambda_m = {q.lambda_m:.6g})"
        + ("" if strict else ", informational") + ":")
    add(f"  k_o > (sigma0 V_M/f_m)^2 / (0.5 lambda_m) = "
        f"{q.ko_numerator:.6g} / {0.5 * q.lambda_m:.6g} = {q.ko_bound:.6g};"
        f" k_o = {format_value(q.ko)}: {'met' if q.ko_met else 'not met'}")
    add(f"  k > (sigma1 sigma0 V_M/(m f_m) + sigma0/m)^2 / (0.25 lambda_m) = "
        f"{q.k_numerator:.6g} / {0.25 * q.lambda_m:.6g} = {q.k_bound:.6g};"
        f" k = {format_value(q.k)} 1/s: {'met' if q.k_met else 'not met'}")
    add("")
    add("observer error in pre-sliding, e' = (A - Lc - s k_o b c) e, by the sign s")
    add("of the k_o e_o injection of eq. (14) (informational; firmware ko_sign):")
    for key, label in (("ko_sign_plus1", "s = +1 (error eq. and Lyapunov; default)"),
                       ("ko_sign_minus1_as_printed", "s = -1 (eq. (14) as printed)")):
        inj = res.injection[key]
        eig = ", ".join(_cplx(complex(re, im)) for re, im in inj["eigenvalues"])
        add(f"  {label}: eigenvalues {eig} [1/s]: "
            + ("Hurwitz" if inj["hurwitz"] else "NOT Hurwitz (the estimate diverges in slow motion)"))
    if fw is not None:
        add("")
        lines.extend(fwcheck.format_check(fw))
    add("")
    add(_verdict(res, strict, fw))
    return "\n".join(lines) + "\n"


def _verdict(res: Analysis, strict: bool, fw: fwcheck.FwCheck | None = None) -> str:
    failed = [name for name, ok in res.checks().items() if not ok]
    if fw is not None and not fw.ok:
        failed.append(f"firmware refuses: {fw.verdict_reason()}")
    if strict:
        if not res.ineq.ko_met:
            failed.append("ko_inequality")
        if not res.ineq.k_met:
            failed.append("k_inequality")
    if failed:
        return "verdict: FAIL (" + ", ".join(failed) + ")"
    return "verdict: PASS"


def emit_text(params: Params, fmt: str, include_all: bool = False) -> str:
    """The gains (or all parameters) in the 'sil' or 'master' format."""
    names = PARAM_NAMES if include_all else GAIN_NAMES
    values = select(params, names)
    if fmt == "sil":
        return sil_set_options(values) + "\n"
    if fmt == "master":
        return "\n".join(master_lines(values)) + "\n"
    raise ValueError(f"unknown emit format {fmt!r}")


def run(argv: Sequence[str] | None = None) -> int:
    """The CLI, returning the exit status (for tests). A command line that
    starts with ``pi`` is the PI designer's (epac_tools.gains_pi)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["pi"]:
        from . import gains_pi
        return gains_pi.run(argv[1:])
    if argv[:1] == ["design"]:
        from . import gains_design
        return gains_design.run(argv[1:])
    return run_main("epac-gains", build_parser, _body, argv)


def _body(args: argparse.Namespace) -> int:
    if not (math.isfinite(args.vmax) and args.vmax > 0.0):
        raise BadInput(f"--vmax must be a finite speed > 0 m/s, "
                       f"got {args.vmax!r}")
    params = params_from_args(args)
    placed = None
    if args.place is not None:
        if args.param_l1 is not None or args.param_l2 is not None:
            raise BadInput("--place computes l1 and l2; do not give "
                           "--l1/--l2 with it")
        placed = [parse_pole(t, params) for t in args.place]
        try:
            params = place(params, placed)
        except ValueError as exc:
            raise BadInput(f"--place: {exc}") from None
    try:
        result = analyse(params, args.vmax, placed)
    except NumericRangeError as exc:
        raise BadInput(str(exc)) from None

    fw = fwcheck.check({**params.as_dict(), **dict(args.fw_set)})
    ok = result.all_pass(args.strict) and fw.ok
    verdict = _verdict(result, args.strict, fw)
    stdout_taken = args.emit is not None or args.json == "-"
    if args.json is not None:
        doc = result.as_dict()
        doc["strict"] = bool(args.strict)
        doc["firmware"] = dataclasses.asdict(fw)
        doc["pass"] = ok
        doc["emit"] = {"sil": emit_text(params, "sil", args.emit_all).strip(),
                       "master": emit_text(params, "master",
                                           args.emit_all).splitlines()}
        write_json(args.json, doc)
    if args.emit is not None:
        sys.stdout.write(emit_text(params, args.emit, args.emit_all))
    if stdout_taken:
        if not args.quiet or not ok:
            print(f"epac-gains: {verdict}", file=sys.stderr)
    else:
        sys.stdout.write(format_report(result, args.strict, fw))
    return EXIT_OK if ok else EXIT_CHECK_FAILED


def main() -> None:
    sys.exit(run())


if __name__ == "__main__":
    main()
