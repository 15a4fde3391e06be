"""The numbers behind `epac-log report` and `compare`, one frame at a time.

* CAN 2.0 frame length in bits with bit stuffing (counted on the frame's real
  bits, CRC included, or the worst case), and bus load at a bitrate;
* running statistics (Welford) for inter-arrival times and errors;
* telemetry Seq and heartbeat Counter gaps (``seq.SeqTracker``) per node;
* the report of a log (`LogReport`) and the same figures from a SIL trace.csv.

Units: time s, velocity m/s, force N, bristle deflection m, alpha
dimensionless, bitrate bit/s, load percent.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

from .errors import BadInput
from .protocol import TELEMETRY_NAMES, format_id
from .seq import SeqTracker

#: Gap and late-heartbeat positions kept per report (all are counted).
MAX_POSITIONS = 10000

# --------------------------------------------------------------------------
# bus bits

CRC15_POLY = 0x4599
#: Bits after the CRC that are never stuffed: CRC delimiter, ACK slot, ACK
#: delimiter, 7 EOF bits, 3 intermission (IFS) bits.
TRAILER_BITS = 1 + 1 + 1 + 7 + 3
STUFFING_MODES = ("count", "worst", "none")


def _crc15_table() -> list[int]:
    """CRC-15/CAN of each byte fed MSB first into a zero register."""
    table = []
    for byte in range(256):
        reg = byte << 7
        for _ in range(8):
            reg = ((reg << 1) ^ CRC15_POLY) if reg & 0x4000 else (reg << 1)
            reg &= 0x7FFF
        table.append(reg)
    return table


_CRC15_TABLE = _crc15_table()


def crc15(bits: str) -> int:
    """CRC-15/CAN (poly 0x4599, init 0) over a string of '0'/'1' bits, MSB
    first: the leading len % 8 bits one by one, then a byte table."""
    n = len(bits)
    if n == 0:
        return 0
    value = int(bits, 2)
    lead = n % 8
    crc = 0
    for i in range(n - 1, n - 1 - lead, -1):
        top = ((crc >> 14) & 1) ^ ((value >> i) & 1)
        crc = (crc << 1) & 0x7FFF
        if top:
            crc ^= CRC15_POLY
    table = _CRC15_TABLE
    for shift in range(n - lead - 8, -1, -8):
        crc = ((crc << 8) & 0x7FFF) ^ table[((crc >> 7) ^ (value >> shift)) & 0xFF]
    return crc


def crc15_bytes(data: bytes) -> int:
    """CRC-15/CAN over whole bytes, MSB first (check value of b'123456789'
    is 0x059E)."""
    return crc15("".join(f"{b:08b}" for b in data))


def stuffable_bits(arb_id: int, is_extended: bool, is_remote: bool, dlc: int,
                   data: bytes) -> str:
    """The bits from SOF to the end of the CRC sequence, as transmitted
    before stuffing (dominant = '0').

    11-bit: SOF, ID(11), RTR, IDE=0, r0, DLC(4), data, CRC(15);
    29-bit: SOF, ID(28..18), SRR=1, IDE=1, ID(17..0), RTR, r1, r0, DLC(4),
    data, CRC(15). A remote frame has RTR = 1 and no data field.
    """
    rtr = "1" if is_remote else "0"
    if is_extended:
        head = (f"0{(arb_id >> 18) & 0x7FF:011b}11{arb_id & 0x3FFFF:018b}"
                f"{rtr}00{dlc & 0xF:04b}")
    else:
        head = f"0{arb_id & 0x7FF:011b}{rtr}00{dlc & 0xF:04b}"
    body = data[:8] if not is_remote else b""
    bits = head + (f"{int.from_bytes(body, 'big'):0{8 * len(body)}b}" if body else "")
    return bits + f"{crc15(bits):015b}"


def _stuff_step(state: tuple, bit: int) -> tuple[int, tuple]:
    """One bit through the stuffing rule: state (last level, run length)
    -> (stuff bits inserted, new state)."""
    last, run = state
    run = run + 1 if bit == last else 1
    if run == 5:
        return 1, (1 - bit, 1)
    return 0, (bit, run)


#: States of the stuffing rule: (last level, run 1..4), and the start.
_STUFF_STATES = [(lvl, run) for lvl in (0, 1) for run in (1, 2, 3, 4)] + [(-1, 0)]
_STUFF_INDEX = {st: i for i, st in enumerate(_STUFF_STATES)}


def _stuff_tables():
    """Per state: (stuff count, next state) for each single bit and byte."""
    bit_table, byte_table = [], []
    for st in _STUFF_STATES:
        bit_table.append([(c, _STUFF_INDEX[n]) for c, n in
                          (_stuff_step(st, b) for b in (0, 1))])
        row = []
        for byte in range(256):
            cur, count = st, 0
            for i in range(7, -1, -1):
                c, cur = _stuff_step(cur, (byte >> i) & 1)
                count += c
            row.append((count, _STUFF_INDEX[cur]))
        byte_table.append(row)
    return bit_table, byte_table


_STUFF_BIT, _STUFF_BYTE = _stuff_tables()


def count_stuff_bits(bits: str) -> int:
    """Stuff bits a transmitter inserts: after five equal bits one of the
    opposite level, which itself starts the next run.

    The rule is a 9-state machine (last level, run length 1..4, or start);
    the leading len % 8 bits go through it one by one, the rest a byte at a
    time through a precomputed table (a stuff bit never changes the bits
    that follow, only the state).
    """
    n = len(bits)
    if n == 0:
        return 0
    value = int(bits, 2)
    lead = n % 8
    state, count = _STUFF_INDEX[(-1, 0)], 0
    for i in range(n - 1, n - 1 - lead, -1):
        c, state = _STUFF_BIT[state][(value >> i) & 1]
        count += c
    table = _STUFF_BYTE
    for shift in range(n - lead - 8, -1, -8):
        c, state = table[state][(value >> shift) & 0xFF]
        count += c
    return count


def frame_bits(arb_id: int, is_extended: bool, is_remote: bool, dlc: int,
               data: bytes, stuffing: str = "count") -> tuple[int, int]:
    """(total bits on the wire incl. IFS, of which stuff bits) of one frame.

    Unstuffed length: 47 + 8 n bits (11-bit id) or 67 + 8 n (29-bit), n data
    bytes (0 for a remote frame). stuffing: 'count' the real stuff bits,
    'worst' = floor((L - 1) / 4) for L stuffable bits, 'none'.
    """
    n = 0 if is_remote else min(len(data), 8)
    stuffable = (54 if is_extended else 34) + 8 * n
    if stuffing == "none":
        stuff = 0
    elif stuffing == "worst":
        stuff = (stuffable - 1) // 4
    else:
        stuff = count_stuff_bits(stuffable_bits(arb_id, is_extended, is_remote,
                                                dlc, bytes(data)))
    return stuffable + TRAILER_BITS + stuff, stuff


@dataclass
class BusLoad:
    """Bits on the bus over the span of the log, and a per-window peak."""

    bitrate: float = 1_000_000.0
    stuffing: str = "count"
    window_s: float = 1.0
    frames: int = 0
    error_frames: int = 0
    bits: int = 0
    stuff_bits: int = 0
    first_t: Optional[float] = None
    last_t: Optional[float] = None
    _win_index: Optional[int] = None
    _win_bits: int = 0
    peak_window_bits: int = 0

    def add(self, t: float, arb_id: int, is_extended: bool, is_remote: bool,
            dlc: int, data: bytes) -> None:
        bits, stuff = frame_bits(arb_id, is_extended, is_remote, dlc, data, self.stuffing)
        self._time(t)
        self.frames += 1
        self.bits += bits
        self.stuff_bits += stuff
        index = int((t - self.first_t) // self.window_s)
        if self._win_index is None or index > self._win_index:
            self._win_index, self._win_bits = index, 0
        self._win_bits += bits
        self.peak_window_bits = max(self.peak_window_bits, self._win_bits)

    def add_error(self, t: float) -> None:
        self._time(t)
        self.error_frames += 1

    def _time(self, t: float) -> None:
        # first_t/last_t are the earliest and latest timestamps: a log that
        # is not in time order still spans the right duration.
        if self.first_t is None:
            self.first_t = self.last_t = t
        elif t < self.first_t:
            self.first_t = t
        elif t > self.last_t:
            self.last_t = t

    def result(self) -> dict:
        span = (self.last_t - self.first_t) if self.first_t is not None else 0.0
        load = 100.0 * self.bits / (self.bitrate * span) if span > 0 else None
        full = span >= self.window_s
        peak = (100.0 * self.peak_window_bits / (self.bitrate * self.window_s)
                if full else load)
        return {
            "bitrate_bit_per_s": self.bitrate,
            "stuffing": self.stuffing,
            "duration_s": span,
            "frames": self.frames,
            "bits": self.bits,
            "stuff_bits": self.stuff_bits,
            "load_percent": load,
            "peak_load_percent": peak,
            "peak_window_s": self.window_s,
            "error_frames": self.error_frames,
        }


# --------------------------------------------------------------------------
# running statistics

@dataclass
class Running:
    """Count, mean, std (Welford), min and max of a stream of numbers."""

    n: int = 0
    mean: float = 0.0
    m2: float = 0.0
    min: float = math.inf
    max: float = -math.inf

    def add(self, x: float) -> None:
        self.n += 1
        d = x - self.mean
        self.mean += d / self.n
        self.m2 += d * (x - self.mean)
        if x < self.min:
            self.min = x
        if x > self.max:
            self.max = x

    @property
    def std(self) -> float:
        return math.sqrt(self.m2 / self.n) if self.n > 0 else math.nan


@dataclass
class Arrivals:
    """Inter-arrival statistics of one frame id."""

    name: Optional[str]
    node: Optional[int]
    id_text: str
    extended: bool
    count: int = 0
    first_t: Optional[float] = None
    last_t: Optional[float] = None
    dt: Running = field(default_factory=Running)

    def add(self, t: float) -> None:
        if self.last_t is not None:
            self.dt.add(t - self.last_t)
        else:
            self.first_t = t
        self.last_t = t
        self.count += 1

    def result(self) -> dict:
        span = (self.last_t - self.first_t) if self.count > 1 else 0.0
        d = self.dt
        return {
            "id": self.id_text,
            "ext": self.extended,
            "name": self.name,
            "node": self.node,
            "count": self.count,
            "rate_hz": (self.count - 1) / span if span > 0 else None,
            "interval_mean_s": d.mean if d.n else None,
            "interval_std_s": d.std if d.n else None,
            "interval_min_s": d.min if d.n else None,
            "interval_max_s": d.max if d.n else None,
            "jitter_max_s": max(d.max - d.mean, d.mean - d.min) if d.n else None,
        }


# --------------------------------------------------------------------------
# the report of one node

@dataclass
class Window:
    """Which tracking samples count: t >= t_start_s (time after the origin)
    and not within edge_window_s after a step of v_d larger than
    edge_jump_m_per_s between consecutive samples."""

    t_start_s: float = 0.0
    edge_window_s: float = 0.0
    edge_jump_m_per_s: float = 2.0

    #: slack on window edges, as in the SIL's metrics (tick times n dt).
    SLACK_S = 1e-9


@dataclass
class NodeStats:
    """Everything the report says about one drive node."""

    node: int
    window: Window
    heartbeat_period_s: float
    telemetry_period_s: float
    t0: float = 0.0                  # time origin of the report's times, s
    err_sumsq: float = 0.0
    err_n: int = 0
    err_max: float = 0.0
    err_max_t: Optional[float] = None
    last_vd: Optional[float] = None
    last_edge_t: Optional[float] = None
    alpha: Running = field(default_factory=Running)
    alpha_final: Optional[float] = None
    force: Running = field(default_factory=Running)
    zhat: Running = field(default_factory=Running)
    eo_sumsq: float = 0.0
    eo_n: int = 0
    hb_last_t: Optional[float] = None
    hb_count: int = 0
    hb_max_gap: Optional[float] = None
    hb_max_gap_t: Optional[float] = None
    hb_late: int = 0
    hb_late_positions: list = field(default_factory=list)
    hb_counter: Optional[SeqTracker] = None
    flags: dict = field(default_factory=dict)
    state: Optional[int] = None
    fault: int = 0
    states: list = field(default_factory=list)
    faults: list = field(default_factory=list)
    seq: dict = field(default_factory=dict)
    nonfinite: dict = field(default_factory=dict)

    def __post_init__(self):
        self.seq = {name: SeqTracker(name, period_s=self.telemetry_period_s,
                                     keep=MAX_POSITIONS) for name in TELEMETRY_NAMES}
        self.hb_counter = SeqTracker("Heartbeat", period_s=self.heartbeat_period_s,
                                     keep=MAX_POSITIONS)

    def add(self, name: str, t: float, t_rel: float, sig: dict, choices) -> list:
        """One decoded frame of this node. Returns the (signal, value) pairs
        that were NaN or infinite: counted in ``nonfinite`` and left out of
        the metrics they feed (the rest of the frame still counts)."""
        bad = []
        if name in TELEMETRY_NAMES:
            self.seq[name].update(int(sig["Seq"]), t)
            values = {}
            for key, value in sig.items():
                if key == "Seq":
                    continue
                value = float(value)
                if math.isfinite(value):
                    values[key] = value
                else:
                    bad.append((key, value))
                    label = f"{name}.{key}"
                    self.nonfinite[label] = self.nonfinite.get(label, 0) + 1
            if name == "TelemetryA":
                if "V" in values and "Vd" in values:
                    self._tracking(t_rel, values["V"], values["Vd"])
            elif name == "TelemetryB":
                if "AlphaHat" in values:
                    self.alpha.add(values["AlphaHat"])
                    self.alpha_final = values["AlphaHat"]
                if "U" in values:
                    self.force.add(values["U"])
            else:
                if "ZHat" in values:
                    self.zhat.add(values["ZHat"])
                if "Eo" in values:
                    eo = values["Eo"]
                    self.eo_sumsq += eo * eo
                    self.eo_n += 1
        elif name == "Heartbeat":
            self._heartbeat(t, t_rel, sig, choices)
        return bad

    def _tracking(self, t_rel: float, v: float, vd: float) -> None:
        w = self.window
        if self.last_vd is not None and abs(vd - self.last_vd) > w.edge_jump_m_per_s:
            self.last_edge_t = t_rel
        self.last_vd = vd
        if t_rel < w.t_start_s - w.SLACK_S:
            return
        if (w.edge_window_s > 0 and self.last_edge_t is not None
                and t_rel - self.last_edge_t < w.edge_window_s - w.SLACK_S):
            return
        e = v - vd
        self.err_sumsq += e * e
        self.err_n += 1
        if abs(e) > self.err_max or self.err_max_t is None:
            self.err_max = max(self.err_max, abs(e))
            self.err_max_t = t_rel

    def _heartbeat(self, t: float, t_rel: float, sig: dict, choices) -> None:
        self.hb_count += 1
        if self.hb_last_t is not None:
            gap = t - self.hb_last_t
            if self.hb_max_gap is None or gap > self.hb_max_gap:
                self.hb_max_gap, self.hb_max_gap_t = gap, t_rel
            if gap > 1.5 * self.heartbeat_period_s:
                self.hb_late += 1
                if len(self.hb_late_positions) < MAX_POSITIONS:
                    self.hb_late_positions.append({"t_s": t_rel, "interval_s": gap})
        self.hb_last_t = t
        self.hb_counter.update(int(sig["Counter"]), t)
        for key, value in sig.items():
            if key.startswith("Flag") and value:
                self.flags[key] = self.flags.get(key, 0) + 1
        state, fault = int(sig["State"]), int(sig["FaultCode"])
        if state != self.state:
            self.states.append({"t_s": t_rel, "node": self.node, "state": state,
                                "name": _choice(choices, "State", state)})
            self.state = state
        if fault != self.fault:
            if fault != 0:
                self.faults.append({"t_s": t_rel, "node": self.node, "code": fault,
                                    "name": _choice(choices, "FaultCode", fault),
                                    "state": _choice(choices, "State", state)})
            elif self.faults and "cleared_t_s" not in self.faults[-1]:
                self.faults[-1]["cleared_t_s"] = t_rel
            self.fault = fault

    def result(self) -> dict:
        gaps = [{"message": s.name, "t_s": g.timestamp - self.t0, "after_seq": g.before,
                 "seq": g.after, "lost": g.missing}
                for s in self.seq.values() for g in s.gaps]
        gaps.sort(key=lambda p: p["t_s"])
        per = {name: s.result() for name, s in self.seq.items()}
        hb = self.hb_counter.result()
        return {
            "tracking": {
                "rms_error_m_per_s": math.sqrt(self.err_sumsq / self.err_n) if self.err_n else None,
                "max_error_m_per_s": self.err_max if self.err_n else None,
                "max_error_t_s": self.err_max_t,
                "samples": self.err_n,
                "t_start_s": self.window.t_start_s,
                "edge_window_s": self.window.edge_window_s,
            },
            "alpha_hat": _range(self.alpha, final=self.alpha_final),
            "force": dict(_range(self.force),
                          max_abs_n=max(abs(self.force.min), abs(self.force.max))
                          if self.force.n else None),
            "observer": {
                "zhat_min_m": self.zhat.min if self.zhat.n else None,
                "zhat_max_m": self.zhat.max if self.zhat.n else None,
                "eo_rms_m_per_s": math.sqrt(self.eo_sumsq / self.eo_n) if self.eo_n else None,
                "samples": self.eo_n,
            },
            "telemetry": {
                "frames": sum(s.count for s in self.seq.values()),
                "seq_gaps": sum(s.gap_count for s in self.seq.values()),
                "frames_lost": sum(s.missing for s in self.seq.values()),
                "duplicates": sum(s.duplicates for s in self.seq.values()),
                "per_message": per,
                "gaps": gaps,
            },
            "heartbeat": {
                "count": self.hb_count,
                "nominal_period_s": self.heartbeat_period_s,
                "max_gap_s": self.hb_max_gap,
                "max_gap_t_s": self.hb_max_gap_t,
                "late": self.hb_late,
                "late_positions": self.hb_late_positions,
                "counter_gaps": hb["seq_gaps"],
                "counter_lost": hb["frames_lost"],
                "flags": dict(sorted(self.flags.items())),
            },
            "states": self.states,
            "faults": self.faults,
            "nonfinite": dict(sorted(self.nonfinite.items())),
        }


def _choice(choices, signal: str, value: int) -> str:
    names = choices.get(signal) or {}
    name = names.get(value)
    return str(name) if name is not None else f"unknown({value})"


def _range(r: Running, final=None) -> dict:
    out = {"min": r.min if r.n else None, "max": r.max if r.n else None,
           "samples": r.n}
    if final is not None or r.n == 0:
        out["final"] = final
    return out


class LogReport:
    """Feeds on (message, decoded signals) pairs; `result()` gives the report.

    Times in the result are seconds after the time origin: the first frame's
    timestamp (origin='first') or 0 (origin='zero', for simulation logs).
    """

    def __init__(self, db, window: Window = Window(), bitrate: float = 1e6,
                 stuffing: str = "count", node: Optional[int] = None,
                 origin: str = "first", heartbeat_period_s: Optional[float] = None,
                 telemetry_period_s: Optional[float] = None, warn=None, source: str = ""):
        self.window = window
        self.warn = warn          # warn(source, where, text), or None
        self.source = source
        self.bus = BusLoad(bitrate=bitrate, stuffing=stuffing)
        self.node = node
        self.origin = origin
        self.t0: Optional[float] = None if origin == "first" else 0.0
        self.hb_period = heartbeat_period_s or _cycle_s(db, "Heartbeat", 0.1)
        self.tm_period = telemetry_period_s or _cycle_s(db, "TelemetryA", 0.01)
        self.arrivals: dict = {}
        self.nodes: dict[int, NodeStats] = {}
        self.unknown: dict = {}
        self.decode_errors: dict = {}
        self.frames = 0
        self.remote_frames = 0
        self._choices = {}
        for m in db.messages:
            self._choices[m.name] = {s.name: dict(s.choices or {}) for s in m.signals}

    def add(self, msg, dbc_msg, node: Optional[int], signals: Optional[dict],
            where: str = "") -> None:
        """One frame: dbc_msg None for an unknown id; signals None when the
        payload did not decode (too short). ``where`` (the line or object
        number) goes into warnings."""
        t = float(msg.timestamp)
        if self.t0 is None:
            self.t0 = t
        if msg.is_error_frame:
            self.bus.add_error(t)
            return
        self.frames += 1
        if msg.is_remote_frame:
            self.remote_frames += 1
        self.bus.add(t, msg.arbitration_id, msg.is_extended_id, msg.is_remote_frame,
                     msg.dlc, bytes(msg.data))
        key = (msg.is_extended_id, msg.arbitration_id)
        arr = self.arrivals.get(key)
        if arr is None:
            arr = Arrivals(dbc_msg.name if dbc_msg is not None else None, node,
                           format_id(msg.arbitration_id, msg.is_extended_id),
                           msg.is_extended_id)
            self.arrivals[key] = arr
        arr.add(t)
        if dbc_msg is None:
            self.unknown[key] = self.unknown.get(key, 0) + 1
            return
        if signals is None:
            self.decode_errors[key] = self.decode_errors.get(key, 0) + 1
            return
        if node is None or msg.is_remote_frame:
            return
        if self.node is not None and node != self.node:
            return
        stats = self.nodes.get(node)
        if stats is None:
            if dbc_msg.name not in TELEMETRY_NAMES + ("Heartbeat",):
                return
            stats = NodeStats(node, self.window, self.hb_period, self.tm_period, self.t0)
            self.nodes[node] = stats
        bad = stats.add(dbc_msg.name, t, t - self.t0, signals, self._choices[dbc_msg.name])
        if bad and self.warn is not None:
            for key, value in bad:
                self.warn(self.source, where, f"node {node} {dbc_msg.name} {key} = "
                          f"{value!r}: left out of the metrics")

    def result(self, source: str = "") -> dict:
        nodes = sorted(self.nodes)
        chosen = self.node if self.node is not None else (nodes[0] if nodes else None)
        stats = self.nodes.get(chosen) if chosen is not None else None
        if stats is None:
            stats = NodeStats(chosen or 0, self.window, self.hb_period, self.tm_period,
                              self.t0 or 0.0)
        out = {"source": source, "node": chosen, "nodes_seen": nodes,
               "time_origin_s": self.t0, "frames": self.frames,
               "remote_frames": self.remote_frames}
        out.update(stats.result())
        msgs = sorted(self.arrivals.values(), key=lambda a: (a.extended, a.id_text))
        out["messages"] = [a.result() for a in msgs]
        out["unknown_ids"] = [{"id": format_id(i, e), "ext": e, "count": c}
                              for (e, i), c in sorted(self.unknown.items())]
        out["decode_errors"] = [{"id": format_id(i, e), "ext": e, "count": c}
                                for (e, i), c in sorted(self.decode_errors.items())]
        out["bus"] = self.bus.result()
        return out


def _cycle_s(db, name: str, default: float) -> float:
    try:
        ms = db.get_message_by_name(name).cycle_time
    except KeyError:
        ms = None
    return ms / 1000.0 if ms else default


# --------------------------------------------------------------------------
# SIL outputs

TRACE_HEADER = "t,vd,vd_dot,v,u,z,zhat,vhat,alpha,ahat"


def read_trace(path: Path):
    """Columns of a SIL trace.csv as a dict of numpy arrays (SI units)."""
    import numpy as np
    path = Path(path)
    if not path.is_file():
        raise BadInput(f"{path}: no such file")
    with open(path, newline="") as f:
        header = f.readline().strip()
        if header != TRACE_HEADER:
            raise BadInput(f"{path}:1: not a SIL trace (header must be {TRACE_HEADER!r})")
        try:
            data = np.loadtxt(f, delimiter=",", ndmin=2)
        except ValueError as exc:
            raise BadInput(f"{path}: bad number in trace ({exc})") from None
    names = TRACE_HEADER.split(",")
    if data.size == 0:
        data = np.zeros((0, len(names)))
    return {n: data[:, i] for i, n in enumerate(names)}


def trace_figures(cols, window: Window = Window()) -> dict:
    """Report figures of a SIL trace, with the log report's keys."""
    import numpy as np
    t, v, vd = cols["t"], cols["v"], cols["vd"]
    keep = t >= window.t_start_s - window.SLACK_S
    if window.edge_window_s > 0 and len(vd) > 1:
        edge_t = np.where(np.abs(np.diff(vd)) > window.edge_jump_m_per_s, t[1:], np.nan)
        last = np.concatenate([[np.nan], np.fmax.accumulate(edge_t)])
        near = (t - last) < window.edge_window_s - window.SLACK_S
        keep &= ~near
    nonfinite = {f"trace.{k}": int(np.count_nonzero(~np.isfinite(cols[k])))
                 for k in ("v", "vd", "u", "zhat", "z", "ahat")}
    keep &= np.isfinite(v) & np.isfinite(vd)
    e = (v - vd)[keep]
    zkeep = keep & np.isfinite(cols["z"]) & np.isfinite(cols["zhat"])
    u, a, zhat = (c[np.isfinite(c)] for c in (cols["u"], cols["ahat"], cols["zhat"]))
    out = {
        "tracking": {
            "rms_error_m_per_s": float(np.sqrt(np.mean(e * e))) if e.size else None,
            "max_error_m_per_s": float(np.max(np.abs(e))) if e.size else None,
            "samples": int(e.size),
        },
        "alpha_hat": {"min": float(a.min()) if a.size else None,
                      "max": float(a.max()) if a.size else None,
                      "final": float(a[-1]) if a.size else None},
        "force": {"min": float(u.min()) if u.size else None,
                  "max": float(u.max()) if u.size else None,
                  "max_abs_n": float(np.abs(u).max()) if u.size else None},
        "observer": {"zhat_min_m": float(zhat.min()) if zhat.size else None,
                     "zhat_max_m": float(zhat.max()) if zhat.size else None,
                     "z_rms_error_m": float(np.sqrt(np.mean(
                         (cols["z"] - cols["zhat"])[zkeep] ** 2)))
                     if np.any(zkeep) else None},
    }
    out["nonfinite"] = {k: n for k, n in nonfinite.items() if n}
    return out


