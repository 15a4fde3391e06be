"""epac-ident apply: put an identification (ident.json) into a drive.

What it writes (docs/tools.md "epac-ident"): every model parameter the
identification gave a value (m, sigma0, sigma1, sigma2, fc, fs, vs, kba;
those it could not identify keep the drive's value, and it says so), and
the PI gains k and k_i that ``epac-gains pi`` designs for the crossover
``--bandwidth`` and phase margin ``--pm`` (k_i is also the robust mode's
integral gain; the gains are in 1/s and 1/s^2, so the identified mass
enters the force through the drive's m). Then ParamSave.

All or nothing: every value it will write is read first; when the drive
refuses one, the ones already written are written back, in reverse order,
and nothing is saved. ``--dry-run`` prints the writes as ``param-write``
lines (the format ``epac-master param apply`` reads) and touches no bus.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from .commands import describe_state, param_access, param_store, wait_alive
from .design import PiDesignError, pi_delay, pi_design_bandwidth, pi_margins
from .errors import EXIT_DRIVE, EXIT_OK, BadInput, ToolError
from .ident_fit import PARAM_NAMES
from .link import open_link
from .model import format_value
from .protocol import STATE_DISABLED

PROG = "epac-ident apply"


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
    """The parameters to write, in order, and notes for the user."""
    notes = [f"{n}: not identified, the drive keeps its value"
             for n in PARAM_NAMES if n not in ident]
    out = [(n, ident[n]) for n in PARAM_NAMES if n in ident]
    if args.bandwidth is not None:
        try:
            d = pi_design_bandwidth(args.bandwidth, args.pm, pi_delay(args.dt, "mean"), 0.0)
        except PiDesignError as exc:
            raise BadInput(f"--bandwidth {args.bandwidth:g}: {exc}") from None
        pm = pi_margins(d.k, d.ki, d.td, d.tau)
        out += [("k", d.k), ("ki", d.ki)]
        notes.append(f"k {d.k:.6g} 1/s, k_i {d.ki:.6g} 1/s^2 (epac-gains pi --bandwidth "
                     f"{args.bandwidth:g} --pm {args.pm:g}: phase margin "
                     f"{pm.pm_deg:.1f} deg measured)")
    return out, notes


def apply(args: argparse.Namespace) -> int:
    ident = read_ident(args.ident)
    plan, notes = writes(ident, args)
    for n in notes:
        print(f"note: {n}")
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
            for name, value in plan:
                param_access(link, node, pids[name], value, args.timeout)
                done.append(name)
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
    p.add_argument("--dry-run", action="store_true",
                   help="print the param-write lines only; no bus")
    p.add_argument("--no-save", action="store_true", help="write, but no ParamSave")
    p.add_argument("--timeout", type=float, default=1.0,
                   help="how long to wait for a heartbeat or an answer [s] (1)")
    p.add_argument("--dbc", default=None, help="the DBC (default: the repository's)")
    can.cli.add_bus_arguments(p)


__all__ = ["apply", "add_arguments", "read_ident", "writes"]

if __name__ == "__main__":      # pragma: no cover
    sys.exit("use epac-ident apply")
