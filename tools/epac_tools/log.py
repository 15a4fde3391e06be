"""epac-log: decode, summarise, plot, compare and convert epac CAN logs.

The reading and decoding (streaming, python-can + cantools) live in
epac_tools.logio, the numbers in epac_tools.logstats, the figures in
epac_tools.logplot; this module only parses options and prints.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
from pathlib import Path
from typing import Optional, Sequence

from . import __version__
from .cli import EXIT_OK, ArgumentParser, BadInput, finite_float, run_main
from .logio import ALL_SUFFIXES, Warnings, convert, read_batches, read_frames
from .logstate import (SAMPLE_COLUMNS, SOURCE_TEXT, STATE_SOURCE_MODES,
                       SampleJoiner)
from .protocol import Decoder, format_id, load_dbc
from .logreport import LogReport
from .logstats import (STUFFING_MODES, Window, compare_figures,
                       read_trace, sil_dir_figures, trace_figures)

DESCRIPTION = """\
Work with CAN logs of the epac drive bus (protocol: firmware/protocol/epac.dbc,
CAN 2.0A, frame id = node_id << 5 | cmd_id, node 1..62, 63 = broadcast).

Log formats, by file name: .log / .log.gz (candump -L text), .asc / .asc.gz
(Vector ASCII), .blf (Vector binary). Logs are read one frame at a time, so
their length does not matter; a progress bar (by bytes) shows on files over
4 MiB when stderr is a terminal (off with --quiet). A corrupt or truncated
line is reported as 'FILE:LINE: ...' on stderr and skipped; the rest of the
file is still read. Standard (11-bit) and extended (29-bit) ids are different
frames: 0x022 is a Heartbeat of node 1, 0x00000022 is an unknown frame.

Units everywhere: time s, velocity m/s, force N, deflection m, alpha
dimensionless, bitrate bit/s.

