"""The numbers behind `epac-log report` and `compare`.

* CAN 2.0 frame length in bits with bit stuffing (counted on the frame's real
  bits, CRC included, or the worst case), for numpy batches of frames
  (``frame_bits_array``, the one place it is computed); bus load at a
  bitrate;
* running statistics (Welford, and combined over arrays) for inter-arrival
  times;
* the window of the tracking figures (``Window``), and the report's figures
  from a SIL trace.csv or output folder; comparison of two runs.

The report of a log itself is ``logreport.LogReport``.

Units: time s, velocity m/s, force N, bristle deflection m, alpha
dimensionless, bitrate bit/s, load percent.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np

from .errors import BadInput
from .protocol import STATE_ENABLED

# --------------------------------------------------------------------------
# bus bits: the length of each frame on the wire, for numpy batches of frames

CRC15_POLY = 0x4599
#: Bits after the CRC that are never stuffed: CRC delimiter, ACK slot, ACK
#: delimiter, 7 EOF bits, 3 intermission (IFS) bits.
TRAILER_BITS = 1 + 1 + 1 + 7 + 3
STUFFING_MODES = ("count", "worst", "none")


def _crc15_table() -> np.ndarray:
    """CRC-15/CAN of each byte fed MSB first into a zero register."""
    table = []
    for byte in range(256):
        reg = byte << 7
        for _ in range(8):
            reg = ((reg << 1) ^ CRC15_POLY) if reg & 0x4000 else (reg << 1)
            reg &= 0x7FFF
        table.append(reg)
    return np.array(table, dtype=np.int64)


_CRC15_TABLE = _crc15_table()

#: States of the stuffing rule: (last level, run length 1..4), and the start.
_STUFF_STATES = [(lvl, run) for lvl in (0, 1) for run in (1, 2, 3, 4)] + [(-1, 0)]
_STUFF_START = len(_STUFF_STATES) - 1


def _stuff_tables() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The stuffing rule as a state machine: after five equal bits the
    transmitter inserts one of the opposite level, which starts the next run
    (a stuff bit never changes the bits that follow, only the state).

    Returns (count, next state) per state and bit, and the same per state
    and byte (MSB first), the byte's eight bit steps composed."""
    index = {st: i for i, st in enumerate(_STUFF_STATES)}
    bit_count = np.zeros((len(_STUFF_STATES), 2), dtype=np.int64)
    bit_next = np.zeros_like(bit_count)
    for i, (last, run) in enumerate(_STUFF_STATES):
        for bit in (0, 1):
            run_after = run + 1 if bit == last else 1
            if run_after == 5:
                bit_count[i, bit], bit_next[i, bit] = 1, index[(1 - bit, 1)]
            else:
                bit_next[i, bit] = index[(bit, run_after)]
    state = np.repeat(np.arange(len(_STUFF_STATES)), 256)
    byte = np.tile(np.arange(256), len(_STUFF_STATES))
    count = np.zeros_like(state)
    for i in range(7, -1, -1):
        b = (byte >> i) & 1
        count += bit_count[state, b]
        state = bit_next[state, b]
    shape = (len(_STUFF_STATES), 256)
    return bit_count, bit_next, count.reshape(shape), state.reshape(shape)


_STUFF_BIT_COUNT, _STUFF_BIT_NEXT, _STUFF_BYTE_COUNT, _STUFF_BYTE_NEXT = _stuff_tables()


def _bits_msb(values: np.ndarray, width: int) -> np.ndarray:
    """(n, width) 0/1 matrix of the low ``width`` bits of each value, MSB first."""
    shifts = np.arange(width - 1, -1, -1, dtype=np.int64)
    return ((values.astype(np.int64)[:, None] >> shifts) & 1).astype(np.uint8)


def crc15_rows(bits: np.ndarray) -> np.ndarray:
    """CRC-15/CAN (poly 0x4599, init 0) of each row of a 0/1 matrix, MSB
    first: zero bits put in front do not change a CRC with a zero start, so
    the rows are padded to whole bytes and fed through a byte table."""
    n, length = bits.shape
    pad = (-length) % 8
    packed = np.packbits(np.concatenate((np.zeros((n, pad), dtype=np.uint8), bits), axis=1),
                         axis=1).astype(np.int64)
    crc = np.zeros(n, dtype=np.int64)
    for col in range(packed.shape[1]):
        crc = ((crc << 8) & 0x7FFF) ^ _CRC15_TABLE[((crc >> 7) ^ packed[:, col]) & 0xFF]
    return crc


