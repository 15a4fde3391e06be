"""epac-master: the CAN bus master for epac drives (the command line).

Streams a desired-velocity scenario to a drive as SetVelocity frames, reads
its heartbeat and telemetry, commands its state machine and reads/writes its
parameters. All bus and log I/O is python-can; the protocol (ids, signals,
value tables) comes from the DBC through epac_tools.protocol.

The parts: ``link`` (bus, log, Notifier reception, waiting for answers),
``runstats`` (the run summary's figures), ``commands`` (one function per
sub-command), and this module (options, ``run``).

Threads: a Notifier thread receives, logs and decodes every frame and keeps
the statistics; the main thread sends on absolute deadlines and never waits
for reception except where a command needs its heartbeat confirmation.
"""

from __future__ import annotations

import argparse
import re
import sys
from typing import Sequence

import can.cli

from . import __version__
from .cli import ArgumentParser, finite_float, positive_float, run_main
from .commands import COMMAND_FUNCS
from .errors import (EXIT_BUS, EXIT_DRIVE, EXIT_PARAM, EXIT_SILENT,  # noqa: F401 (re-exported)
                     BadInput)
from .link import PROG, open_link
from .scope import add_scope_parser
from .protocol import BROADCAST_NODE, MODE_NAMES, NODE_MAX, NODE_MIN, Protocol

__all__ = ["run", "main", "build_parser", "PROG", "EXIT_BUS", "EXIT_SILENT",
           "EXIT_DRIVE", "EXIT_PARAM"]

# ---------------------------------------------------------------------------
# argument parsing

DESCRIPTION = """\
Bus master for epac drives (protocol: firmware/protocol/epac.dbc, CAN 2.0A,
frame id = node << 5 | cmd, node 1..62, 63 = broadcast). The bus is opened
with python-can: -i/--interface, -c/--channel, -b/--bitrate and
--bus-kwargs NAME=VALUE ... as in python-can's own tools; what is not given
comes from python-can's config file (~/.canrc, can.ini) or $CAN_INTERFACE,
$CAN_CHANNEL, $CAN_BITRATE. Examples:

  epac-master -i socketcan -c vcan0 run --node 1 --scenario sine \\
      --duration 10 --log run.log
  epac-master -i socketcand -c can0 --bus-kwargs host=127.0.0.1 port=29536 \\
      monitor --node 1 --duration 5
  epac-gains --emit master > gains.txt; epac-master -i socketcan -c vcan0 \\
      param apply gains.txt --node 1

The bus options may be given before or after the sub-command.
"""

EPILOG = """\
exit status: 0 done, 1 a check failed (run --stop-mode silent: the watchdog
did not trip), 2 bad usage or input, 3 the bus cannot be opened or fails,
4 the node is silent (no heartbeat or no answer within --timeout), 5 the
drive is in Fault/QuickStopActive or refuses a state change, 6 a
ParamResponse with a status other than Ok, 130 interrupted.
"""

RUN_HELP = """\
Stream a desired-velocity scenario to the drive and report how it went.

Steps: wait for a heartbeat of --node (exit 4 if none within --timeout);
refuse a drive in Fault or QuickStopActive (exit 5); optionally write
telemetry_hz; send Enable and hold v_d(0) in SetVelocity frames until a
heartbeat shows OperationEnabled (so the 100 ms watchdog never starves);
then send one SetVelocity (Vd [m/s], VdDot [m/s^2], float32) per 1/--rate
s on absolute deadlines (no drift; a slot missed entirely is skipped, not
sent late in a burst) for --duration s; frame k carries the scenario at
t = k/rate. Telemetry and heartbeats are read all the time in another
thread. At the end, or on Ctrl-C / SIGTERM, send Disable and wait for a
heartbeat showing SwitchOnDisabled (--stop-mode disable), or just stop
sending and wait for the heartbeat that shows Fault with FaultCode Watchdog
(--stop-mode silent; exit 1 if it never comes).

Scenarios (the SIL's, sil/sil_scenario.h):
  sine[:AMP[:OMEGA]]     vd = AMP sin(OMEGA t), vd_dot = AMP OMEGA cos(OMEGA t)
                         (default 10 m/s, 10 rad/s)
  square[:AMP[:PERIOD]]  +AMP for the first half period, -AMP for the
                         second, vd_dot = 0 (default 10 m/s, 2 s)
  step[:AMP[:T0]]        0 before T0 s, AMP after (default 1 m/s, 0.5 s)
  file:PATH              CSV with header t,vd[,vd_dot] (s, m/s, m/s^2),
                         linear interpolation, segment slope without vd_dot,
                         end values held (vd_dot 0) outside the file

Summary: frames sent/received per message, telemetry samples, Seq gaps per
TelemetryA/B/C (count, missing, where: "before->after after frame N"),
tracking RMS and max |V - Vd| from TelemetryA while enabled [m/s], AlphaHat
range, heartbeat Counter gaps and max interval, final state. --json writes
the same as JSON. --log writes every frame on the bus, both directions,
with python-can's writer chosen by suffix (.log = candump -L, "T"/"R"
marks the direction; also .asc, .blf, .csv, ...).
"""