def sil_dir_figures(path: Path, window: Optional[Window] = None) -> dict:
    """Figures of a SIL output folder: from summary.json's metrics where it
    has them (its own window), the rest from trace.csv."""
    path = Path(path)
    summary_path = path / "summary.json"
    trace_path = path / "trace.csv"
    if not summary_path.is_file() and not trace_path.is_file():
        raise BadInput(f"{path}: neither summary.json nor trace.csv in this folder")
    summary = {}
    if summary_path.is_file():
        try:
            summary = json.loads(summary_path.read_text())
        except ValueError as exc:
            raise BadInput(f"{summary_path}: not JSON ({exc})") from None
    metrics = summary.get("metrics", {})
    if window is None:
        window = Window(t_start_s=metrics.get("t_start_s", 0.0),
                        edge_window_s=0.0)
    out = trace_figures(read_trace(trace_path), window) if trace_path.is_file() else {
        "tracking": {}, "alpha_hat": {}, "force": {}, "observer": {}}
    if metrics:
        out["tracking"].update({"rms_error_m_per_s": metrics.get("rms_err_m_per_s"),
                                "max_error_m_per_s": metrics.get("max_err_m_per_s"),
                                "samples": metrics.get("window_samples")})
        out["alpha_hat"].update({"min": metrics.get("alpha_hat_min"),
                                 "max": metrics.get("alpha_hat_max"),
                                 "final": metrics.get("alpha_hat_final")})
        out["force"]["max_abs_n"] = metrics.get("max_abs_u_n")
        if "rms_z_err_m" in metrics:
            out["observer"]["z_rms_error_m"] = metrics["rms_z_err_m"]
    out["source"] = str(path)
    return out


def flatten(d: dict, prefix: str = "") -> dict:
    """{'a': {'b': 1}} -> {'a.b': 1}, numbers only (bools and lists left out)."""
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, key + "."))
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            out[key] = v
    return out


#: Settings and positions, not figures of the run: left out of comparisons.
NOT_FIGURES = ("node", "time_origin_s", "tracking.t_start_s", "tracking.edge_window_s",
               "tracking.max_error_t_s", "heartbeat.max_gap_t_s",
               "heartbeat.nominal_period_s", "bus.bitrate_bit_per_s", "bus.peak_window_s",
               "warnings")


def compare_figures(a: dict, b: dict) -> list[dict]:
    """Rows (key, a, b, b - a, b / a) over the numeric figures both have;
    ratio is None where a is 0."""
    fa, fb = flatten(a), flatten(b)
    rows = []
    for key in [k for k in fa if k in fb and k not in NOT_FIGURES]:
        x, y = fa[key], fb[key]
        diff = y - x
        ratio = y / x if x not in (0, 0.0) else None
        rows.append({"key": key, "a": x, "b": y, "diff": diff, "ratio": ratio})
    return rows
