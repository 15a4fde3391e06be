"""epac-ident apply: put an identification (ident.json) into a drive.

What it writes (docs/tools.md "epac-ident"): every model parameter the
identification gave a value (m, sigma0, sigma1, sigma2, fc, fs, vs, kba;
those it could not identify keep the drive's value, and it says so), every
gain ``epac-gains design`` gives for that model, and the mode (``--mode``,
the robust mode by default: the compensator the model is for; ``keep``
leaves the drive's) (``writes``). Then ParamSave.

All or nothing: one atomic set (``ident_run.write_params``: the drive
validates the whole configuration at the commit); on a drive without
atomic sets every value is read first and, when the drive refuses one, the
ones already written are written back and nothing is saved.  ``--dry-run``
prints the writes as ``param-write`` lines (the format ``epac-master param
apply`` reads), ``--as-sil`` as epac-sil options; neither touches a bus.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from .commands import describe_state, param_access, param_store, wait_alive
from .errors import EXIT_DRIVE, EXIT_OK, BadInput, ToolError
from .ident_fit import PARAM_NAMES
from .link import open_link
from .model import format_value
from .protocol import MODE_CODES, OBSERVER_MODES, STATE_DISABLED

PROG = "epac-ident apply"
#: the dynamic parameters of the model (the pre-sliding fit's)
DYNAMIC_NAMES = ("sigma0", "sigma1", "kba")
#: the robust mode's adaptation gain of sigma1 written with the model
#: (rob_gsigma1, 1/(N m); the drive's default is 0.6).  sigma1 is the
#: least certain of the values the mode uses (its 95 % interval often
#: +-50 %), and where the bristles damp more than the loop (sigma1 > m k)
#: the mode's RMS follows it closely; at 200 the estimate moves to the
#: axis's within its box.  Measured (docs/tools.md, "After apply"): the
#: sweep's 19 refitted plants within 1.5x of the plant's own model on 14
#: (11 at 60, 7 at the default), at most 0.2x the best PI on 11 (10, 4);
#: plant 2035 (1.1 kg, sigma1 ten times m k) stays within 2e-3 m/s (the
#: PI: 8.4e-3) with its sigma1 0.5x to 2x off.  The cost: the paper's
#: square through an ideal sensor 1.4e-5 -> 2.4e-4 m/s (its goal 5e-4);
#: through the noisy encoder it is 2.44e-4 at any of these gains.
ROB_GSIGMA1 = 200.0


def read_ident(path: Path) -> dict:
    """The identified values of ident.json: name -> value, only those given."""
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise BadInput(f"{path}: {exc}") from None
    params = doc.get("params") if isinstance(doc, dict) else None
    if not isinstance(params, dict):
        raise BadInput(f"{path}: no 'params' object: not an ident.json")
    out = {}
    for name in PARAM_NAMES:
        entry = params.get(name)
        if not isinstance(entry, dict) or "value" not in entry:
            raise BadInput(f"{path}: params.{name}.value missing")
        value = entry["value"]
        if value is None:
            continue
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            raise BadInput(f"{path}: params.{name}.value {value!r} is not a finite number")
        out[name] = float(value)
    if not out:
        raise BadInput(f"{path}: no identified parameter to apply")
    return out


def writes(ident: dict, args: argparse.Namespace) -> tuple[list[tuple[str, float]], list[str]]:
    """The parameters to write and notes for the user: the identified model
    (an f_M not identified is written as f_m when the drive's own would be
    below it: no Stribeck dip, rather than a model the drive refuses), then
    every gain ``epac-gains design`` gives for that model (the PI mode's k,
    k_i at --bandwidth and --pm, the observer's L and k_o, the adaptation's
    gamma: the drive validates the observer and adaptation loops for the
    model whatever the mode, so the gains follow the mass)."""
    from . import gains_design
    notes = []
    model = dict(ident)
    if "fs" not in model and "fc" in model:
        default_fs = float(gains_design.Params().fs)
        if default_fs < model["fc"]:
            model["fs"] = model["fc"]
            notes.append(f"fs: not identified, and the drive's default ({default_fs:g} N) is "
                         f"below the identified f_m: written as f_m ({model['fc']:.6g} N, no "
                         f"Stribeck dip)")
    from . import sil
    sigma2_min = float(sil.param_info("sigma2")["min"])      # the drive's range
    if "sigma2" in model and model["sigma2"] < sigma2_min:
        notes.append(f"sigma2: {model['sigma2']:.6g} N s/m is below the drive's range (its "
                     f"interval reaches 0: no viscous friction seen): written as "
                     f"{sigma2_min:g}")
        model["sigma2"] = sigma2_min
    if "fs" in model and "fc" in model and model["fs"] < model["fc"]:
        notes.append(f"fs: {model['fs']:.6g} N is below f_m (no Stribeck dip seen): written "
                     f"as f_m, {model['fc']:.6g} N")
        model["fs"] = model["fc"]
    notes += [f"{n}: not identified, the drive keeps its value"
              for n in PARAM_NAMES if n not in model]

    def design(values: dict):
        argv = [f"--{n}={values[n]:.9g}" for n in PARAM_NAMES if n in values]
        argv += ["--dt", f"{args.dt:.9g}", "--pm", f"{args.pm:g}"]
        if args.bandwidth is not None:
            argv += ["--bandwidth", f"{args.bandwidth:g}"]
        try:
            return gains_design.design(gains_design.build_parser().parse_args(argv))
        except BadInput as exc:
            raise BadInput(f"no gains for the identified model: {exc.message}") from None

    d = design(model)
    mode = getattr(args, "mode", "robust")
    gamma_floor = None
    if not d.fw.ok and mode not in ("keep", *OBSERVER_MODES):
        # the design's check is the paper mode's; the mode written runs no
        # observer (epac_mode_runs_observer), and its bounds are the drive's
        # verdict on the set with that mode.  The paper's adaptation gain
        # gamma runs in none of those modes: one designed below the drive's
        # range (heavily damped bristles give ~1e-12) is written as its least
        from . import fwcheck
        values = dict(d.fw.values, mode=float(MODE_CODES[mode]))
        gamma_min = float(sil.param_info("gamma")["min"])
        if values.get("gamma", gamma_min) < gamma_min:
            gamma_floor = gamma_min
            values["gamma"] = gamma_min
        fw = fwcheck.check(values)
        if fw.ok and gamma_floor is not None:
            notes.append(f"gamma: {d.fw.values['gamma']:.6g} s/m^2 as designed is below the "
                         f"drive's range; written as {gamma_min:g} (the {mode} mode does not "
                         f"run the paper's adaptation)")
        if fw.ok:
            notes.append(f"the modes that run the paper's observer ({', '.join(OBSERVER_MODES)}) "
                         f"cannot run this model at dt ({d.fw.bad}: {d.fw.message}); the "
                         f"{mode} mode can, and a later write of one of those modes is "
                         f"refused by the drive")
            d.fw = fw
    if not d.fw.ok and d.fw.bad in ("l1", "l2", "ko", "dt", "gamma") and \
            any(n in model for n in DYNAMIC_NAMES):
        # bristles too stiff for the observer at this dt: the drive's
        # validation refuses the model whatever the gains; the static model
        # and the mass (all the PI mode and the static compensation use)
        # go in, the dynamic parameters stay the drive's
        first = d.fw
        static = {n: v for n, v in model.items() if n not in DYNAMIC_NAMES}
        d = design(static)
        if d.fw.ok:
            dropped = [n for n in DYNAMIC_NAMES if n in model]
            notes.append(f"{', '.join(dropped)}: not written: with them the observer fails the "
                         f"firmware's bound ({first.bad}: {first.message}); the {mode} mode "
                         f"(and every mode that runs the paper's observer) cannot run the "
                         f"identified bristles at this dt, and the drive keeps its values "
                         f"(--mode robust runs them)")
            model = static
    if not d.fw.ok:
        raise BadInput(f"no gains for the identified model the drive accepts: {d.fw.bad}: "
                       f"{d.fw.message}")
    out = [(n, model[n]) for n in PARAM_NAMES if n in model]
    gains = d.values()
    if gamma_floor is not None and d.fw.ok:
        gains["gamma"] = gamma_floor
    out += [(n, gains[n]) for n in ("k", "ki", "l1", "l2", "ko", "gamma")]
    if mode == "robust" and args.rob_gsigma1 is not None:
        out.append(("rob_gsigma1", float(args.rob_gsigma1)))
        notes.append(f"rob_gsigma1: {args.rob_gsigma1:g} 1/(N m), the robust mode's adaptation "
                     f"of sigma1 (the drive's default 0.6), so that its estimate moves to the "
                     f"axis's: sigma1 is the least certain of the model's values")
    if mode != "keep":
        out.append(("mode", float(MODE_CODES[mode])))
        notes.append(f"mode: {mode} ({MODE_CODES[mode]})"
                     + (", the compensator the model is for" if mode == "robust" else ""))
    pm = d.pi_margins
    notes.append(f"gains of epac-gains design for the identified model: k {gains['k']:.6g} "
                 f"1/s, k_i {gains['ki']:.6g} 1/s^2 (phase margin {pm.pm_deg:.1f} deg"
                 + (f", --bandwidth {args.bandwidth:g}" if args.bandwidth is not None else "")
                 + f"), l1 {gains['l1']:.6g}, l2 {gains['l2']:.6g}, k_o {gains['ko']:.6g}, "
                 f"gamma {gains['gamma']:.6g}")
    return out, notes


def apply(args: argparse.Namespace) -> int:
    ident = read_ident(args.ident)
    plan, notes = writes(ident, args)
    for n in notes:
        print(f"note: {n}", file=sys.stderr if args.as_sil else sys.stdout)
    if args.as_sil:
        # the same values as epac-sil options (an epac-compare --row, a SIL
        # run of the identified model), the mode left to the run's --mode
        # (epac-compare runs every mode on a row)
        print(" ".join(f"--set {name}={format_value(value)}" for name, value in plan
                       if name != "mode"))
        return EXIT_OK
    for name, value in plan:
        print(f"param-write {name} {format_value(value)}")
    if args.dry_run:
        return EXIT_OK
    link = open_link(args)
    node = args.node
    try:
        hb = wait_alive(link, node, args.timeout)
        if hb.signals["State"] != STATE_DISABLED:
            raise ToolError(EXIT_DRIVE, f"node {node} is {describe_state(link.proto, hb)}: "
                                        f"the model is written while SwitchOnDisabled "
                                        f"(epac-master disable --node {node})")
        pids = {n: link.proto.param_ids[n] for n, _ in plan}
        before = {n: param_access(link, node, pids[n], None, args.timeout).signals["Value"]
                  for n, _ in plan}
        done: list[str] = []
        try:
            # one atomic set, or in an order the drive takes
            # (ident_run.write_params)
            from .ident_run import write_params
            failed = write_params(link, node, dict(plan), args.timeout)
            done = [] if any(f.startswith("*:") for f in failed) else \
                [n for n, _ in plan if not any(f.startswith(n + ":") for f in failed)]
            if failed:
                raise ToolError(EXIT_DRIVE, f"node {node} refused " + "; ".join(failed))
        except ToolError as exc:
            undo_failed = []
            for name in reversed(done):
                try:
                    param_access(link, node, pids[name], before[name], args.timeout)
                except ToolError as undo:
                    undo_failed.append(f"{name}: {undo.message}")
            if undo_failed:
                exc.message += ("; and the drive is NOT as it was: " + "; ".join(undo_failed))
            else:
                exc.message += (f"; the {len(done)} value(s) written before it were written "
                                f"back, nothing saved")
            raise
        if not args.no_save:
            resp = param_store(link, node, True, args.timeout)
            print(f"saved: {resp.signals['Count']} parameters in the drive's store")
        print(f"{PROG}: node {node}: {len(plan)} parameters written")
    finally:
        link.close()
    return EXIT_OK


def _gain(text: str) -> float | None:
    if text == "keep":
        return None
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number or 'keep': {text!r}") from None
    if not (math.isfinite(value) and value >= 0.0):
        raise argparse.ArgumentTypeError(f"a gain >= 0: {text!r}")
    return value


def add_arguments(p: argparse.ArgumentParser) -> None:
    import can.cli
    from .master import node_id
    from .model import ctrl_rate_hz_default
    p.add_argument("ident", type=Path, help="ident.json (epac-ident fit or run)")
    p.add_argument("--node", type=node_id, default=1, metavar="N", help="drive node id (1)")
    p.add_argument("--bandwidth", type=float, default=None, metavar="W",
                   help="also write the PI gains k, k_i designed for this crossover "
                        "[rad/s] (epac-gains pi)")
    p.add_argument("--pm", type=float, default=45.0, help="phase margin [deg] (45)")
    p.add_argument("--dt", type=float, default=1.0 / ctrl_rate_hz_default(),
                   help="the drive's control period for the design [s]")
    p.add_argument("--mode", choices=("keep", *MODE_CODES), default="robust",
                   help="the mode to leave the drive in (robust: the compensator the "
                        "model is for; keep: the drive's, the model then checked as the "
                        "paper's mode takes it)")
    p.add_argument("--rob-gsigma1", type=_gain, default=ROB_GSIGMA1, metavar="G",
                   help=f"with --mode robust, the adaptation gain of sigma1 to write "
                        f"[1/(N m)] ({ROB_GSIGMA1:g}; 'keep': the drive's)")
    p.add_argument("--dry-run", action="store_true",
                   help="print the param-write lines only; no bus")
    p.add_argument("--no-save", action="store_true", help="write, but no ParamSave")
    p.add_argument("--as-sil", action="store_true",
                   help="print the writes as epac-sil --set options on one line (the notes "
                        "on stderr; the mode left to epac-sil's --mode); no bus")
    p.add_argument("--timeout", type=float, default=1.0,
                   help="how long to wait for a heartbeat or an answer [s] (1)")
    p.add_argument("--dbc", default=None, help="the DBC (default: the repository's)")
    can.cli.add_bus_arguments(p)


__all__ = ["apply", "add_arguments", "read_ident", "writes"]

if __name__ == "__main__":      # pragma: no cover
    sys.exit("use epac-ident apply")