def param_value_text(text: str):
    """argparse type: a finite float, or a name of a mode (kept as text;
    commands.param_value checks that the parameter is mode)."""
    if text.strip() in MODE_NAMES.values():
        return text.strip()
    return finite_float(text)


def node_id(text: str) -> int:
    """argparse type: a node id 1..62, or 63 (broadcast); 0x.. allowed."""
    try:
        value = int(text, 0)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a node id: {text!r}") from None
    if not NODE_MIN <= value <= BROADCAST_NODE:
        raise argparse.ArgumentTypeError(f"node id must be {NODE_MIN}..{NODE_MAX} "
                                         f"({BROADCAST_NODE} = broadcast), got {value}")
    return value


def _common(sub: argparse.ArgumentParser, node_help: str) -> None:
    sub.add_argument("--node", type=node_id, default=1, metavar="N",
                     help=node_help)
    sub.add_argument("--timeout", type=positive_float, default=1.0, metavar="S",
                     help="how long to wait for a heartbeat or an answer [s] "
                          "(default 1.0)")
    sub.add_argument("--heartbeat-ms", type=positive_float, default=100.0,
                     metavar="MS", help="the drive's heartbeat period [ms], "
                     "to judge heartbeat gaps (default 100)")
    sub.add_argument("--dbc", metavar="PATH",
                     help="protocol DBC (default: $EPAC_DBC or "
                          "firmware/protocol/epac.dbc of the repository)")
    sub.add_argument("--log", metavar="PATH",
                     help="log every frame on the bus, both directions "
                          "(.log = candump -L; python-can picks the writer "
                          "by suffix)")
    can.cli.add_bus_arguments(sub)


#: --node's help of the commands for one drive.
DRIVE_NODE_HELP = "drive node id 1..62 (default 1)"


def _subcommand(subs, name: str, node_help: str = DRIVE_NODE_HELP,
                **kwargs) -> argparse.ArgumentParser:
    """The sub-command ``name`` (subs.add_parser's keywords) with the
    options every command has (_common)."""
    p = subs.add_parser(name, **kwargs)
    _common(p, node_help)
    return p


