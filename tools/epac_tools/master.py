"""epac-master: the CAN bus master for epac drives.

Streams a desired-velocity scenario to a drive as SetVelocity frames, reads
its heartbeat and telemetry, commands its state machine and reads/writes its
parameters. All bus and log I/O is python-can (``can.Bus`` chosen with
python-can's own -i/-c/-b/--bus-kwargs options and config files, a
``can.Notifier`` for reception, ``can.Logger`` for the log); the protocol
(ids, signals, value tables) comes from the DBC through epac_tools.protocol.

Threads: a Notifier thread receives, logs and decodes every frame and keeps
the statistics; the main thread sends on absolute deadlines and never waits
for reception except where a command needs its heartbeat confirmation.
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import dataclasses
import json
import math
import queue
import re
import signal
import sys
import threading
import time
from typing import Any, Callable, Sequence

import can
import can.cli

from . import __version__
from .cli import EXIT_BAD_INPUT, EXIT_CHECK_FAILED, EXIT_OK, BadInput
from .model import SPEC_BY_NAME, format_value
from .protocol import (BROADCAST_NODE, TELEMETRY_NAMES, Decoded, Protocol,
                       ProtocolError, ScenarioError, SeqTracker,
                       parse_scenario)

PROG = "epac-master"

EXIT_BUS = 3          # the bus cannot be opened or fails
EXIT_SILENT = 4       # no heartbeat (or no answer) from the node in time
EXIT_DRIVE = 5        # drive in Fault/QuickStop, or refusing a state change
EXIT_PARAM = 6        # a ParamResponse with a status other than Ok

STATE_DISABLED = 0    # SwitchOnDisabled
STATE_ENABLED = 1     # OperationEnabled
STATE_QUICKSTOP = 2   # QuickStopActive (e-stop latched)
STATE_FAULT = 3       # Fault

#: Units of the drive-only parameters (the model's come from model.py).
EXTRA_UNITS = {"alpha_hat0": "1", "dt": "s", "force_max": "N", "mode": "",
               "watchdog_ms": "ms", "telemetry_hz": "Hz",
               "heartbeat_ms": "ms"}

FLAG_SIGNALS = ("FlagRxRejected", "FlagTxOverflow", "FlagSaturated",
                "FlagAdaptFrozen", "FlagWatchdogOn", "FlagParamRefused",
                "FlagPortAlarm", "FlagParamStoreBad")


class Failure(Exception):
    """An error that ends the command with ``code`` and ``message``."""

    def __init__(self, code: int, message: str):
        super().__init__(message)
        self.code = code
        self.message = message


def param_unit(name: str) -> str:
    if name in SPEC_BY_NAME:
        unit = SPEC_BY_NAME[name].unit
        return "" if unit == "1" else unit
    unit = EXTRA_UNITS.get(name, "")
    return "" if unit == "1" else unit


# ---------------------------------------------------------------------------
# The bus link: sending, logging, reception and waiting

class _Receiver(can.Listener):
    """Notifier callback: log, count and decode every received frame."""

    def __init__(self, link: "Link"):
        self.link = link

    def on_message_received(self, msg: can.Message) -> None:
        self.link._received(msg)

    def on_error(self, exc: Exception) -> None:
        self.link._bus_failed(exc)


class Link:
    """A bus, its log, and what has been received on it.

    ``send`` transmits and logs one frame; received frames are logged,
    counted per message name, decoded and passed to the ``handlers`` (in
    the Notifier thread). Heartbeats, ParamResponses and Versions are also
    kept for ``wait_for``.
    """

    def __init__(self, bus: can.BusABC, proto: Protocol, where: str,
                 channel: Any = None, log_path: str | None = None):
        self.bus = bus
        self.proto = proto
        self.where = where                    # "socketcand/can0", for messages
        self.channel = channel
        self.handlers: list[Callable[[Decoded], None]] = []
        self.tx_counts: collections.Counter = collections.Counter()
        self.rx_counts: collections.Counter = collections.Counter()
        self.undecodable = 0
        self.bus_error: Exception | None = None
        self._log_lock = threading.Lock()
        self._cond = threading.Condition()
        self._serial = 0
        self._recent: collections.deque = collections.deque(maxlen=4096)
        self.last_heartbeat: dict[int, Decoded] = {}
        self.writer = None
        self.log_path = log_path
        if log_path:
            try:
                self.writer = can.Logger(log_path)
            except (OSError, ValueError) as exc:
                raise Failure(EXIT_BAD_INPUT,
                              f"cannot write log {log_path}: {exc}") from None
        self.count_node: int | None = None   # None: count every node by name
        self._stopped = False
        self._receiver = _Receiver(self)
        self.notifier: can.Notifier | None = None

    def start(self) -> None:
        """Start reception (once). Called by send and wait_for, so handlers
        added before the first of those see every frame: the bus queues
        what arrives before."""
        if self.notifier is None and not self._stopped:
            self.notifier = can.Notifier(self.bus, [self._receiver],
                                         timeout=0.05)

    # -- reception (Notifier thread) -------------------------------------
    def _received(self, msg: can.Message) -> None:
        # Everything the Notifier hands us came from the bus: the bus is never
        # opened with receive_own_messages, so our own frames do not come
        # back (they are logged at send).  python-can's socketcan marks every
        # frame created on this host is_rx = False (MSG_DONTROUTE), which on
        # a vcan includes the drive's: do not trust the flag, set it.
        msg.is_rx = True
        self._log(msg)
        try:
            dec = self.proto.decode(msg)
        except ProtocolError:
            self.undecodable += 1
            self.rx_counts["undecodable"] += 1
            return
        if dec is None:
            self.rx_counts["other ids"] += 1
            return
        if self.count_node in (None, BROADCAST_NODE) or \
                dec.node == self.count_node:
            self.rx_counts[dec.name] += 1
        else:
            self.rx_counts["other nodes"] += 1
        for handler in self.handlers:
            handler(dec)
        if dec.name not in TELEMETRY_NAMES:
            with self._cond:
                self._serial += 1
                self._recent.append((self._serial, dec))
                if dec.name == "Heartbeat":
                    self.last_heartbeat[dec.node] = dec
                self._cond.notify_all()

    def _bus_failed(self, exc: Exception) -> None:
        with self._cond:
            self.bus_error = exc
            self._cond.notify_all()

    def _log(self, msg: can.Message) -> None:
        if self.writer is not None:
            with self._log_lock:
                self.writer.on_message_received(msg)

    # -- sending (main thread) -------------------------------------------
    def send(self, name: str, node: int,
             signals: dict[str, Any] | None = None) -> can.Message:
        """Encode, send and log one frame. Raises Failure(EXIT_BUS)."""
        msg = self.proto.encode(name, node, signals)
        self.send_message(msg, name)
        return msg

    def send_message(self, msg: can.Message, name: str) -> None:
        self.start()
        self.check_bus()
        try:
            self.bus.send(msg, timeout=0.2)
        except can.CanError as exc:
            raise Failure(EXIT_BUS, f"cannot send {name} on {self.where}: "
                                    f"{exc}") from None
        msg.timestamp = time.time()
        msg.is_rx = False
        if msg.channel is None and self.channel is not None:
            msg.channel = self.channel
        self.tx_counts[name] += 1
        self._log(msg)

    def check_bus(self) -> None:
        if self.bus_error is not None:
            raise Failure(EXIT_BUS, f"bus {self.where} failed: "
                                    f"{self.bus_error}")

    # -- waiting -----------------------------------------------------------
    def mark(self) -> int:
        """A point in the reception history; wait_for looks after it."""
        with self._cond:
            return self._serial

    def wait_for(self, pred: Callable[[Decoded], bool], timeout: float,
                 after: int = 0) -> Decoded | None:
        """The first kept frame received after ``after`` that satisfies
        ``pred``, waiting up to ``timeout`` s; None on timeout."""
        self.start()
        deadline = time.monotonic() + timeout
        seen = after
        with self._cond:
            while True:
                for serial, dec in self._recent:
                    if serial > seen:
                        seen = serial
                        if pred(dec):
                            return dec
                if self.bus_error is not None:
                    self.check_bus()
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return None
                self._cond.wait(remaining)

    def stop_reception(self) -> None:
        """Stop the Notifier, then take (log, count, decode) every frame
        still queued in the bus, so nothing received is lost."""
        if self._stopped:
            return
        self._stopped = True
        if self.notifier is not None:
            self.notifier.stop(timeout=1.0)
        while True:
            try:
                msg = self.bus.recv(0)
            except can.CanError:
                break
            if msg is None:
                break
            self._received(msg)

    def close(self) -> None:
        """Stop reception, close log and bus."""
        try:
            self.stop_reception()
        finally:
            if self.writer is not None:
                with self._log_lock:
                    self.writer.stop()
            self.bus.shutdown()


def open_link(args: argparse.Namespace) -> Link:
    """Open the bus and the log as the options say (python-can's rules)."""
    try:
        proto = Protocol(getattr(args, "dbc", None))
    except (FileNotFoundError, ProtocolError) as exc:
        raise Failure(EXIT_BAD_INPUT, str(exc)) from None
    given = {k: getattr(args, k) for k in ("interface", "channel")
             if k in args}
    try:
        cfg = can.util.load_config(config=given)
    except can.CanInterfaceNotImplementedError as exc:
        raise Failure(EXIT_BAD_INPUT, str(exc)) from None
    if not cfg.get("interface"):
        raise Failure(EXIT_BAD_INPUT,
                      "no CAN interface: give -i/--interface (and -c/"
                      "--channel) or set one in a python-can config file "
                      "or $CAN_INTERFACE")
    where = f"{cfg.get('interface')}/{cfg.get('channel')}"
    try:
        bus = can.cli.create_bus_from_namespace(args)
    except argparse.ArgumentError as exc:
        cause = exc.__cause__ or exc
        raise Failure(EXIT_BUS, f"cannot open the bus {where}: "
                                f"{type(cause).__name__}: {cause}") from None
    except Exception as exc:  # interface back-ends raise all sorts
        raise Failure(EXIT_BUS, f"cannot open the bus {where}: "
                                f"{type(exc).__name__}: {exc}") from None
    channel = cfg.get("channel")
    try:
        return Link(bus, proto, where, channel=None if channel is None
                    else str(channel), log_path=getattr(args, "log", None))
    except BaseException:
        bus.shutdown()
        raise


# ---------------------------------------------------------------------------
# Shared steps: heartbeat, state changes, parameters

def describe_state(proto: Protocol, hb: Decoded) -> str:
    s = hb.signals
    text = proto.state_name(s["State"])
    if s["FaultCode"]:
        text += f" (fault {proto.fault_name(s['FaultCode'])})"
    return text


def wait_alive(link: Link, node: int, timeout: float) -> Decoded:
    """The node's next heartbeat, or Failure(EXIT_SILENT)."""
    hb = link.wait_for(lambda d: d.name == "Heartbeat" and d.node == node,
                       timeout)
    if hb is None:
        raise Failure(EXIT_SILENT, f"node {node} is silent: no heartbeat "
                                   f"within {timeout:g} s on {link.where}")
    return hb


def discover_nodes(link: Link, timeout: float, listen_s: float) -> set[int]:
    """Nodes heard (heartbeats) within ``listen_s`` (up to ``timeout`` for
    the first one). Failure(EXIT_SILENT) when none."""
    first = link.wait_for(lambda d: d.name == "Heartbeat", timeout)
    if first is None:
        raise Failure(EXIT_SILENT, f"no node answers: no heartbeat within "
                                   f"{timeout:g} s on {link.where}")
    time.sleep(listen_s)
    with link._cond:
        return set(link.last_heartbeat)


#: What each state command should lead to: command name, accepted states.
COMMANDS = {
    "enable": ("Enable", (STATE_ENABLED,)),
    "disable": ("Disable", (STATE_DISABLED,)),
    "estop": ("EmergencyStop", (STATE_QUICKSTOP, STATE_FAULT)),
    "clear": ("ClearFault", (STATE_DISABLED,)),
}


def command_and_confirm(link: Link, node: int, what: str, timeout: float,
                        before: Callable[[], None] | None = None) -> Decoded:
    """Send Command ``what`` to ``node`` and wait for a heartbeat in one of
    the accepted states. A heartbeat in Fault/QuickStop that is not accepted
    ends the wait at once. Failure(EXIT_DRIVE) when refused,
    Failure(EXIT_SILENT) when no heartbeat came at all."""
    cmd, accepted = COMMANDS[what]
    mark = link.mark()
    link.send("Command", node, {"Command": link.proto.command_code(cmd)})
    if before is not None:
        before()
    last: list[Decoded] = []

    def done(d: Decoded) -> bool:
        if d.name != "Heartbeat" or d.node != node:
            return False
        last[:] = [d]
        st = d.signals["State"]
        return st in accepted or st in (STATE_FAULT, STATE_QUICKSTOP)

    hb = link.wait_for(done, timeout, after=mark)
    if hb is not None and hb.signals["State"] in accepted:
        return hb
    if hb is None and not last:
        raise Failure(EXIT_SILENT, f"node {node} is silent: no heartbeat "
                                   f"within {timeout:g} s after {cmd} on "
                                   f"{link.where}")
    hb = hb or last[0]
    raise Failure(EXIT_DRIVE, f"node {node} refused {cmd}: state "
                              f"{describe_state(link.proto, hb)}")


def param_access(link: Link, node: int, pid: int, value: float | None,
                 timeout: float) -> Decoded:
    """ParamRead (value None) or ParamWrite; the matching ParamResponse.

    Failure(EXIT_SILENT) without an answer, Failure(EXIT_PARAM) with a
    status other than Ok (the message names it)."""
    proto = link.proto
    op = 0 if value is None else 1
    name = "ParamRead" if op == 0 else "ParamWrite"
    mark = link.mark()
    try:
        if op == 0:
            link.send(name, node, {"ParamId": pid})
        else:
            link.send(name, node, {"ParamId": pid, "Value": value})
    except ProtocolError as exc:
        raise Failure(EXIT_BAD_INPUT, str(exc)) from None
    resp = link.wait_for(
        lambda d: (d.name == "ParamResponse" and d.node == node
                   and d.signals["ParamId"] == pid and d.signals["Op"] == op),
        timeout, after=mark)
    label = proto.param_label(pid)
    if resp is None:
        raise Failure(EXIT_SILENT, f"node {node} did not answer {name} "
                                   f"{label} within {timeout:g} s on "
                                   f"{link.where}")
    status = resp.signals["Status"]
    if status != 0:
        what = f"{label} = {format_value(value)}" if op else label
        raise Failure(EXIT_PARAM, f"node {node} {name} {what}: "
                                  f"{proto.status_name(status)} (value in "
                                  f"force {_fmt32(resp.signals['Value'])})")
    return resp


def _fmt32(x: float) -> str:
    """A float32 value with the digits it really has."""
    return f"{float(x):.7g}"


def format_param_response(proto: Protocol, resp: Decoded) -> str:
    s = resp.signals
    name = proto.param_label(s["ParamId"])
    unit = param_unit(name)
    op = "write" if s["Op"] else "read"
    return (f"node {resp.node} {op} {name} (id {s['ParamId']}): "
            f"{proto.status_name(s['Status'])}, value {_fmt32(s['Value'])}"
            + (f" {unit}" if unit else ""))


def parse_param_file(path: str, proto: Protocol) -> list[tuple[str, float,
                                                               int]]:
    """``param-write NAME VALUE`` lines (the format of model.master_lines,
    with any parameter of the DBC's table); blank lines and ``#`` comments
    are skipped. Returns (name, value, line) triples; BadInput names the
    file and line."""
    out = []
    try:
        fh = open(path, encoding="utf-8")
    except OSError as exc:
        raise BadInput(f"{path}: cannot open: {exc.strerror}") from None
    with fh:
        for lineno, line in enumerate(fh, 1):
            text = line.split("#", 1)[0].strip()
            if not text:
                continue
            fields = text.split()
            if len(fields) != 3 or fields[0] != "param-write":
                raise BadInput(f"{path}:{lineno}: expected 'param-write NAME "
                               f"VALUE', got {text!r}")
            if fields[1] not in proto.param_ids:
                raise BadInput(f"{path}:{lineno}: unknown parameter "
                               f"{fields[1]!r}")
            try:
                value = float(fields[2])
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                raise BadInput(f"{path}:{lineno}: not a finite number: "
                               f"{fields[2]!r}")
            out.append((fields[1], value, lineno))
    return out


# ---------------------------------------------------------------------------
# run: statistics

@dataclasses.dataclass
class _Track:
    n: int = 0
    sum_sq: float = 0.0
    max_abs: float = 0.0

    def add(self, e: float) -> None:
        self.n += 1
        self.sum_sq += e * e
        self.max_abs = max(self.max_abs, abs(e))

    @property
    def rms(self) -> float:
        return math.sqrt(self.sum_sq / self.n) if self.n else math.nan


class RunStats:
    """Everything the run summary reports, fed in the Notifier thread.

    ``window`` is set by the sender while the drive is confirmed enabled
    and the scenario streams; tracking error and AlphaHat range count only
    then (before Enable the drive holds v = v_d = 0).
    """

    def __init__(self, node: int, heartbeat_s: float):
        self.node = node
        self.heartbeat_s = heartbeat_s
        self.window = False
        self.seq = {n: SeqTracker() for n in TELEMETRY_NAMES}
        self.samples = 0              # distinct Seq values seen
        self.complete = 0             # samples with A, B and C
        self._cur_seq: int | None = None
        self._cur_mask = 0
        self.track = _Track()
        self.window_samples = 0
        self.alpha_min = math.inf
        self.alpha_max = -math.inf
        self.hb_counter = SeqTracker()
        self.hb_count = 0
        self.hb_last_t: float | None = None
        self.hb_max_interval = 0.0
        self.hb_late = 0              # intervals > 1.5 heartbeat periods
        self.last_hb: Decoded | None = None
        self.faults_seen: list[Decoded] = []

    def __call__(self, d: Decoded) -> None:
        if d.node != self.node:
            return
        if d.name in TELEMETRY_NAMES:
            s = d.signals
            self.seq[d.name].update(s["Seq"])
            bit = 1 << TELEMETRY_NAMES.index(d.name)
            if s["Seq"] != self._cur_seq or self._cur_mask & bit:
                self._finish_sample()
                self._cur_seq = s["Seq"]
                self.samples += 1
                if self.window:
                    self.window_samples += 1
            self._cur_mask |= bit
            if self.window:
                if d.name == "TelemetryA":
                    self.track.add(s["V"] - s["Vd"])
                elif d.name == "TelemetryB":
                    self.alpha_min = min(self.alpha_min, s["AlphaHat"])
                    self.alpha_max = max(self.alpha_max, s["AlphaHat"])
        elif d.name == "Heartbeat":
            self.hb_count += 1
            self.hb_counter.update(d.signals["Counter"], d.timestamp)
            if self.hb_last_t is not None:
                dt = d.timestamp - self.hb_last_t
                self.hb_max_interval = max(self.hb_max_interval, dt)
                if dt > 1.5 * self.heartbeat_s:
                    self.hb_late += 1
            self.hb_last_t = d.timestamp
            self.last_hb = d
            if d.signals["State"] in (STATE_FAULT, STATE_QUICKSTOP):
                if not self.faults_seen or \
                        self.faults_seen[-1].signals["State"] != \
                        d.signals["State"]:
                    self.faults_seen.append(d)

    def _finish_sample(self) -> None:
        if self._cur_seq is not None and self._cur_mask == 0b111:
            self.complete += 1
        self._cur_mask = 0

    def finish(self) -> None:
        self._finish_sample()
        self._cur_seq = None


@dataclasses.dataclass
class Pacing:
    """How well the SetVelocity deadlines were met."""

    frames: int = 0               # SetVelocity frames of the scenario
    hold_frames: int = 0          # frames holding v_d(0) before Enable showed
    late_max_s: float = 0.0       # worst lateness of a send after its slot
    skipped_slots: int = 0        # slots missed entirely (more than 1 late)


def run_summary(link: Link, stats: RunStats, pacing: Pacing,
                info: dict[str, Any]) -> dict[str, Any]:
    """The summary as a JSON-able dict."""
    proto = link.proto
    hb = stats.last_hb
    doc: dict[str, Any] = dict(info)
    doc["frames_sent"] = dict(sorted(link.tx_counts.items()))
    doc["frames_received"] = dict(sorted(link.rx_counts.items()))
    doc["pacing"] = dataclasses.asdict(pacing)
    doc["telemetry_samples"] = stats.samples
    doc["telemetry_complete_samples"] = stats.complete
    doc["telemetry_samples_enabled"] = stats.window_samples
    doc["seq_gaps"] = {
        name: {"gaps": t.gap_count, "missing": t.missing,
               "duplicates": t.duplicates,
               "where": [{"after_frame": g.index, "before": g.before,
                          "after": g.after, "missing": g.missing}
                         for g in t.gaps]}
        for name, t in stats.seq.items()}
    doc["tracking"] = {"samples": stats.track.n,
                       "rms_m_per_s": _num(stats.track.rms),
                       "max_abs_m_per_s": _num(stats.track.max_abs
                                               if stats.track.n else math.nan)}
    doc["alpha_hat"] = {"min": _num(stats.alpha_min),
                        "max": _num(stats.alpha_max)}
    doc["heartbeats"] = {
        "count": stats.hb_count, "counter_gaps": stats.hb_counter.gap_count,
        "counter_missing": stats.hb_counter.missing,
        "max_interval_s": _num(stats.hb_max_interval if stats.hb_count > 1
                               else math.nan),
        "late_intervals": stats.hb_late}
    doc["final_state"] = None if hb is None else {
        "state": proto.state_name(hb.signals["State"]),
        "fault": proto.fault_name(hb.signals["FaultCode"]),
        "rx_error_count": hb.signals["RxErrorCount"],
        "tx_overflow_count": hb.signals["TxOverflowCount"]}
    return doc


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def format_summary(doc: dict[str, Any]) -> str:
    lines = []
    add = lines.append
    add(f"{PROG} run: node {doc['node']} on {doc['bus']}, scenario "
        f"{doc['scenario']} ({doc['scenario_text']})")
    add(f"  SetVelocity at {doc['rate_hz']:g} Hz for {doc['duration_s']:g} s"
        f"; stop: {doc['stop_reason']}, stop mode {doc['stop_mode']}")
    p = doc["pacing"]
    add(f"  pacing: {p['frames']} scenario frames + {p['hold_frames']} hold "
        f"frames, worst lateness {1e3 * p['late_max_s']:.3f} ms, "
        f"{p['skipped_slots']} slots skipped")
    add("  frames sent:     " + _counts(doc["frames_sent"]))
    add("  frames received: " + _counts(doc["frames_received"]))
    add(f"  telemetry samples: {doc['telemetry_samples']} "
        f"({doc['telemetry_complete_samples']} with A, B and C; "
        f"{doc['telemetry_samples_enabled']} while enabled)")
    for name, g in doc["seq_gaps"].items():
        text = f"  Seq gaps {name}: {g['gaps']} ({g['missing']} missing)"
        if g["duplicates"]:
            text += f", {g['duplicates']} duplicates"
        if g["where"]:
            text += ": " + ", ".join(
                f"{w['before']}->{w['after']} after frame {w['after_frame']}"
                for w in g["where"][:20])
            if len(g["where"]) > 20:
                text += ", ..."
        add(text)
    t = doc["tracking"]
    if t["samples"]:
        add(f"  tracking |V - Vd| (TelemetryA, {t['samples']} samples while "
            f"enabled): RMS {t['rms_m_per_s']:.6g} m/s, max "
            f"{t['max_abs_m_per_s']:.6g} m/s")
    else:
        add("  tracking: no TelemetryA while enabled")
    a = doc["alpha_hat"]
    if a["min"] is not None:
        add(f"  AlphaHat range: [{a['min']:.6g}, {a['max']:.6g}]")
    else:
        add("  AlphaHat range: no TelemetryB while enabled")
    h = doc["heartbeats"]
    mi = h["max_interval_s"]
    add(f"  heartbeats: {h['count']}, Counter gaps {h['counter_gaps']} "
        f"({h['counter_missing']} missing), max interval "
        + ("-" if mi is None else f"{1e3 * mi:.1f} ms")
        + f", {h['late_intervals']} intervals > 1.5 periods")
    if doc.get("watchdog"):
        w = doc["watchdog"]
        if w["tripped"]:
            add(f"  watchdog: tripped, heartbeat shows Fault/Watchdog "
                f"{1e3 * w['after_s']:.0f} ms after the last SetVelocity")
        else:
            add("  watchdog: did NOT trip")
    f = doc["final_state"]
    add("  final state: " + ("unknown (no heartbeat)" if f is None else
                             f"{f['state']} (fault {f['fault']}), "
                             f"RxErrorCount {f['rx_error_count']}, "
                             f"TxOverflowCount {f['tx_overflow_count']}"))
    return "\n".join(lines) + "\n"


def _counts(c: dict[str, int]) -> str:
    return ", ".join(f"{k} {v}" for k, v in c.items()) or "none"


# ---------------------------------------------------------------------------
# run: the sender

@contextlib.contextmanager
def _sigterm_as_interrupt():
    """SIGTERM raises KeyboardInterrupt like Ctrl-C (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def cmd_run(args: argparse.Namespace, link: Link) -> int:
    proto = link.proto
    node = args.node
    try:
        scenario = parse_scenario(args.scenario)
    except ScenarioError as exc:
        raise Failure(EXIT_BAD_INPUT, f"--scenario: {exc}") from None
    stats = RunStats(node, args.heartbeat_ms / 1e3)
    link.handlers.append(stats)
    link.count_node = node
    pacing = Pacing()
    info = {"node": node, "bus": link.where, "scenario": args.scenario,
            "scenario_text": scenario.text, "rate_hz": args.rate,
            "duration_s": args.duration, "stop_mode": args.stop_mode,
            "log": args.log}
    code = EXIT_OK
    error: Failure | None = None
    period = 1.0 / args.rate
    n_frames = int(round(args.duration * args.rate))

    hb = wait_alive(link, node, args.timeout)
    state = hb.signals["State"]
    if state in (STATE_FAULT, STATE_QUICKSTOP):
        raise Failure(EXIT_DRIVE, f"node {node} is in "
                                  f"{describe_state(proto, hb)}; clear it "
                                  f"first ({PROG} clear --node {node})")
    if args.telemetry_hz is not None:
        resp = param_access(link, node, proto.param_ids["telemetry_hz"],
                            args.telemetry_hz, args.timeout)
        print(format_param_response(proto, resp))

    last_sent = [time.time()]            # wall time of the last SetVelocity
    stop_reason = "duration reached"
    enabled_state = state == STATE_ENABLED
    need_enable = not args.no_enable and not enabled_state
    if enabled_state:
        print(f"node {node} is already OperationEnabled; streaming at once")

    def send_vd(vd: float, vd_dot: float) -> None:
        try:
            msg = proto.encode("SetVelocity", node, {"Vd": vd, "VdDot": vd_dot})
        except ProtocolError as exc:
            raise Failure(EXIT_BAD_INPUT, f"scenario {args.scenario}: "
                                          f"{exc}") from None
        link.send_message(msg, "SetVelocity")
        last_sent[0] = time.time()

    with _sigterm_as_interrupt():
        try:
            t_start = time.perf_counter()
            k = 0
            if need_enable:
                # Hold v_d(0) from just before Enable until a heartbeat shows
                # OperationEnabled, so the watchdog never starves meanwhile.
                vd0 = scenario(0.0)[0]
                send_vd(vd0, 0.0)
                pacing.hold_frames += 1
                mark = link.mark()
                link.send("Command", node,
                          {"Command": proto.command_code("Enable")})
                give_up = time.perf_counter() + args.timeout
                next_t = time.perf_counter() + period
                last: list[Decoded] = []

                def seen(d: Decoded) -> bool:
                    if d.name == "Heartbeat" and d.node == node:
                        last[:] = [d]
                        return d.signals["State"] != STATE_DISABLED
                    return False

                while True:
                    hb = link.wait_for(seen, max(0.0, next_t
                                                 - time.perf_counter()),
                                       after=mark)
                    if hb is not None:
                        if hb.signals["State"] == STATE_ENABLED:
                            break
                        raise Failure(EXIT_DRIVE, f"node {node} refused "
                                      f"Enable: state "
                                      f"{describe_state(proto, hb)}")
                    now = time.perf_counter()
                    if now >= give_up:
                        if not last:
                            raise Failure(EXIT_SILENT, f"node {node} is "
                                          f"silent: no heartbeat within "
                                          f"{args.timeout:g} s after Enable "
                                          f"on {link.where}")
                        raise Failure(EXIT_DRIVE, f"node {node} refused "
                                      f"Enable: state still "
                                      f"{describe_state(proto, last[0])} "
                                      f"after {args.timeout:g} s")
                    if now >= next_t:
                        send_vd(vd0, 0.0)
                        pacing.hold_frames += 1
                        next_t += period
                        if next_t < now:
                            next_t = now + period
                # The scenario starts one period after the last hold frame.
                t_start = next_t
            stats.window = not args.no_enable
            # Absolute deadlines: frame k is due at t_start + k * period.
            while k < n_frames:
                due = t_start + k * period
                now = time.perf_counter()
                if due > now:
                    time.sleep(due - now)
                    now = time.perf_counter()
                late = now - due
                if late > period:          # missed whole slots: skip them
                    behind = int(late / period)
                    pacing.skipped_slots += behind
                    k += behind
                    if k >= n_frames:
                        break
                    due = t_start + k * period
                    late = now - due
                pacing.late_max_s = max(pacing.late_max_s, late)
                vd, vd_dot = scenario(k * period)
                send_vd(vd, vd_dot)
                pacing.frames += 1
                k += 1
                link.check_bus()
                lh = stats.last_hb
                if lh is not None and lh.signals["State"] in (STATE_FAULT,
                                                              STATE_QUICKSTOP):
                    stop_reason = ("drive went to "
                                   + describe_state(proto, lh))
                    error = Failure(EXIT_DRIVE, f"node {node} {stop_reason} "
                                                "during the run")
                    break
        except KeyboardInterrupt:
            stop_reason = "interrupted"
            code = 130
        except Failure as exc:
            if exc.code == EXIT_BUS:
                raise
            error = exc
            stop_reason = f"error: {exc.message}"
        stats.window = False

        # Stop.
        try:
            if args.stop_mode == "silent" and error is None:
                tripped = link.wait_for(
                    lambda d: (d.name == "Heartbeat" and d.node == node
                               and d.signals["State"] == STATE_FAULT
                               and d.signals["FaultCode"] ==
                               proto.code_of("Heartbeat", "FaultCode",
                                             "Watchdog")),
                    args.timeout, after=link.mark())
                # Time from the last SetVelocity to the arrival of the
                # heartbeat showing the trip (an upper bound of the trip time).
                info["watchdog"] = {
                    "tripped": tripped is not None,
                    "after_s": None if tripped is None else
                    time.time() - last_sent[0]}
                if tripped is None and code == EXIT_OK:
                    error = Failure(EXIT_CHECK_FAILED,
                                    f"node {node}: watchdog did not trip "
                                    f"within {args.timeout:g} s of silence")
            elif error is None or error.code != EXIT_DRIVE:
                try:
                    command_and_confirm(link, node, "disable", args.timeout)
                except Failure as exc:
                    if error is None:
                        error = exc
        except KeyboardInterrupt:
            code = 130
    link.stop_reception()
    stats.finish()
    info["stop_reason"] = stop_reason
    doc = run_summary(link, stats, pacing, info)
    sys.stdout.write(format_summary(doc))
    if args.json:
        try:
            with open(args.json, "w", encoding="utf-8") as fh:
                json.dump(doc, fh, indent=2)
                fh.write("\n")
        except OSError as exc:
            raise Failure(EXIT_BAD_INPUT, f"cannot write {args.json}: "
                                          f"{exc.strerror}") from None
    if error is not None:
        raise error
    return code


# ---------------------------------------------------------------------------
# the other sub-commands

def cmd_state(args: argparse.Namespace, link: Link) -> int:
    """enable / disable / estop / clear."""
    proto = link.proto
    what = args.command
    node = args.node
    listen = 2.5 * args.heartbeat_ms / 1e3
    if node == BROADCAST_NODE:
        if what == "enable":
            raise Failure(EXIT_BAD_INPUT, "enable cannot be broadcast (node "
                                          "63): enable one node at a time")
        nodes = sorted(discover_nodes(link, args.timeout, listen))
        cmd, accepted = COMMANDS[what]
        mark = link.mark()
        link.send("Command", BROADCAST_NODE,
                  {"Command": proto.command_code(cmd)})
        pending = set(nodes)
        deadline = time.monotonic() + args.timeout
        states: dict[int, Decoded] = {}

        def ok(d: Decoded) -> bool:
            if d.name == "Heartbeat" and d.node in pending:
                states[d.node] = d
                if d.signals["State"] in accepted:
                    pending.discard(d.node)
            return not pending

        link.wait_for(ok, max(0.0, deadline - time.monotonic()), after=mark)
        for n in nodes:
            if n in states:
                print(f"node {n}: {describe_state(proto, states[n])}")
        if pending:
            bad = ", ".join(
                f"node {n} " + (describe_state(proto, states[n])
                                if n in states else "silent")
                for n in sorted(pending))
            raise Failure(EXIT_DRIVE, f"broadcast {cmd} not confirmed: {bad}")
        print(f"broadcast {cmd}: confirmed by {len(nodes)} node(s)")
        return EXIT_OK
    hb = wait_alive(link, node, args.timeout)
    st = hb.signals["State"]
    if what == "enable":
        if st in (STATE_FAULT, STATE_QUICKSTOP):
            raise Failure(EXIT_DRIVE, f"node {node} cannot be enabled: state "
                                      f"{describe_state(proto, hb)}; clear "
                                      f"it first ({PROG} clear --node "
                                      f"{node})")
        if st == STATE_ENABLED:
            print(f"node {node}: already OperationEnabled")
            return EXIT_OK
        print(f"note: the drive's watchdog trips unless SetVelocity frames "
              f"follow (use '{PROG} run')", file=sys.stderr)
    hb = command_and_confirm(link, node, what, args.timeout)
    print(f"node {node}: {describe_state(proto, hb)}")
    return EXIT_OK


def param_store(link: Link, node: int, save: bool, timeout: float) -> Decoded:
    """ParamSave or ParamLoad; the matching ParamStoreResponse.

    Failure(EXIT_SILENT) without an answer, Failure(EXIT_PARAM) with a
    status other than Ok (the message names it)."""
    name = "ParamSave" if save else "ParamLoad"
    op = 0 if save else 1
    mark = link.mark()
    link.send(name, node)
    resp = link.wait_for(lambda d: (d.name == "ParamStoreResponse" and d.node == node
                                    and d.signals["Op"] == op), timeout, after=mark)
    if resp is None:
        raise Failure(EXIT_SILENT, f"node {node} did not answer {name} within "
                                   f"{timeout:g} s on {link.where}")
    s = resp.signals
    status = link.proto.choices("ParamStoreResponse", "Status").get(s["Status"],
                                                                    str(s["Status"]))
    if s["Status"] != 0:
        bad = (f", parameter {link.proto.param_label(s['BadParamId'])}"
               if s["BadParamId"] else "")
        raise Failure(EXIT_PARAM, f"node {node} {name}: {status}{bad}")
    return resp


def cmd_param(args: argparse.Namespace, link: Link) -> int:
    proto = link.proto
    node = args.node
    wait_alive(link, node, args.timeout)
    if args.param_command in ("save", "load"):
        resp = param_store(link, node, args.param_command == "save", args.timeout)
        s = resp.signals
        print(f"node {node} {args.param_command}: Ok, {s['Count']} parameter(s), "
              f"record {s['Seq']}")
        return EXIT_OK
    if args.param_command == "apply":
        try:
            items = parse_param_file(args.file, proto)
        except BadInput as exc:
            raise Failure(EXIT_BAD_INPUT, str(exc)) from None
        for name, value, lineno in items:
            try:
                resp = param_access(link, node, proto.param_ids[name], value,
                                    args.timeout)
            except Failure as exc:
                raise Failure(exc.code, f"{args.file}:{lineno}: "
                                        f"{exc.message}") from None
            print(format_param_response(proto, resp))
        print(f"{args.file}: {len(items)} parameter(s) written")
        return EXIT_OK
    try:
        pid = proto.param_id(args.name)
    except ProtocolError as exc:
        raise Failure(EXIT_BAD_INPUT, str(exc)) from None
    value = None if args.param_command == "read" else args.value
    resp = param_access(link, node, pid, value, args.timeout)
    print(format_param_response(proto, resp))
    return EXIT_OK


def cmd_version(args: argparse.Namespace, link: Link) -> int:
    node = args.node
    wait_alive(link, node, args.timeout)
    mark = link.mark()
    link.send("VersionQuery", node)
    v = link.wait_for(lambda d: d.name == "Version" and d.node == node,
                      args.timeout, after=mark)
    if v is None:
        raise Failure(EXIT_SILENT, f"node {node} did not answer VersionQuery "
                                   f"within {args.timeout:g} s on "
                                   f"{link.where}")
    s = v.signals
    numeric = link.proto.choices("Version", "Numeric").get(s["Numeric"],
                                                            str(s["Numeric"]))
    print(f"node {node}: firmware {s['FwMajor']}.{s['FwMinor']}."
          f"{s['FwPatch']}, protocol {s['ProtocolVersion']}, node id "
          f"{s['NodeId']}, numeric {numeric}, device type "
          f"0x{s['DeviceType']:04X}"
          + ("" if s["DeviceType"] == 0x4550 else " (not an epac drive)"))
    return EXIT_OK


def cmd_port_status(args: argparse.Namespace, link: Link) -> int:
    node = args.node
    wait_alive(link, node, args.timeout)
    mark = link.mark()
    link.send("PortStatusQuery", node)
    ps = link.wait_for(lambda d: d.name == "PortStatus" and d.node == node,
                       args.timeout, after=mark)
    if ps is None:
        raise Failure(EXIT_SILENT, f"node {node} did not answer PortStatusQuery "
                                   f"within {args.timeout:g} s on {link.where}")
    s = ps.signals
    clock = link.proto.choices("PortStatus", "ClockSource").get(s["ClockSource"],
                                                                str(s["ClockSource"]))
    print(f"node {node}: CAN TEC {s['CanTec']} REC {s['CanRec']}"
          f"{' error-passive' if s['FlagErrorPassive'] else ''}"
          f"{' bus-off' if s['FlagBusOff'] else ''}, bus-off entries "
          f"{s['BusOffCount']}, received frames lost {s['RxOverflowCount']}, "
          f"tick overruns {s['TickOverrunCount']}, clock {clock}")
    return EXIT_OK


def format_frame(proto: Protocol, d: Decoded) -> str:
    s = d.signals
    head = f"{d.timestamp:.6f} node {d.node} {d.name}"
    if d.name == "Heartbeat":
        flags = [f[4:] for f in FLAG_SIGNALS if s.get(f)]
        return (f"{head} State={proto.state_name(s['State'])} "
                f"FaultCode={proto.fault_name(s['FaultCode'])} "
                f"flags={','.join(flags) or '-'} Counter={s['Counter']} "
                f"RxErrorCount={s['RxErrorCount']} "
                f"TxOverflowCount={s['TxOverflowCount']}")
    body = " ".join(f"{k}={_fmt32(v) if isinstance(v, float) else v}"
                    for k, v in s.items())
    return f"{head} {body}"


def cmd_monitor(args: argparse.Namespace, link: Link) -> int:
    proto = link.proto
    node = args.node
    frames: queue.Queue = queue.Queue()
    link.handlers.append(lambda d: (node == BROADCAST_NODE or d.node == node)
                         and frames.put(d))
    link.start()
    trackers: dict[tuple[int, str], SeqTracker] = {}
    end = math.inf if args.duration <= 0 else time.monotonic() + args.duration
    first_deadline = time.monotonic() + args.timeout
    heard = False
    shown = collections.Counter()
    try:
        with _sigterm_as_interrupt():
            while time.monotonic() < end:
                link.check_bus()
                try:
                    d = frames.get(timeout=0.05)
                except queue.Empty:
                    if not heard and time.monotonic() > first_deadline:
                        raise Failure(EXIT_SILENT, f"node {node} is silent: "
                                      f"no heartbeat within "
                                      f"{args.timeout:g} s on {link.where}")
                    continue
                if d.name == "Heartbeat":
                    heard = True
                if d.name in TELEMETRY_NAMES:
                    t = trackers.setdefault((d.node, d.name), SeqTracker())
                    if t.update(d.signals["Seq"]):
                        g = t.gaps[-1] if t.gaps else None
                        if g is not None:
                            print(f"# node {d.node} {d.name}: Seq gap "
                                  f"{g.before}->{g.after} ({g.missing} "
                                  "missing)")
                    if args.no_telemetry:
                        continue
                shown[d.name] += 1
                print(format_frame(proto, d))
    except KeyboardInterrupt:
        pass
    print("# frames: " + _counts(dict(sorted(link.rx_counts.items()))))
    for (n, name), t in sorted(trackers.items()):
        print(f"# node {n} {name}: {t.count} frames, {t.gap_count} Seq gaps "
              f"({t.missing} missing)")
    if not heard:
        raise Failure(EXIT_SILENT, f"node {node} is silent: no heartbeat "
                                   f"on {link.where}")
    return EXIT_OK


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


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got "
                                         f"{text!r}")
    return v


def _node(text: str) -> int:
    try:
        v = int(text, 0)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a node id: {text!r}") from None
    if not 1 <= v <= BROADCAST_NODE:
        raise argparse.ArgumentTypeError(f"node id must be 1..62 (63 = "
                                         f"broadcast), got {v}")
    return v


def _finite(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"not a finite number: {text!r}")
    return v


def _common(sub: argparse.ArgumentParser, node_help: str) -> None:
    sub.add_argument("--node", type=_node, default=1, metavar="N",
                     help=node_help)
    sub.add_argument("--timeout", type=_positive, default=1.0, metavar="S",
                     help="how long to wait for a heartbeat or an answer [s] "
                          "(default 1.0)")
    sub.add_argument("--heartbeat-ms", type=_positive, default=100.0,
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


def build_parser() -> argparse.ArgumentParser:
    raw = argparse.RawDescriptionHelpFormatter
    parser = argparse.ArgumentParser(prog=PROG, description=DESCRIPTION,
                                     epilog=EPILOG, formatter_class=raw)
    parser.add_argument("--version", action="version",
                        version=f"%(prog)s {__version__}")
    can.cli.add_bus_arguments(parser)
    subs = parser.add_subparsers(dest="command", metavar="COMMAND",
                                 required=True)

    p = subs.add_parser("run", help="stream a scenario, report the run",
                        description=RUN_HELP, epilog=EPILOG,
                        formatter_class=raw)
    _common(p, "drive node id 1..62 (default 1)")
    p.add_argument("--scenario", default="sine", metavar="SPEC",
                   help="sine[:AMP[:OMEGA]] | square[:AMP[:PERIOD]] | "
                        "step[:AMP[:T0]] | file:PATH (default sine)")
    p.add_argument("--rate", type=_positive, default=100.0, metavar="HZ",
                   help="SetVelocity frames per second [Hz] (default 100)")
    p.add_argument("--duration", type=_positive, default=10.0, metavar="S",
                   help="scenario length [s] (default 10)")
    p.add_argument("--telemetry-hz", type=_positive, metavar="HZ",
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
        p = subs.add_parser(name, help=text, epilog=EPILOG,
                            formatter_class=raw,
                            description=f"Send Command {text}, and wait for "
                            "a heartbeat of the node that confirms it. "
                            "--node 63 broadcasts (id 0x7E0) to every node "
                            "heard within --timeout and waits for all of "
                            "them" + (" (not for enable)." if name == "enable"
                                      else "."))
        _common(p, "node id 1..62, 63 = broadcast (default 1)")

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
    except (FileNotFoundError, ProtocolError):
        names = "the names of the DBC's ParamId table"
    q = psubs.add_parser("read", help="read one parameter",
                         description=f"Read one parameter. NAME is one of "
                         f"{names}, or a numeric id (e.g. 33 or 0x21).")
    _common(q, "drive node id 1..62 (default 1)")
    q.add_argument("name", metavar="NAME|ID")
    q = psubs.add_parser("write", help="write one parameter",
                         description=f"Write one parameter (SI units). NAME "
                         f"is one of {names}, or a numeric id.")
    _common(q, "drive node id 1..62 (default 1)")
    q.add_argument("name", metavar="NAME|ID")
    q.add_argument("value", type=_finite, metavar="VALUE")
    q = psubs.add_parser("apply", help="write the parameters of a file",
                         description="Write every 'param-write NAME VALUE' "
                         "line of FILE (as printed by 'epac-gains --emit "
                         "master'; blank lines and # comments allowed), in "
                         "order; the file is checked completely first, and "
                         "the first refused write stops (exit 6, naming the "
                         "line).")
    _common(q, "drive node id 1..62 (default 1)")
    q.add_argument("file", metavar="FILE")
    q = psubs.add_parser("save", help="save the parameters in force to the drive's store",
                         description="ParamSave: the drive writes every parameter "
                         "writable over CAN to its parameter store (a CRC-checked "
                         "record; flash on a board) and answers ParamStoreResponse. "
                         "Only while disabled. A status other than Ok exits 6.")
    _common(q, "drive node id 1..62 (default 1)")
    q = psubs.add_parser("load", help="put the stored parameters in force",
                         description="ParamLoad: the drive reads its store and puts "
                         "the record in force, all or nothing, through the same "
                         "checks as a write (Corrupt: a damaged record; Invalid: "
                         "a value refused, named). Only while disabled. A status "
                         "other than Ok exits 6.")
    _common(q, "drive node id 1..62 (default 1)")

    p = subs.add_parser("port-status", help="ask for the drive port's health",
                        description="Send PortStatusQuery and print the PortStatus "
                        "frame: CAN error counters, bus-off entries, received "
                        "frames lost, control periods overrun, the clock the MCU "
                        "runs on.", epilog=EPILOG, formatter_class=raw)
    _common(p, "drive node id 1..62 (default 1)")

    p = subs.add_parser("version", help="ask for the firmware version",
                        description="Send VersionQuery and print the "
                        "Version frame.", epilog=EPILOG, formatter_class=raw)
    _common(p, "drive node id 1..62 (default 1)")

    p = subs.add_parser("monitor", help="print heartbeats and telemetry",
                        description="Decode and print the node's frames "
                        "(heartbeat State/FaultCode/flags/counters; "
                        "TelemetryA Seq V Vd [m/s], B Seq U [N] AlphaHat, "
                        "C Seq ZHat [m] Eo [m/s]), one line each, with the "
                        "frame's timestamp [s]; Seq gaps are reported as "
                        "'#' lines. --node 63 shows every node.",
                        epilog=EPILOG, formatter_class=raw)
    _common(p, "node id 1..62, 63 = all nodes (default 1)")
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


COMMAND_FUNCS = {"run": cmd_run, "enable": cmd_state, "disable": cmd_state,
                 "estop": cmd_state, "clear": cmd_state, "param": cmd_param,
                 "version": cmd_version, "monitor": cmd_monitor,
                 "port-status": cmd_port_status}


def run(argv: Sequence[str] | None = None) -> int:
    """The CLI, returning the exit status (for tests)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    try:
        args = parser.parse_args(_move_bus_kwargs(argv))
    except SystemExit as exc:               # argparse: --help or bad usage
        return int(exc.code) if exc.code is not None else EXIT_OK
    link = None
    try:
        link = open_link(args)
        return COMMAND_FUNCS[args.command](args, link)
    except Failure as exc:
        print(f"{PROG}: error: {exc.message}", file=sys.stderr)
        return exc.code
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    finally:
        if link is not None:
            link.close()


def main() -> None:
    sys.exit(run())


if __name__ == "__main__":
    main()