commands:
  decode   every frame decoded with the DBC into CSV
  report   tracking error, alpha_hat, force, rates, gaps, states, bus load
  plot     PNG figures (cf. the paper's Figs. 4-7)
  compare  the report figures of two runs side by side
  convert  between .log, .asc and .blf
  dbc      a DBC for the whole bus (the protocol for every chosen node)

exit status: 0 done, 2 bad input (missing file, unknown format, bad option).
Run 'epac-log COMMAND --help' for each command's formats.
"""

DECODE_EPILOG = """\
output, -o DIR: one CSV per DBC message, DIR/<Message>.csv, header
  t,channel,node,id,<signals in DBC order>
  t: timestamp in s as in the log; channel as logged; node = id >> 5;
  id: hex, 3 digits for 11-bit ids (0x028), 8 for 29-bit ones; signal values
  in the DBC's physical units (Vd, V, Eo m/s; U N; ZHat m; AlphaHat -;
  State, FaultCode, ParamId as numbers, see the DBC's value tables).
output, --long CSV: one row per signal value, header
  t,channel,id,ext,node,message,signal,value      (ext: 1 = 29-bit id)
Both may be given. With -o, DIR/samples.csv has one row per telemetry
sample (TelemetryA/B/C/D of one node and Seq), header
  t,node,seq,V,Vd,U,AlphaHat,ZHat,Eo,State,state_name,state_source,FaultCode,
  Position,PositionValid,FlagSaturated,FlagModelBad,FlagTravelBrake,
  FlagSetpointLimited
  t: the sample's first frame; Position in m (valid where PositionValid = 1);
  State: the drive's state at the sample, state_source where it comes from:
  TelemetryD (the sample's own, protocol 4), Command frames (the master's
  Command frames between heartbeats: logs without TelemetryD), heartbeat
  (the last heartbeat before the sample), unknown (State -1: before the
  first heartbeat); empty cells: that frame of the sample is not in the log.
Frames the DBC does not know are counted per id (and listed at the end),
error frames counted, frames too short for their message counted as decode
errors. A summary goes to stdout (--json PATH for it as JSON).
"""

REPORT_EPILOG = """\
figures (the JSON keys, SI units; times in s after the time origin):
  tracking.rms_error_m_per_s, .max_error_m_per_s, .samples
      e = V - Vd of TelemetryA, over --t-start <= t <= --t-end, leaving out
      the --exclude intervals and --edge-window s after each step of Vd
      larger than --edge-jump m/s, and only while the drive's state at the
      sample is one of --state (default OperationEnabled: Stopping, a stop
      ramp that no longer tracks v_d, is left out; .stopping_left_out counts
      those samples);
      each sample's state comes from (.state_source, .state_sources per
      source, --state-source): its own TelemetryD State (same Seq; protocol
      4), else the master's Command frames to the node or broadcast between
      the heartbeats (Enable from SwitchOnDisabled enables, Disable and
      EmergencyStop end it at the frame; logs of older firmware and of other
      masters), else the last heartbeat before it ("heartbeat" fallback);
      before the first heartbeat or command it is unknown and never counts;
      .samples_by_state, .samples_in_other_states (left out by --state),
      .stretches[] (start_t_s, end_t_s, name, samples, rms/max error) per
      stretch of a chosen state (from its first sample to the first sample
      in another state); sample_states[] (t_s, state, name, source) at each
      change of the per-sample state
  axis.position_min_m/.position_max_m/.position_final_m (TelemetryD Position,
      where FlagPositionValid), .flags (samples with each TelemetryD flag)
  alpha_hat.min/.max/.final (TelemetryB AlphaHat), force.min/.max/.max_abs_n
      (TelemetryB U, N), observer.zhat_min_m/.zhat_max_m/.eo_rms_m_per_s
      (over every sample, whatever the state)
  nonfinite {"Message.Signal": count}: NaN or infinite values, each warned
      about (FILE:LINE) and left out of the figures above
  telemetry.seq_gaps, .frames_lost, .duplicates (TelemetryA/B/C/D), .gaps[] (message, t_s,
      after_seq, seq, lost) and .per_message: loss is what the Seq counters
      say, modulo 256, and nothing else (time never adds loss);
      .pauses (count, longest_s, positions[]: a frame later than its Seq step
      accounts for by more than one period, with interval_s and pause_s);
      .unresolved (count, positions[] with lost_if_the_time_is_right): steps
      long enough for a whole wrap more, where the counters cannot tell; a
      step the heartbeat Counter shows too short for a wrap counts as
      .resolved_by_heartbeat instead
  heartbeat.count, .max_gap_s, .late (intervals > 1.5 x nominal),
      .late_positions[], .counter_gaps/.counter_lost (Counter modulo 256),
      .flags (heartbeats with each flag set), .invalid (frames on the
      heartbeat id whose State or FaultCode is not in the DBC's tables: not a
      drive's heartbeat, left out)
  states[] (t_s, node, state, name) on each State change, faults[] (t_s,
      node, code, name, state, cleared_t_s) on each nonzero FaultCode
  messages[] per id: count, rate_hz, interval_mean/std/min/max_s,
      jitter_max_s (largest deviation of an interval from the mean)
  unknown_ids[], decode_errors[] (id, ext, count)
  bus.load_percent = 100 * bits / (bitrate * duration), duration = last -
      first timestamp; bits per frame = 47 + 8 n (11-bit) or 67 + 8 n
      (29-bit id) incl. SOF, arbitration, control, CRC, ACK, EOF and 3 IFS
      bits, plus stuff bits: 'count' (default) stuffs each frame's real bits
      SOF..CRC, 'worst' adds floor((L - 1) / 4) for L stuffable bits;
      bus.peak_load_percent over 1 s windows; bus.error_frames
Only one drive node is summarised: --node N, default the lowest node that
sent heartbeats (or telemetry; nodes_seen lists them all).
"""

PLOT_EPILOG = """\
input: a log (.log, .log.gz, .asc, .asc.gz, .blf) or a SIL trace.csv (header
t,vd,vd_dot,v,u,z,zhat,vhat,alpha,ahat,x_m, columns read by name; SI units)
or a SIL output folder.
figures written to DIR: velocity.png (v and v_d, m/s; Figs. 4 and 6),
alpha.png (the estimate alpha_hat, and the plant's alpha from a trace only;
Figs. 5 and 7), tracking_error.png (v - v_d, m/s: in full, and below on its
own axis the settled error, --edge-window s after each step of v_d left
out, so that a square wave's 0.02 m/s shows beside its 20 m/s edges),
force.png (u, N), z.png (the estimate z_hat, and the plant's z from a trace
only, m), position.png (TelemetryD Position, or the plant's x_m of a trace,
m; when there is one). Time axis in s (after the first frame of a log; from
0 for a SIL trace). The drive's states shade every figure (from the log, or
from the bus.log beside a SIL trace; each sample's TelemetryD State where
the log has it, else the heartbeats' with the master's Command frames in
between): OperationEnabled green, SwitchOnDisabled grey, QuickStopActive
orange, Fault red, Stopping blue; unknown before the first heartbeat. The
settled error is shown where the drive is OperationEnabled only.
--t-start/--t-end crop to a window.
"""

COMPARE_EPILOG = """\
RUN: a log, a SIL trace.csv, or a SIL output folder (summary.json and/or
trace.csv; the summary's metrics are taken as they are, with its own window
t >= metrics.t_start_s). Prints every numeric figure both runs have (the
report's keys, SI units) with A, B, B - A and B / A. --json PATH writes
{"a": ..., "b": ..., "rows": [{key, a, b, diff, ratio}]}.
--t-start/--edge-window/--edge-jump apply to logs and bare traces.
"""

DBC_EPILOG = """\
The protocol DBC (firmware/protocol/epac.dbc) holds node 1's ids (1 << 5 |
cmd) and the broadcast Command (0x7E0); node N uses N << 5 | cmd. The DBC
written has each of node 1's messages once per chosen node, named
<Message>_N<node> (Heartbeat_N2 is id 0x042), with the same signals, units,
value tables, float types and cycle times, and CommandBroadcast once.
Frames of nodes not chosen stay unknown to it. Example:
  epac-log dbc --nodes 1,2 -o bus.dbc
  candump vcan0 | python -m cantools decode bus.dbc
"""

CONVERT_EPILOG = """\
formats by suffix: .log, .log.gz (candump -L), .asc (Vector ASCII), .blf
(Vector binary); input may also be .asc.gz. Kept: id, 11/29-bit flag, remote
and error flags, DLC, data, direction, timestamps (candump and ASC store
1 us, BLF 1 ns; the ASC origin is put on the whole second before the first
frame so no sub-millisecond offset is lost). Channel names become numbers in
ASC and BLF (can0 -> 1).
"""


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--dbc", metavar="PATH",
                   help="protocol DBC (default $EPAC_DBC or firmware/protocol/epac.dbc)")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no progress bar, no summary lines on stderr")


def _window_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--t-start", type=finite_float, default=0.0, metavar="S",
                   help="tracking metrics from this time on [s] (default 0)")
    p.add_argument("--t-end", type=finite_float, default=math.inf, metavar="S",
                   help="tracking metrics up to this time [s] (default: the end)")
    p.add_argument("--state", default="OperationEnabled", metavar="NAME[,NAME]|any",
                   help="tracking metrics only while the drive is in one of these "
                        "states (names of the DBC's State table: SwitchOnDisabled, "
                        "OperationEnabled, QuickStopActive, Fault, Stopping), or 'any' "
                        "(every sample, also where the state is unknown); logs only "
                        "(default OperationEnabled: Stopping is a stop ramp that no "
                        "longer tracks v_d)")
    p.add_argument("--state-source", choices=STATE_SOURCE_MODES, default="auto",
                   help="where a sample's state comes from: auto (its TelemetryD, "
                        "else the Command frames between the heartbeats), commands "
                        "(TelemetryD ignored), heartbeat (only the last heartbeat "
                        "before the sample, as epac-log 0.5 did); default auto")
    p.add_argument("--exclude", action="append", default=[], metavar="T0:T1[,T0:T1]",
                   help="leave out the samples with T0 <= t < T1 [s] (repeatable), e.g. "
                        "a disturbance; the SIL's live metrics leave out 0.2 s after "
                        "each stall of its own")
    p.add_argument("--edge-window", type=finite_float, default=0.0, metavar="S",
                   help="leave out this long after a step of Vd [s] (default 0: off)")
    p.add_argument("--edge-jump", type=finite_float, default=2.0, metavar="M/S",
                   help="a Vd change between samples above this is a step [m/s] "
                        "(default 2)")
    p.add_argument("--time-origin", choices=("first", "zero"), default="first",
                   help="times count from the first frame (default) or from "
                        "timestamp 0 (simulation logs)")


def build_parser() -> argparse.ArgumentParser:
    fmt = argparse.RawDescriptionHelpFormatter
    parser = ArgumentParser(prog="epac-log", description=DESCRIPTION,
                                     formatter_class=fmt)
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    p = sub.add_parser("decode", help="decode every frame into CSV",
                       description="Decode every frame of LOG with the DBC.",
                       epilog=DECODE_EPILOG, formatter_class=fmt)
    p.add_argument("log", metavar="LOG|DIR", help=f"log file ({', '.join(ALL_SUFFIXES)}) "
                   "or a SIL output folder (its bus.log)")
    p.add_argument("-o", "--out", metavar="DIR", help="one CSV per message into DIR")
    p.add_argument("--long", metavar="CSV", help="one long table (a row per signal value)")
    p.add_argument("--json", metavar="PATH", help="decode summary as JSON ('-': stdout)")
    _common(p)

    p = sub.add_parser("report", help="summary figures of a log",
                       description="Summarise LOG: tracking, estimates, timing, "
                                   "gaps, states, faults, bus load.",
                       epilog=REPORT_EPILOG, formatter_class=fmt)
    p.add_argument("log", metavar="LOG|DIR", help=f"log file ({', '.join(ALL_SUFFIXES)}) "
                   "or a SIL output folder (its bus.log)")
    p.add_argument("--json", metavar="PATH", help="write the report as JSON ('-': stdout)")
    p.add_argument("--bitrate", type=finite_float, default=1_000_000.0, metavar="BIT/S",
                   help="nominal bitrate for the bus load [bit/s] (default 1000000)")
    p.add_argument("--stuffing", choices=STUFFING_MODES, default="count",
                   help="stuff bits: count them per frame (default), worst case, none")
    p.add_argument("--node", type=int, metavar="N", help="drive node to summarise (1..62)")
    p.add_argument("--heartbeat-period", type=finite_float, metavar="S",
                   help="nominal heartbeat period [s] (default from the DBC, 0.1)")
    p.add_argument("--telemetry-period", type=finite_float, metavar="S",
                   help="the drive's telemetry period [s], if known, for pauses and "
                        "wraps (default: the median interval measured in the log; "
                        "loss is counted by the Seq counters either way)")
    _window_options(p)
    _common(p)

    p = sub.add_parser("plot", help="PNG figures of a log or a SIL trace",
                       description="Plot a run as PNG figures.",
                       epilog=PLOT_EPILOG, formatter_class=fmt)
    p.add_argument("run", metavar="LOG|TRACE.csv", help="log, SIL trace.csv or SIL folder")
    p.add_argument("-o", "--out", metavar="DIR", required=True, help="folder for the PNGs")
    p.add_argument("--node", type=int, metavar="N", help="drive node (default: first seen)")
    p.add_argument("--t-start", type=finite_float, metavar="S",
                   help="plot from this time on [s] (default: the start)")
    p.add_argument("--t-end", type=finite_float, metavar="S",
                   help="plot up to this time [s] (default: the end)")
    p.add_argument("--edge-window", type=finite_float, default=0.2, metavar="S",
                   help="the settled error leaves this long out after each step of "
                        "v_d [s] (default 0.2)")
    p.add_argument("--edge-jump", type=finite_float, default=2.0, metavar="M/S",
                   help="a v_d change between samples above this is a step [m/s] "
                        "(default 2)")
    p.add_argument("--time-origin", choices=("first", "zero"), default=None,
                   help="log times from the first frame or from 0 (default: first for "
                        "a log, zero for the bus.log of a SIL folder)")
    _common(p)

    p = sub.add_parser("compare", help="two runs side by side",
                       description="Compare the report figures of two runs.",
                       epilog=COMPARE_EPILOG, formatter_class=fmt)
    p.add_argument("run_a", metavar="RUN_A")
    p.add_argument("run_b", metavar="RUN_B")
    p.add_argument("--json", metavar="PATH", help="write the comparison as JSON ('-': stdout)")
    p.add_argument("--node", type=int, metavar="N", help="drive node in logs")
    p.add_argument("--bitrate", type=finite_float, default=1_000_000.0, metavar="BIT/S",
                   help="bitrate for the bus load of logs [bit/s]")
    _window_options(p)
    _common(p)

    p = sub.add_parser("dbc", help="a DBC for the whole bus (every chosen node)",
                       description="Write a DBC with the protocol's messages for each "
                                   "chosen drive node, so that tools reading a DBC "
                                   "literally (cantools decode, bus monitors) decode "
                                   "every node.",
                       epilog=DBC_EPILOG, formatter_class=fmt)
    p.add_argument("--nodes", required=True, metavar="LIST",
                   help="node ids: 1,2 or 1-4,7 or all (1..62)")
    p.add_argument("-o", "--out", required=True, metavar="PATH",
                   help="the DBC to write ('-': stdout)")
    _common(p)

    p = sub.add_parser("convert", help="between .log, .asc and .blf",
                       description="Convert a log between formats (python-can).",
                       epilog=CONVERT_EPILOG, formatter_class=fmt)
    p.add_argument("src", metavar="IN")
    p.add_argument("dst", metavar="OUT")
    _common(p)
    return parser


# --------------------------------------------------------------------------
# decode

def _fmt_value(v) -> str:
    if isinstance(v, float):
        return f"{v:.9g}"
    return str(v)


class _CsvSet:
    """Lazily opened per-message CSV files."""

    def __init__(self, out_dir: Path):
        self.dir = out_dir
        self.files: dict = {}

    def write(self, msg, dbc_msg, node, signals) -> None:
        entry = self.files.get(dbc_msg.name)
        if entry is None:
            f = open(self.dir / f"{dbc_msg.name}.csv", "w", newline="")
            w = csv.writer(f)
            names = [s.name for s in dbc_msg.signals]
            w.writerow(["t", "channel", "node", "id"] + names)
            entry = self.files[dbc_msg.name] = (f, w, names)
        _, w, names = entry
        w.writerow([f"{msg.timestamp:.6f}", msg.channel if msg.channel is not None else "",
                    node if node is not None else "",
                    format_id(msg.arbitration_id, msg.is_extended_id)]
                   + [_fmt_value(signals.get(n, "")) for n in names])

    def close(self) -> None:
        for f, _, _ in self.files.values():
            f.close()


def decode_log(path, db, out_dir: Optional[Path] = None, long_csv: Optional[Path] = None,
               warn=None, progress=None) -> dict:
    """Decode every frame of a log into CSV; returns the counts (streaming)."""
    dec = Decoder(db)
    warn = warn if warn is not None else Warnings()
    csvs = None
    long_f = long_w = None
    if out_dir is not None:
        try:
            Path(out_dir).mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise BadInput(f"{out_dir}: cannot create folder ({exc})") from None
        csvs = _CsvSet(Path(out_dir))
    counts: dict = {}
    unknown: dict = {}
    bad: dict = {}
    frames = errors = 0
    samples_f = None
    samples = [0]
    state_choices = {int(k): str(v) for k, v in (
        db.get_message_by_name("Heartbeat").get_signal_by_name("State").choices or {}).items()}

    samples_w = None

    def emit(row):
        samples[0] += 1
        if samples_w is not None:
            samples_w.writerow([_sample_cell(k, row[k]) for k in SAMPLE_COLUMNS])
    joiner = SampleJoiner(state_choices, emit)
    start = time.perf_counter()
    try:
        if out_dir is not None:
            samples_f = open(Path(out_dir) / "samples.csv", "w", newline="")
            samples_w = csv.writer(samples_f)
            samples_w.writerow(SAMPLE_COLUMNS)
        frames_iter = read_frames(path, warn=warn, progress=progress)
        if long_csv is not None:
            try:
                long_f = open(long_csv, "w", newline="")
            except OSError as exc:
                raise BadInput(f"{long_csv}: cannot write ({exc})") from None
            long_w = csv.writer(long_f)
            long_w.writerow(["t", "channel", "id", "ext", "node", "message", "signal", "value"])
        for msg, where in frames_iter:
            frames += 1
            if msg.is_error_frame:
                errors += 1
                continue
            key = (msg.is_extended_id, msg.arbitration_id)
            dbc_msg, node, signals, problem = dec.decode(msg)
            if dbc_msg is None:
                unknown[key] = unknown.get(key, 0) + 1
                continue
            if msg.is_remote_frame:
                counts[dbc_msg.name] = counts.get(dbc_msg.name, 0) + 1
                continue
            if signals is None:
                bad[key] = bad.get(key, 0) + 1
                if bad[key] <= 3:
                    warn(path, where,
                         f"{dbc_msg.name} {format_id(msg.arbitration_id, msg.is_extended_id)}: cannot decode "
                         f"{len(msg.data)} bytes ({problem})")
                continue
            counts[dbc_msg.name] = counts.get(dbc_msg.name, 0) + 1
            if not msg.is_extended_id:
                joiner.frame(float(msg.timestamp), dbc_msg.name, node, signals)
            if csvs is not None:
                csvs.write(msg, dbc_msg, node, signals)
            if long_w is not None:
                t = f"{msg.timestamp:.6f}"
                ch = msg.channel if msg.channel is not None else ""
                ident = format_id(msg.arbitration_id, msg.is_extended_id)
                ext = int(msg.is_extended_id)
                nd = node if node is not None else ""
                for name, value in signals.items():
                    long_w.writerow([t, ch, ident, ext, nd, dbc_msg.name, name,
                                     _fmt_value(value)])
        joiner.flush()
    finally:
        if csvs is not None:
            csvs.close()
        if long_f is not None:
            long_f.close()
        if samples_f is not None:
            samples_f.close()
    elapsed = time.perf_counter() - start
    return {
        "source": str(path),
        "frames": frames,
        "decoded": dict(sorted(counts.items())),
        "unknown_ids": [{"id": format_id(i, e), "ext": e, "count": c}
                        for (e, i), c in sorted(unknown.items())],
        "decode_errors": [{"id": format_id(i, e), "ext": e, "count": c}
                          for (e, i), c in sorted(bad.items())],
        "error_frames": errors,
        "samples": samples[0],
        "samples_state_source": {k: n for k, n in joiner.counts.items() if n},
        "warnings": getattr(warn, "count", None),
        "seconds": elapsed,
        "frames_per_s": frames / elapsed if elapsed > 0 else None,
    }


def _sample_cell(key: str, value) -> str:
    if key == "t" and isinstance(value, float):
        return f"{value:.6f}"
    return _fmt_value(value)


def _print_decode(s: dict, out) -> None:
    print(f"{s['source']}: {s['frames']} frames, {s['error_frames']} error frames, "
          f"{s['warnings'] or 0} warnings", file=out)
    for name, n in s["decoded"].items():
        print(f"  {name:<16} {n:>10}", file=out)
    if s.get("samples"):
        print(f"  {'samples':<16} {s['samples']:>10}  (state from "
              + ", ".join(f"{k} {n}" for k, n in s["samples_state_source"].items()) + ")",
              file=out)
    for u in s["unknown_ids"]:
        print(f"  unknown {u['id']}{' (ext)' if u['ext'] else ''} {u['count']:>10}", file=out)
    for u in s["decode_errors"]:
        print(f"  undecodable {u['id']} {u['count']:>10}", file=out)


# --------------------------------------------------------------------------
# report

def report_log(path, db, window: Window = Window(), bitrate: float = 1e6,
               stuffing: str = "count", node: Optional[int] = None,
               origin: str = "first", heartbeat_period_s=None, telemetry_period_s=None,
               warn=None, progress=None) -> dict:
    """The report (a dict, see REPORT_EPILOG) of one log, streaming."""
    warn = warn if warn is not None else Warnings()
    rep = LogReport(db, window=window, bitrate=bitrate, stuffing=stuffing, node=node,
                    origin=origin, heartbeat_period_s=heartbeat_period_s,
                    telemetry_period_s=telemetry_period_s, warn=warn, source=str(path))
    for batch in read_batches(path, warn=warn, progress=progress):
        rep.add_batch(batch)
    out = rep.result(str(path))
    out["warnings"] = getattr(warn, "count", None)
    return out


def require_drive(r: dict) -> None:
    """BadInput unless the report is of an epac drive: a log without the
    node's frames, or whose heartbeat ids carry another device's traffic
    (State or FaultCode outside the DBC's tables in most of them), gets no
    figures (they would be another device's bytes read as an epac drive's)."""
    src = r.get("source", "the log")
    node = r.get("node")
    hb = r.get("heartbeat") or {}
    valid, invalid = hb.get("count", 0) or 0, hb.get("invalid", 0) or 0
    ids = ", ".join(f"{m['id']}" for m in (r.get("messages") or [])[:8])
    if node is None:
        raise BadInput(f"{src}: no frames of an epac drive in {r.get('frames', 0)} frames "
                       f"(ids seen: {ids or 'none'}): not a log of this protocol "
                       "(firmware/protocol/epac.dbc)")
    if valid == 0 or invalid > valid:
        raise BadInput(f"{src}: node {node} sent {valid} drive heartbeat(s) and {invalid} "
                       "frame(s) on its heartbeat id that no epac drive sends (a State or "
                       "FaultCode outside the DBC's tables): another device's traffic on "
                       "these ids, not an epac drive's log; no figures given")


def sil_bus_log(path: Path) -> Path:
    """The bus.log of a SIL output folder (epac-sil --out DIR), or BadInput
    saying what the folder holds."""
    log = path / "bus.log"
    if log.is_file():
        return log
    has = ", ".join(sorted(p.name for p in path.iterdir())[:6]) or "nothing"
    raise BadInput(f"{path}: a folder without bus.log (it holds {has}): a SIL run with "
                   "--bus none logs no frames; epac-log plot DIR and compare DIR read "
                   "its trace.csv and summary.json")


def window_from_args(args, db) -> Window:
    """The tracking window of --t-start, --t-end, --edge-window, --edge-jump
    and --state (names of the DBC's State table, or 'any')."""
    if not args.t_end >= args.t_start:
        raise BadInput(f"--t-end ({args.t_end:g} s) must not be before --t-start "
                       f"({args.t_start:g} s)")
    table = {str(v): int(k) for k, v in
             (db.get_message_by_name("Heartbeat").get_signal_by_name("State").choices
              or {}).items()}
    text = args.state.strip()
    if text.lower() == "any":
        states = None
    else:
        states = []
        for name in (x.strip() for x in text.split(",")):
            if name not in table:
                raise BadInput(f"--state: unknown state {name!r} (known: "
                               + ", ".join(table) + ", or any)")
            states.append(table[name])
        states = tuple(states)
    return Window(args.t_start, args.edge_window, args.edge_jump, args.t_end, states,
                  exclude=parse_exclude(getattr(args, "exclude", None) or []),
                  state_source=getattr(args, "state_source", "auto"))


def parse_exclude(texts) -> tuple:
    """--exclude T0:T1[,T0:T1] (repeatable) -> ((T0, T1), ...), T0 < T1."""
    out = []
    for text in texts:
        for part in (p.strip() for p in str(text).split(",")):
            if not part:
                continue
            try:
                a, b = (float(x) for x in part.split(":"))
            except ValueError:
                raise BadInput(f"--exclude: {part!r} is not T0:T1 (seconds)") from None
            if not (math.isfinite(a) and math.isfinite(b) and a < b):
                raise BadInput(f"--exclude: {part!r}: T0 < T1, both finite")
            out.append((a, b))
    return tuple(out)


def _g(x, spec=".6g", none="-") -> str:
    if x is None:
        return none
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    return format(x, spec)


def print_report(r: dict, out=None) -> None:
    out = out if out is not None else sys.stdout
    tr, a, f, ob = r["tracking"], r["alpha_hat"], r["force"], r["observer"]
    tm, hb, bus = r["telemetry"], r["heartbeat"], r["bus"]
    print(f"{r['source']}: node {r['node']} (nodes seen {r['nodes_seen']}), "
          f"{r['frames']} frames, {r.get('warnings') or 0} warnings", file=out)
    where = f"t >= {tr['t_start_s']:g} s" + (
        f", t <= {tr['t_end_s']:g} s" if tr.get("t_end_s") is not None else "")
    if tr.get("exclude"):
        where += ", not in " + " ".join(f"[{a:g}, {b:g})" for a, b in tr["exclude"])
    states = tr.get("states")
    print("tracking (TelemetryA, e = V - Vd, "
          + ("every sample" if states is None else "while " + " or ".join(states))
          + "):", file=out)
    label = tr.get("state_source")
    if label is not None:
        counts = tr.get("state_sources") or {}
        if label in SOURCE_TEXT:
            text = SOURCE_TEXT[label]
        else:
            text = ", ".join(f"{k} {n} samples" for k, n in counts.items()) + \
                " (a sample whose TelemetryD is not in the log takes the Command frames' " \
                "and heartbeats' state)"
        print(f"  state per sample from {text}"
              + {"commands": " (--state-source commands: TelemetryD ignored)",
               "heartbeat": " (--state-source heartbeat: TelemetryD and Command frames "
                            "ignored)"}.get(tr.get("state_source_mode"), ""), file=out)
    if states is not None and "Stopping" not in states:
        print(f"  Stopping (a stop ramp that no longer tracks v_d) is left out: "
              f"{tr.get('stopping_left_out', 0)} samples", file=out)
    print(f"  RMS |e|        {_g(tr['rms_error_m_per_s'])} m/s   "
          f"({tr['samples']} samples, {where}"
          + (f"; {tr['samples_in_other_states']} in other states left out"
             if tr.get("samples_in_other_states") else "") + ")", file=out)
    print(f"  max |e|        {_g(tr['max_error_m_per_s'])} m/s   at t = "
          f"{_g(tr['max_error_t_s'], '.4f')} s", file=out)
    for k, st in enumerate(tr.get("stretches") or []):
        if k == 10:
            print(f"  ... {len(tr['stretches']) - 10} more stretches (see --json)", file=out)
            break
        end = "end of log" if st["end_t_s"] is None else f"{st['end_t_s']:.4f} s"
        print(f"  {st['name']} {st['start_t_s']:.4f} s .. {end}: RMS "
              f"{_g(st['rms_error_m_per_s'])} m/s, max {_g(st['max_error_m_per_s'])} m/s "
              f"({st['samples']} samples)", file=out)
    changes = r.get("sample_states") or []
    if changes:
        shown = ", ".join(f"{c['t_s']:.4f} s {c['name']}" for c in changes[:10])
        more = r.get("sample_state_changes", len(changes)) - min(10, len(changes))
        print(f"  state per sample: {shown}" + (f", ... {more} more (see --json)"
                                                if more > 0 else ""), file=out)
    print(f"  alpha_hat      min {_g(a['min'], '.4f')}  max {_g(a['max'], '.4f')}  "
          f"final {_g(a.get('final'), '.4f')}", file=out)
    print(f"  force u        min {_g(f['min'], '.2f')} N  max {_g(f['max'], '.2f')} N", file=out)
    print(f"  z_hat          min {_g(ob['zhat_min_m'])} m  max {_g(ob['zhat_max_m'])} m;"
          f"  RMS e_o {_g(ob['eo_rms_m_per_s'])} m/s", file=out)
    ax = r.get("axis") or {}
    if ax.get("samples"):
        if ax.get("position_samples"):
            print(f"  position       min {_g(ax['position_min_m'], '.6g')} m  max "
                  f"{_g(ax['position_max_m'], '.6g')} m  final "
                  f"{_g(ax['position_final_m'], '.6g')} m  ({ax['position_samples']} "
                  "samples with a position)", file=out)
        else:
            print(f"  position       none (TelemetryD without a valid position, "
                  f"{ax['samples']} samples)", file=out)
        flags = ", ".join(f"{k[4:]} {n}" for k, n in (ax.get("flags") or {}).items())
        print(f"  axis flags     samples with {flags}", file=out)
    elif ax:
        print("  axis           no TelemetryD (a drive of protocol 3 or older): no "
              "position, states from the Command frames and heartbeats", file=out)
    if r.get("nonfinite"):
        print("  non-finite samples left out of the metrics: "
              + ", ".join(f"{k} {n}" for k, n in r["nonfinite"].items()), file=out)
    print(f"telemetry: {tm['frames']} frames, {tm['seq_gaps']} Seq gaps, "
          f"{tm['frames_lost']} frames lost (by the Seq counters), "
          f"{tm['duplicates']} duplicates", file=out)
    for g in tm["gaps"][:10]:
        print(f"  gap {g['message']:<10} t = {g['t_s']:.4f} s  Seq {g['after_seq']} -> "
              f"{g['seq']}  ({g['lost']} lost)", file=out)
    if len(tm["gaps"]) > 10:
        print(f"  ... {len(tm['gaps']) - 10} more gaps (see --json)", file=out)
    pa = tm["pauses"]
    if pa["count"]:
        print(f"  pauses: {pa['count']} (a frame later than its Seq step accounts for, "
              f"by more than a period; not loss), longest {_g(pa['longest_s'], '.4f')} s",
              file=out)
        for p in pa["positions"][:10]:
            print(f"  pause {p['message']:<10} t = {p['t_s']:.4f} s  Seq {p['after_seq']} -> "
                  f"{p['seq']}  {p['interval_s']:.4f} s ({p['pause_s']:.4f} s more than "
                  f"the Seq step)", file=out)
    un = tm["unresolved"]
    if un["count"]:
        print(f"  WARNING: {un['count']} Seq steps took longer than a full wrap of 256 "
              "samples: there the counters cannot tell whether whole wraps were lost "
              "(the loss above counts none)", file=out)
        for p in un["positions"][:10]:
            print(f"  unresolved {p['message']:<10} t = {p['t_s']:.4f} s  Seq "
                  f"{p['after_seq']} -> {p['seq']} after {p['interval_s']:.4f} s: "
                  f"{p['lost']} lost, or {p['lost_if_the_time_is_right']} if the "
                  "timestamps are right", file=out)
    if un.get("resolved_by_heartbeat"):
        print(f"  {un['resolved_by_heartbeat']} Seq steps longer than a wrap hold no wrap "
              "by the heartbeat Counter (the drive's time was too short for one)", file=out)
    print(f"heartbeat: {hb['count']} frames, max gap {_g(hb['max_gap_s'], '.4f')} s, "
          f"{hb['late']} intervals > 1.5 x {hb['nominal_period_s']:g} s, "
          f"Counter: {hb['counter_lost']} lost", file=out)
    if hb.get("invalid"):
        print(f"  {hb['invalid']} frames on the heartbeat id with a State or FaultCode "
              "outside the DBC's tables: not a drive's heartbeat, left out", file=out)
    for s in r["states"]:
        print(f"  t = {s['t_s']:10.4f} s  node {s['node']}  state {s['state']} {s['name']}",
              file=out)
    for x in r["faults"]:
        cleared = f", cleared at {x['cleared_t_s']:.4f} s" if "cleared_t_s" in x else ""
        print(f"  t = {x['t_s']:10.4f} s  node {x['node']}  FAULT {x['code']} "
              f"{x['name']}{cleared}", file=out)
    print(f"{'id':<11} {'message':<16} {'node':>4} {'count':>9} {'rate Hz':>9} "
          f"{'mean ms':>9} {'std ms':>8} {'max ms':>8} {'jit ms':>8}", file=out)
    for m in r["messages"]:
        ms = (lambda x: _g(x * 1e3 if x is not None else None, '.3f'))
        print(f"{m['id']:<11} {(m['name'] or '?'):<16} {_g(m['node'], 'd'):>4} "
              f"{m['count']:>9} {_g(m['rate_hz'], '.2f'):>9} {ms(m['interval_mean_s']):>9} "
              f"{ms(m['interval_std_s']):>8} {ms(m['interval_max_s']):>8} "
              f"{ms(m['jitter_max_s']):>8}", file=out)
    for u in r["unknown_ids"]:
        print(f"unknown id {u['id']}{' (29-bit)' if u['ext'] else ''}: {u['count']} frames",
              file=out)
    for u in r["decode_errors"]:
        print(f"undecodable {u['id']}: {u['count']} frames", file=out)
    print(f"bus: load {_g(bus['load_percent'], '.3f')} % (peak {_g(bus['peak_load_percent'], '.3f')}"
          f" % over {bus['peak_window_s']:g} s) at {bus['bitrate_bit_per_s']:g} bit/s, "
          f"{bus['bits']} bits incl. {bus['stuff_bits']} stuff bits ({bus['stuffing']}) "
          f"in {bus['duration_s']:.4f} s; {bus['error_frames']} error frames", file=out)


def _write_json(obj, dest: str) -> None:
    text = json.dumps(obj, indent=2, allow_nan=False, default=str)
    if dest == "-":
        print(text)
        return
    try:
        Path(dest).write_text(text + "\n")
    except OSError as exc:
        raise BadInput(f"{dest}: cannot write ({exc})") from None


def _clean(obj):
    """NaN/inf -> None so the JSON stays valid."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_clean(v) for v in obj]
    return obj


# --------------------------------------------------------------------------
# runs for plot and compare

def _is_trace(path: Path) -> bool:
    return path.suffix.lower() == ".csv"


def run_figures(path: Path, db, args, warn, progress=None) -> dict:
    """Report figures of a log, a trace.csv or a SIL folder."""
    window = window_from_args(args, db)
    if path.is_dir():
        return sil_dir_figures(path)
    if _is_trace(path):
        out = trace_figures(read_trace(path), window)
        out["source"] = str(path)
        return out
    rep = report_log(path, db, window=window, bitrate=args.bitrate, node=args.node,
                     origin=args.time_origin, warn=warn, progress=progress)
    require_drive(rep)
    rep["message_rates_hz"] = {f"{m['name'] or m['id']}@{m['node']}": m["rate_hz"]
                               for m in rep["messages"] if m["rate_hz"] is not None}
    return rep


# --------------------------------------------------------------------------
# main

def main(argv: Optional[Sequence[str]] = None) -> int:
    """The CLI, returning the exit status (the console script exits with it)."""
    return run_main("epac-log", build_parser, _body, argv)


def _body(args) -> int:
    warn = Warnings()
    progress = False if args.quiet else None
    try:
        return _dispatch(args, warn, progress)
    finally:
        warn.summary()


def _dispatch(args, warn, progress) -> int:
    cmd = args.command
    if cmd == "convert":
        n = convert(args.src, args.dst, warn=warn, progress=progress)
        if not args.quiet:
            print(f"epac-log: {n} frames {args.src} -> {args.dst}", file=sys.stderr)
        return EXIT_OK
    db = load_dbc(args.dbc)
    if cmd == "dbc":
        from .busdbc import bus_dbc_text, parse_nodes
        nodes = parse_nodes(args.nodes)
        text = bus_dbc_text(db, nodes)
        if args.out == "-":
            sys.stdout.write(text)
        else:
            try:
                Path(args.out).write_text(text, encoding="ascii")
            except OSError as exc:
                raise BadInput(f"{args.out}: cannot write ({exc})") from None
            if not args.quiet:
                print(f"epac-log: {args.out}: DBC for nodes "
                      f"{args.nodes} ({len(nodes)} nodes)", file=sys.stderr)
        return EXIT_OK
    if cmd == "decode":
        if args.out is None and args.long is None and args.json is None:
            raise BadInput("decode: give -o DIR, --long CSV and/or --json PATH")
        path = Path(args.log)
        if path.is_dir():                  # a SIL output folder: its bus.log
            path = sil_bus_log(path)
        s = decode_log(path, db, Path(args.out) if args.out else None,
                       Path(args.long) if args.long else None, warn, progress)
        if not s["decoded"]:
            raise BadInput(f"{path}: no frame of the protocol (firmware/protocol/epac.dbc) "
                           f"in {s['frames']} frames: not a log of an epac drive")
        if args.json:
            _write_json(_clean(s), args.json)
        if args.json != "-":
            _print_decode(s, sys.stdout)
        if not args.quiet and s["frames_per_s"]:
            print(f"epac-log: {s['frames']} frames in {s['seconds']:.2f} s "
                  f"({s['frames_per_s']:.0f} frames/s)", file=sys.stderr)
        return EXIT_OK
    if cmd == "report":
        if args.bitrate <= 0:
            raise BadInput("--bitrate must be > 0 bit/s")
        if args.node is not None and not 1 <= args.node <= 62:
            raise BadInput("--node must be 1..62")
        for name in ("heartbeat_period", "telemetry_period"):
            v = getattr(args, name)
            if v is not None and v <= 0:
                raise BadInput(f"--{name.replace('_', '-')} must be > 0 s")
        path = Path(args.log)
        if path.is_dir():                  # a SIL output folder: its bus.log
            path = sil_bus_log(path)
        r = report_log(path, db, window_from_args(args, db),
                       args.bitrate, args.stuffing, args.node, args.time_origin,
                       args.heartbeat_period, args.telemetry_period, warn, progress)
        require_drive(r)
        r = _clean(r)
        if args.json:
            _write_json(r, args.json)
        if args.json != "-":
            print_report(r)
        return EXIT_OK
    if cmd == "plot":
        from .logplot import plot_series, series_from_log, series_from_trace
        path = Path(args.run)
        if path.is_dir():
            path = path / "trace.csv"
        if _is_trace(path):
            states = []
            bus_log = path.parent / "bus.log"           # a SIL run's, same time base
            if bus_log.is_file():
                states = series_from_log(bus_log, db, node=args.node, warn=warn,
                                         progress=progress,
                                         origin=args.time_origin or "zero")["states"]
            s = series_from_trace(read_trace(path), states)
        else:
            s = series_from_log(path, db, node=args.node, warn=warn, progress=progress,
                                origin=args.time_origin or "first")
        for p in plot_series(s, Path(args.out), title=path.name, t_start=args.t_start,
                             t_end=args.t_end, edge_window_s=args.edge_window,
                             edge_jump_m_per_s=args.edge_jump):
            print(p)
        return EXIT_OK
    if cmd == "compare":
        a = run_figures(Path(args.run_a), db, args, warn, progress)
        b = run_figures(Path(args.run_b), db, args, warn, progress)
        rows = compare_figures(a, b)
        if args.json:
            _write_json(_clean({"a": a, "b": b, "rows": rows}), args.json)
        if args.json != "-":
            print(f"A = {a.get('source')}\nB = {b.get('source')}")
            print(f"{'figure':<40} {'A':>14} {'B':>14} {'B - A':>14} {'B / A':>10}")
            for row in rows:
                print(f"{row['key']:<40} {_g(row['a']):>14} {_g(row['b']):>14} "
                      f"{_g(row['diff']):>14} {_g(row['ratio'], '.4g'):>10}")
        return EXIT_OK
    raise BadInput(f"unknown command {cmd!r}")


if __name__ == "__main__":
    sys.exit(main())