def stuff_count_rows(bits: np.ndarray) -> np.ndarray:
    """Stuff bits a transmitter inserts into each row of a 0/1 matrix: the
    leading len % 8 bits through the state machine one at a time, the rest
    a byte at a time."""
    n, length = bits.shape
    lead = length % 8
    state = np.full(n, _STUFF_START, dtype=np.int64)
    count = np.zeros(n, dtype=np.int64)
    for col in range(lead):
        b = bits[:, col].astype(np.int64)
        count += _STUFF_BIT_COUNT[state, b]
        state = _STUFF_BIT_NEXT[state, b]
    packed = np.packbits(bits[:, lead:], axis=1).astype(np.int64)
    for col in range(packed.shape[1]):
        byte = packed[:, col]
        count += _STUFF_BYTE_COUNT[state, byte]
        state = _STUFF_BYTE_NEXT[state, byte]
    return count


def _head_bits(arb: np.ndarray, rtr: np.ndarray, dlc: np.ndarray, is_ext: bool) -> np.ndarray:
    """The bits from SOF to the end of the DLC of frames of one id width,
    as transmitted before stuffing (dominant = 0): 11-bit SOF, ID(11), RTR,
    IDE=0, r0, DLC(4); 29-bit SOF, ID(28..18), SRR=1, IDE=1, ID(17..0), RTR,
    r1, r0, DLC(4)."""
    zero = np.zeros((arb.size, 1), dtype=np.uint8)
    one = zero + 1
    r = rtr.astype(np.uint8)[:, None]
    if is_ext:
        parts = [zero, _bits_msb(arb >> 18, 11), one, one, _bits_msb(arb & 0x3FFFF, 18),
                 r, zero, zero, _bits_msb(dlc, 4)]
    else:
        parts = [zero, _bits_msb(arb & 0x7FF, 11), r, zero, zero, _bits_msb(dlc, 4)]
    return np.concatenate(parts, axis=1)


def frame_bits_array(arb, ext, rtr, dlc, data, stuffing: str = "count"
                     ) -> tuple[np.ndarray, np.ndarray]:
    """(total bits on the wire incl. IFS, of which stuff bits) of each frame
    of CAN 2.0 arrays: ids, 29-bit flags, remote flags, DLC, (n, 8) data.

    Unstuffed length: 47 + 8 n bits (11-bit id) or 67 + 8 n (29-bit), n =
    min(DLC, 8) data bytes (0 for a remote frame). stuffing: 'count' the
    stuff bits of each frame's real bits SOF..CRC (its CRC-15 computed),
    'worst' = floor((L - 1) / 4) for L stuffable bits, 'none'. (The tests
    check 'count' against a bit-by-bit transmitter.)"""
    ext = np.asarray(ext, dtype=bool)
    rtr = np.asarray(rtr, dtype=bool)
    dlc = np.asarray(dlc, dtype=np.int64)
    nbytes = np.where(rtr, 0, np.minimum(dlc, 8))
    stuffable = np.where(ext, 54, 34) + 8 * nbytes
    if stuffing == "none":
        stuff = np.zeros(len(dlc), dtype=np.int64)
    elif stuffing == "worst":
        stuff = (stuffable - 1) // 4
    else:
        stuff = np.zeros(len(dlc), dtype=np.int64)
        arb = np.asarray(arb, dtype=np.int64)
        for is_ext in (False, True):
            for nb in range(9):
                sel = np.flatnonzero((ext == is_ext) & (nbytes == nb))
                if sel.size == 0:
                    continue
                bits = _head_bits(arb[sel], rtr[sel], dlc[sel] & 0xF, is_ext)
                if nb:
                    bits = np.concatenate(
                        (bits, np.unpackbits(np.asarray(data, dtype=np.uint8)[sel, :nb],
                                             axis=1)), axis=1)
                crc = crc15_rows(bits)
                stuff[sel] = stuff_count_rows(np.concatenate((bits, _bits_msb(crc, 15)),
                                                             axis=1))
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
    origin_t: Optional[float] = None          # windows count from the first frame
    window_bits: dict = field(default_factory=dict)

    def add_batch(self, batch) -> None:
        """All frames of a logio.FrameBatch (error frames only span time)."""
        if len(batch) == 0:
            return
        t = batch.t
        if self.origin_t is None:
            self.origin_t = float(t[0])
        lo, hi = float(np.min(t)), float(np.max(t))
        self.first_t = lo if self.first_t is None else min(self.first_t, lo)
        self.last_t = hi if self.last_t is None else max(self.last_t, hi)
        ok = ~batch.err
        self.error_frames += int(np.count_nonzero(batch.err))
        if not ok.any():
            return
        bits, stuff = frame_bits_array(batch.arb[ok], batch.ext[ok], batch.rtr[ok],
                                       batch.dlc[ok], batch.data[ok], self.stuffing)
        self.frames += int(bits.size)
        self.bits += int(np.sum(bits))
        self.stuff_bits += int(np.sum(stuff))
        index = np.floor((t[ok] - self.origin_t) / self.window_s).astype(np.int64)
        base = int(index.min())
        sums = np.bincount(index - base, weights=bits)
        for k in np.flatnonzero(sums):
            key = base + int(k)
            self.window_bits[key] = self.window_bits.get(key, 0) + int(sums[k])

    def result(self) -> dict:
        span = (self.last_t - self.first_t) if self.first_t is not None else 0.0
        load = 100.0 * self.bits / (self.bitrate * span) if span > 0 else None
        full = span >= self.window_s
        peak_bits = max(self.window_bits.values(), default=0)
        peak = (100.0 * peak_bits / (self.bitrate * self.window_s) if full else load)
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
    """Count, mean, std, min and max of a stream of numbers, fed one at a
    time (Welford) or in arrays (Chan et al.'s pairwise combination)."""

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

    def add_many(self, xs: np.ndarray) -> None:
        xs = np.asarray(xs, dtype=np.float64)
        k = xs.size
        if k == 0:
            return
        mean_b = float(np.mean(xs))
        m2_b = float(np.sum((xs - mean_b) ** 2))
        n = self.n + k
        delta = mean_b - self.mean
        self.mean += delta * k / n
        self.m2 += m2_b + delta * delta * self.n * k / n
        self.n = n
        self.min = min(self.min, float(np.min(xs)))
        self.max = max(self.max, float(np.max(xs)))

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

    def add_times(self, ts: np.ndarray) -> None:
        """Arrival times of this id, in log order."""
        if ts.size == 0:
            return
        if self.last_t is not None:
            self.dt.add_many(np.diff(np.concatenate(([self.last_t], ts))))
        else:
            self.first_t = float(ts[0])
            self.dt.add_many(np.diff(ts))
        self.last_t = float(ts[-1])
        self.count += int(ts.size)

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
# the window of the tracking figures