def build_parser() -> argparse.ArgumentParser:
    raw = argparse.RawDescriptionHelpFormatter
    parser = ArgumentParser(prog=PROG, description=DESCRIPTION,
                                     epilog=EPILOG, formatter_class=raw)
    parser.add_argument("--version", action="version",
                        version=f"%(prog)s {__version__}")
    can.cli.add_bus_arguments(parser)
    subs = parser.add_subparsers(dest="command", metavar="COMMAND",
                                 required=True)

    p = _subcommand(subs, "run", help="stream a scenario, report the run",
                    description=RUN_HELP, epilog=EPILOG,
                    formatter_class=raw)
    p.add_argument("--scenario", default="sine", metavar="SPEC",
                   help="sine[:AMP[:OMEGA]] | square[:AMP[:PERIOD]] | "
                        "step[:AMP[:T0]] | file:PATH (default sine)")
    p.add_argument("--rate", type=positive_float, default=100.0, metavar="HZ",
                   help="SetVelocity frames per second [Hz] (default 100)")
    p.add_argument("--duration", type=positive_float, default=10.0, metavar="S",
                   help="scenario length [s] (default 10)")
    p.add_argument("--telemetry-hz", type=positive_float, metavar="HZ",
                   help="write parameter telemetry_hz first [Hz] (up to the "
                        "control rate, 1000)")
    p.add_argument("--no-enable", action="store_true",
                   help="do not send Enable (stream to a disabled drive)")
    p.add_argument("--stop-mode", choices=("disable", "silent"),
                   default="disable",
                   help="disable: send Disable and wait for SwitchOnDisabled;"
                        " silent: stop sending and expect the watchdog "
                        "Fault (default disable)")
    p.add_argument("--json", metavar="PATH",
                   help="also write the summary as JSON to PATH")

    for name, text in (("enable", "Enable (only from SwitchOnDisabled); "
                                  "confirmed by OperationEnabled"),
                       ("disable", "Disable; confirmed by SwitchOnDisabled"),
                       ("estop", "EmergencyStop (latched); confirmed by "
                                 "QuickStopActive"),
                       ("clear", "ClearFault (Fault or QuickStopActive -> "
                                 "SwitchOnDisabled)")):
        p = _subcommand(subs, name, help=text, epilog=EPILOG,
                        formatter_class=raw,
                        description=f"Send Command {text}, and wait for "
                        "a heartbeat of the node that confirms it. "
                        "--node 63 broadcasts (id 0x7E0) to every node "
                        "heard within --timeout and waits for all of "
                        "them" + (" (not for enable)." if name == "enable"
                                  else "."),
                        node_help="node id 1..62, 63 = broadcast (default 1)")

    p = subs.add_parser("param", help="read/write drive parameters",
                        description="Read or write the drive's parameters "
                        "(ParamRead/ParamWrite -> ParamResponse). Values are "
                        "float32 in SI units (watchdog_ms in ms, "
                        "telemetry_hz in Hz, heartbeat_ms in ms). Writes are "
                        "only accepted while the drive is disabled. A "
                        "status other than Ok exits 6.", epilog=EPILOG,
                        formatter_class=raw)
    psubs = p.add_subparsers(dest="param_command", metavar="ACTION",
                             required=True)
    try:                      # the names of the default DBC's table
        names = " ".join(Protocol().param_ids)
    except BadInput:          # no DBC, or an invalid one: say it generically
        names = "the names of the DBC's ParamId table"
    q = _subcommand(psubs, "read", help="read one parameter",
                    description=f"Read one parameter. NAME is one of "
                    f"{names}, or a numeric id (e.g. 33 or 0x21).")
    q.add_argument("name", metavar="NAME|ID")
    q = _subcommand(psubs, "write", help="write one parameter",
                    description=f"Write one parameter (SI units). NAME "
                    f"is one of {names}, or a numeric id.")
    q.add_argument("name", metavar="NAME|ID")
    q.add_argument("value", type=param_value_text, metavar="VALUE",
                   help="a number in the parameter's SI unit; for mode also "
                        + ", ".join(f"{n} ({c})" for c, n in MODE_NAMES.items()))
    q = _subcommand(psubs, "apply", help="write the parameters of a file, all or nothing",
                    description="Write every 'param-write NAME VALUE' "
                    "line of FILE (as printed by 'epac-gains --emit "
                    "master'; blank lines and # comments allowed) as one "
                    "atomic set: ParamCommit Begin, a ParamStage per line "
                    "(a name given twice: the last value), ParamCommit "
                    "Commit. The drive checks the whole set once, so the "
                    "order of the lines never matters, and applies all of "
                    "it or nothing: a refusal (exit 6) names the line, the "
                    "constraint and its bound, and leaves the drive exactly "
                    "as it was. The file is checked completely first.")
    q.add_argument("file", metavar="FILE")
    q = _subcommand(psubs, "list", help="every parameter with its value, unit, range, meaning",
                    description="Read every parameter of the DBC's ParamId "
                    "table from the drive and print id, name, value (the "
                    "float32 read, shortest exact decimal), unit, range, "
                    "read-only ('ro') and meaning. Range and meaning are the "
                    "firmware's table (firmware/src/epac_param_table.c, read "
                    "through build/host/libepacsil.so; '?' without it).")
    q.add_argument("--json", action="store_true",
                   help="print the rows as JSON instead")
    q = _subcommand(psubs, "backup", help="save every parameter of the drive to a file",
                    description="Read every parameter and write FILE: one "
                    "'param-write NAME VALUE' line per writable parameter, "
                    "each value the shortest decimal of the float32 read "
                    "(param restore writes the very bits back); the "
                    "read-only ones (dt, node_id) as comments.")
    q.add_argument("file", metavar="FILE")
    q = _subcommand(psubs, "restore", help="write a backup back, all or nothing",
                    description="Write FILE (a backup, or any param apply "
                    "file) as one atomic set, as param apply does, then read "
                    "every parameter of it back and check it bit for bit "
                    "(exit 1 on a difference).")
    q.add_argument("file", metavar="FILE")
    q = _subcommand(psubs, "defaults", help="factory reset: the drive's defaults in force",
                    description="ParamCommit Defaults: the drive puts the "
                    "defaults it started from (its firmware's, for its "
                    "board) in force, all or nothing. Only while disabled "
                    "and with no atomic set open. The parameter store is "
                    "not written: param save keeps them over a restart.")
    q = _subcommand(psubs, "abort", help="discard an atomic set left open on the drive",
                    description="ParamCommit Abort: discard the atomic set "
                    "staged on the drive (one a master left open blocks "
                    "writes until it expires, 5 s after its last frame).")
    q = _subcommand(psubs, "save", help="save the parameters in force to the drive's store",
                    description="ParamSave: the drive writes every parameter "
                    "writable over CAN to its parameter store (a CRC-checked "
                    "record; flash on a board) and answers ParamStoreResponse. "
                    "Only while disabled. A status other than Ok exits 6.")
    q = _subcommand(psubs, "load", help="put the stored parameters in force",
                    description="ParamLoad: the drive reads its store and puts "
                    "the record in force, all or nothing, through the same "
                    "checks as a write (Corrupt: a damaged record; Invalid: "
                    "a value refused, named). Only while disabled. A status "
                    "other than Ok exits 6.")

    p = _subcommand(subs, "port-status", help="ask for the drive port's health",
                    description="Send PortStatusQuery and print the PortStatus "
                    "frame: CAN error counters, bus-off entries, received "
                    "frames lost, control periods overrun, the clock the MCU "
                    "runs on.", epilog=EPILOG, formatter_class=raw)

    p = _subcommand(subs, "version", help="ask for the firmware version",
                    description="Send VersionQuery and print the "
                    "Version frame.", epilog=EPILOG, formatter_class=raw)

    add_scope_parser(subs, _subcommand)

    p = _subcommand(subs, "monitor", help="print heartbeats and telemetry",
                    description="Decode and print the node's frames "
                    "(heartbeat State/FaultCode/flags/counters; "
                    "TelemetryA Seq V Vd [m/s], B Seq U [N] AlphaHat, "
                    "C Seq ZHat [m] Eo [m/s]), one line each, with the "
                    "frame's timestamp [s]; Seq gaps are reported as "
                    "'#' lines. --node 63 shows every node.",
                    epilog=EPILOG, formatter_class=raw,
                    node_help="node id 1..62, 63 = all nodes (default 1)")
    p.add_argument("--duration", type=float, default=0.0, metavar="S",
                   help="how long to monitor [s]; 0 = until Ctrl-C "
                        "(default 0)")
    p.add_argument("--no-telemetry", action="store_true",
                   help="print heartbeats only (Seq gaps still reported)")
    return parser