@dataclass
class Window:
    """Which tracking samples count: t_start_s <= t <= t_end_s (time after
    the origin), not within edge_window_s after a step of v_d larger than
    edge_jump_m_per_s between consecutive samples, not in any of the
    ``exclude`` intervals (a, b): a <= t < b, and (logs only) while the
    drive's State at the sample is one of ``states`` (None: any state, also
    where it is unknown). The default is OperationEnabled only: Stopping
    (a stop ramp, protocol 4) no longer tracks v_d. ``state_source`` is
    where a log's states may come from (logstate.STATE_SOURCE_MODES)."""

    t_start_s: float = 0.0
    edge_window_s: float = 0.0
    edge_jump_m_per_s: float = 2.0
    t_end_s: float = math.inf
    states: Optional[tuple] = (STATE_ENABLED,)
    exclude: tuple = ()
    state_source: str = "auto"

    #: slack on window edges, as in the SIL's metrics (tick times n dt).
    SLACK_S = 1e-9

    def excluded(self, t: np.ndarray) -> np.ndarray:
        """True for the times inside one of the ``exclude`` intervals."""
        t = np.asarray(t, dtype=np.float64)
        out = np.zeros(t.shape, dtype=bool)
        for a, b in self.exclude:
            out |= (t >= a - self.SLACK_S) & (t < b - self.SLACK_S)
        return out


# --------------------------------------------------------------------------
# SIL outputs

#: the header epac-sil writes (sil_trace_header)
TRACE_HEADER = "t,vd,vd_dot,v,u,z,zhat,vhat,alpha,ahat,x_m"
#: the columns a SIL trace must have; the reader goes by name, so a trace
#: without x_m (an older one) or with more columns is read as well
TRACE_REQUIRED = ("t", "vd", "vd_dot", "v", "u", "z", "zhat", "vhat", "alpha", "ahat")


def read_trace(path: Path):
    """Columns of a SIL trace.csv as a dict of numpy arrays (SI units), by
    the names of its header line (TRACE_REQUIRED at least)."""
    import numpy as np
    path = Path(path)
    if not path.is_file():
        raise BadInput(f"{path}: no such file")
    with open(path, newline="") as f:
        names = f.readline().strip().split(",")
        missing = [n for n in TRACE_REQUIRED if n not in names]
        if missing or len(set(names)) != len(names):
            raise BadInput(f"{path}:1: not a SIL trace (the header must name the columns "
                           f"{','.join(TRACE_REQUIRED)}, once each; missing: "
                           f"{','.join(missing) or 'none'})")
        try:
            data = np.loadtxt(f, delimiter=",", ndmin=2)
        except ValueError as exc:
            raise BadInput(f"{path}: bad number in trace ({exc})") from None
    if data.size == 0:
        data = np.zeros((0, len(names)))
    if data.shape[1] != len(names):
        raise BadInput(f"{path}: {data.shape[1]} columns in the rows, {len(names)} in the header")
    return {n: data[:, i] for i, n in enumerate(names)}


def trace_figures(cols, window: Window = Window()) -> dict:
    """Report figures of a SIL trace, with the log report's keys."""
    import numpy as np
    t, v, vd = cols["t"], cols["v"], cols["vd"]
    keep = (t >= window.t_start_s - window.SLACK_S) & (t <= window.t_end_s + window.SLACK_S)
    keep &= ~window.excluded(t)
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