_KWARG = re.compile(r"^[_a-zA-Z][_a-zA-Z0-9]*=")


def _move_bus_kwargs(argv: list[str]) -> list[str]:
    """Move every '--bus-kwargs NAME=VALUE ...' group to the end of argv.

    python-can's option takes one or more values, so before a sub-command
    it would swallow the sub-command's name; at the end it is parsed by the
    sub-command's parser, which has the same bus options.
    """
    rest: list[str] = []
    moved: list[str] = []
    i = 0
    while i < len(argv):
        tok = argv[i]
        if tok == "--":
            rest.extend(argv[i:])
            break
        if tok == "--bus-kwargs":
            moved.append(tok)
            i += 1
            while i < len(argv) and _KWARG.match(argv[i]):
                moved.append(argv[i])
                i += 1
            continue
        rest.append(tok)
        i += 1
    if moved.count("--bus-kwargs") > 1:   # merge into one group
        moved = ["--bus-kwargs"] + [t for t in moved if t != "--bus-kwargs"]
    return rest + moved


def _body(args: argparse.Namespace) -> int:
    link = open_link(args)
    try:
        return COMMAND_FUNCS[args.command](args, link)
    finally:
        link.close()


def run(argv: Sequence[str] | None = None) -> int:
    """The CLI, returning the exit status (for tests)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    return run_main(PROG, build_parser, _body, _move_bus_kwargs(argv))


def main() -> None:
    sys.exit(run())


if __name__ == "__main__":
    main()
