"""Reading, decoding and writing epac CAN logs, one frame at a time.

Formats (chosen by the file name's suffix):

* ``.log`` / ``.log.gz`` -- candump -L text: ``(1700000000.123456) can0 028#0102...``
  (timestamps in s, ids in hex: 3 digits standard, 8 digits extended);
* ``.asc`` / ``.asc.gz`` -- Vector ASCII (timestamps in s after the trigger block);
* ``.blf``               -- Vector binary logging format.

Everything streams: a reader yields ``(can.Message, location)`` pairs and keeps
no list of frames, so memory stays flat however long the log. Parsing goes
through python-can's readers; for the text formats each line is checked first
(and python-can restarted after a line it still refuses), so that one corrupt
or truncated line costs a warning naming the file and line, not the rest of the
file.

Decoding is not done here: ``protocol.Decoder`` maps ids to DBC messages
for every command of epac-log.
"""

from __future__ import annotations

import binascii
import gzip
import io
import os
import re
import sys
import zlib
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Callable, Iterator, Optional

import can
import numpy as np
from can.io.asc import ASCReader, ASCWriter
from can.io.blf import BLFReader, BLFWriter
from can.io.canutils import CanutilsLogReader, CanutilsLogWriter

from .errors import BadInput

#: Files larger than this get a progress bar (when stderr is a terminal).
PROGRESS_MIN_BYTES = 4 * 1024 * 1024

#: How many warnings are printed in full before they are only counted.
WARN_PRINT_LIMIT = 20

TEXT_FORMATS = ("log", "asc")
ALL_SUFFIXES = (".log", ".log.gz", ".asc", ".asc.gz", ".blf")


# --------------------------------------------------------------------------
# warnings

@dataclass
class Warnings:
    """Collects warnings 'FILE:LINE: text'; prints the first few to stream."""

    stream: Optional[object] = field(default_factory=lambda: sys.stderr)
    limit: int = WARN_PRINT_LIMIT
    count: int = 0
    first: list = field(default_factory=list)

    def __call__(self, path, where: str, text: str) -> None:
        self.count += 1
        line = f"{path}:{where}: {text}" if where else f"{path}: {text}"
        if len(self.first) < self.limit:
            self.first.append(line)
            if self.stream is not None:
                print(f"epac-log: warning: {line}", file=self.stream)

    def summary(self) -> None:
        if self.stream is not None and self.count > self.limit:
            print(f"epac-log: {self.count - self.limit} more warnings not shown "
                  f"({self.count} in all)", file=self.stream)


# --------------------------------------------------------------------------
# format detection and the line filter

def log_format(path: os.PathLike) -> tuple[str, bool]:
    """('log'|'asc'|'blf', gzipped?) from the suffix; BadInput otherwise."""
    name = str(path).lower()
    gz = name.endswith(".gz")
    if gz:
        name = name[:-3]
    for fmt in ("log", "asc", "blf"):
        if name.endswith("." + fmt):
            if gz and fmt == "blf":
                break
            return fmt, gz
    raise BadInput(f"{path}: unknown log format (expected one of "
                   f"{', '.join(ALL_SUFFIXES)})")


_HEX = r"[0-9A-Fa-f]"
#: One candump -L line, strictly: classic data up to 8 bytes, FD up to 64,
#: remote frames 'R' with an optional dlc, optional direction flag R/T.
LOG_LINE = re.compile(
    rf"^\(\d+(?:\.\d+)?\)\s+\S+\s+(?:{_HEX}{{3}}|{_HEX}{{8}})#"
    rf"(?:R\d?|#{_HEX}(?:{_HEX}{_HEX}){{0,64}}|(?:{_HEX}{_HEX}){{0,8}})"
    r"(?:\s+[RrTt])?\s*$")

_ASC_TIME = re.compile(r"^\s*\d+\.\d+(\s|$)")
_ASC_CLASSIC = re.compile(
    rf"^\s*\d+\.\d+\s+\d+\s+{_HEX}+x?\s+(?:Rx|Tx)\s+(?P<rest>.*)$", re.IGNORECASE)

def _check_log_line(line: str) -> Optional[str]:
    """None if the candump line is well formed (or blank), else the reason."""
    if not line.strip():
        return None
    if LOG_LINE.match(line):
        return None
    return "malformed or truncated candump line"


def _check_asc_line(line: str) -> Optional[str]:
    """None if python-can may see the ASC line, else the reason.

    Header, comment and event lines pass; a classic frame line must carry as
    many data bytes as its DLC says; a bare timestamp is a truncated line.
    """
    m = _ASC_CLASSIC.match(line)
    if m:
        fields = m.group("rest").split()
        if not fields:
            return "truncated frame line"
        if fields[0].lower() == "r":
            return None
        if fields[0].lower() != "d" or len(fields) < 2:
            return "malformed frame line"
        try:
            dlc = int(fields[1], 16)
        except ValueError:
            return "malformed DLC"
        n = min(dlc, 8)
        data = fields[2:2 + n]
        if len(data) < n or not all(re.fullmatch(r"[0-9A-Fa-f]{1,2}", b) for b in data):
            return f"truncated frame line (DLC {dlc}, {len(data)} data bytes)"
        return None
    if _ASC_TIME.match(line) and len(line.split()) < 3:
        return "truncated line"
    return None


class _LineSource:
    """Iterator over a text file's lines that python-can reads from.

    It counts line numbers, moves the progress bar by bytes read, and holds
    back (with a warning) the lines ``check`` refuses. python-can closes its
    file at the end; ``close`` is therefore a no-op and the caller closes the
    real file.
    """

    def __init__(self, path, text, raw, check, warn, bar):
        self.path, self._text, self._raw = path, text, raw
        self._check, self._warn, self._bar = check, warn, bar
        self.lineno = 0
        self._pos = 0
        self.closed = False

    def __iter__(self):
        return self

    def __next__(self) -> str:
        while True:
            try:
                line = self._text.readline()
            except (EOFError, OSError, zlib.error, UnicodeDecodeError) as exc:
                self._warn(self.path, f"{self.lineno + 1}",
                           f"file ends early or is damaged ({exc}); rest skipped")
                raise StopIteration from None
            if not line:
                raise StopIteration
            self.lineno += 1
            if self._bar is not None and (self.lineno & 0xFFF) == 0:
                self._tick()
            reason = self._check(line)
            if reason is None:
                return line
            text = line.rstrip("\r\n")
            if len(text) > 60:
                text = text[:57] + "..."
            self._warn(self.path, f"{self.lineno}", f"{reason}: {text!r} (skipped)")

    def _tick(self) -> None:
        pos = self._raw.tell()
        self._bar.update(pos - self._pos)
        self._pos = pos

    def close(self) -> None:
        pass


def _progress_bar(path: Path, size: int, enabled: Optional[bool]):
    """A tqdm bar over the file's bytes, or None (not a TTY, small, --quiet)."""
    if enabled is None:
        enabled = sys.stderr.isatty() and size >= PROGRESS_MIN_BYTES
    if not enabled:
        return None
    from tqdm import tqdm
    return tqdm(total=size, unit="B", unit_scale=True, desc=path.name,
                file=sys.stderr, leave=False)


def read_frames(path: os.PathLike, warn: Optional[Callable] = None,
                progress: Optional[bool] = None) -> Iterator[tuple[can.Message, str]]:
    """_read_frames_raw on one clock: a log whose frames carry two clocks
    has the run's own clock moved onto the wall clock (clock_offset), as
    read_batches does."""
    warn = warn if warn is not None else Warnings()
    offset = _two_clock_offset(path, warn)
    for msg, where in _read_frames_raw(path, warn, progress):
        if offset is not None and msg.timestamp < SIM_CLOCK_MAX_S:
            msg.timestamp += offset
        yield msg, where


def _read_frames_raw(path: os.PathLike, warn: Optional[Callable] = None,
                     progress: Optional[bool] = None) -> Iterator[tuple[can.Message, str]]:
    """Yield (message, location) for every frame of a log, streaming, with
    the timestamps of the file.

    location is the line number ('N') for text logs, 'object N' for BLF. warn(path,
    where, text) receives each problem (default: a Warnings to stderr).
    progress: True/False forces the bar on/off; None = on for large files
    when stderr is a terminal.
    """
    path = Path(path)
    fmt, gz = log_format(path)
    if not path.is_file():
        raise BadInput(f"{path}: no such file")
    warn = warn if warn is not None else Warnings()
    size = path.stat().st_size
    bar = _progress_bar(path, size, progress)
    raw = open(path, "rb")
    try:
        if fmt == "blf":
            yield from _read_blf(path, raw, warn, bar)
        else:
            stream = gzip.GzipFile(fileobj=raw, mode="rb") if gz else raw
            text = io.TextIOWrapper(stream, encoding="ascii", errors="replace",
                                    newline=None)
            check = _check_log_line if fmt == "log" else _check_asc_line
            source = _LineSource(path, text, raw, check, warn, bar)
            yield from _read_text(path, fmt, source, warn)
    finally:
        if bar is not None:
            bar.update(max(0, size - bar.n))
            bar.close()
        raw.close()


def _read_text(path, fmt, source: _LineSource, warn) -> Iterator[tuple[can.Message, str]]:
    """python-can over the filtered lines; restarted after a refused line."""
    reader = CanutilsLogReader(source) if fmt == "log" else ASCReader(
        source, relative_timestamp=False)
    while True:
        try:
            for msg in reader:
                yield msg, str(source.lineno)
            return
        except (ValueError, IndexError, KeyError, TypeError) as exc:
            warn(path, f"{source.lineno}", f"cannot parse line ({exc}) (skipped)")
            if fmt == "log":
                reader = CanutilsLogReader(source)
            else:
                old = reader
                reader = ASCReader(source, base=old.base, relative_timestamp=False)
                reader.start_time = old.start_time
                reader.date = old.date
                reader.timestamps_format = old.timestamps_format
                reader._extract_header = lambda: None  # header already read


def _read_blf(path, raw, warn, bar) -> Iterator[tuple[can.Message, str]]:
    """python-can's BLF reader; a damaged object ends the file with a warning."""
    try:
        reader = BLFReader(raw)
    except Exception as exc:
        raise BadInput(f"{path}: not a readable BLF file ({exc})") from None
    n, last = 0, 0
    try:
        for msg in reader:
            n += 1
            if bar is not None and (n & 0xFFF) == 0:
                pos = raw.tell()
                bar.update(pos - last)
                last = pos
            yield msg, f"object {n}"
    except Exception as exc:  # BLFParseError, struct.error, zlib.error
        warn(path, f"byte {raw.tell()}",
             f"damaged BLF data after frame {n} ({type(exc).__name__}: {exc}); rest skipped")


# --------------------------------------------------------------------------
# batches: the same frames as read_frames, as numpy arrays

#: Frames per batch of read_batches: large enough that numpy's per-call cost
#: is small against the frames, small enough that the arrays of one batch
#: stay a few MiB.
BATCH_FRAMES = 16384
CAN_ERR_FLAG = 0x20000000      # candump: error frame flag in the id
CAN_ERR_BUSERROR = 0x00000080  # python-can reads an error frame when both are set


@dataclass
class FrameBatch:
    """Consecutive frames of a log as arrays (one element a frame).

    ``data`` is (n, 8), zero padded past ``dlc`` bytes (a CAN FD frame keeps
    its first 8 bytes and ``fd`` is set); a remote frame has its dlc and no
    data; an error frame has id 0, dlc 0 (as python-can reads it).
    ``where`` is the line number (text logs) or the object number (BLF).
    """

    t: np.ndarray          # float64 timestamps, s
    arb: np.ndarray        # uint32 arbitration ids
    ext: np.ndarray        # bool: 29-bit id
    rtr: np.ndarray        # bool: remote frame
    err: np.ndarray        # bool: error frame
    fd: np.ndarray         # bool: CAN FD frame
    dlc: np.ndarray        # int64 data length, bytes
    data: np.ndarray       # (n, 8) uint8
    where: np.ndarray      # int64 line or object numbers
    kind: str = "line"     # "line" or "object"

    def __len__(self) -> int:
        return int(self.t.size)

    def where_text(self, i: int) -> str:
        """'123' (a line) or 'object 123', as read_frames names places."""
        n = int(self.where[i])
        return str(n) if self.kind == "line" else f"object {n}"


_HEXVAL = np.full(256, 0, dtype=np.uint32)
for _i, _c in enumerate(b"0123456789abcdef"):
    _HEXVAL[_c] = _i
for _i, _c in enumerate(b"ABCDEF"):
    _HEXVAL[_c] = 10 + _i
_HEXNIB = _HEXVAL.astype(np.uint8)

#: A classic candump -L line, with groups (timestamp, id, remote flag,
#: remote dlc, data); the same lines LOG_LINE and python-can accept but CAN
#: FD ones, which go the slow way.
_FAST_LINE = re.compile(
    rb"^\((\d+(?:\.\d+)?)\)[ \t]+\S+[ \t]+([0-9A-Fa-f]{3}|[0-9A-Fa-f]{8})#"
    rb"(?:([Rr])(\d?)|((?:[0-9A-Fa-f]{2}){0,8}))(?:[ \t]+[RrTt])?[ \t\r]*$", re.M)
_FD_LINE = re.compile(
    rb"^\((\d+(?:\.\d+)?)\)[ \t]+\S+[ \t]+([0-9A-Fa-f]{3}|[0-9A-Fa-f]{8})##"
    rb"[0-9A-Fa-f]((?:[0-9A-Fa-f]{2}){0,64})(?:[ \t]+[RrTt])?[ \t\r]*$")


# --------------------------------------------------------------------------
# one clock for the whole log

#: A stamp at or after this is Unix time (2001-09-09) [s].
WALL_CLOCK_MIN_S = 1.0e9
#: A stamp below this is a run's own clock, counted from its start (about
#: three years) [s].
SIM_CLOCK_MAX_S = 1.0e8


def clock_offset(t: np.ndarray) -> Optional[float]:
    """The offset [s] that puts a log's run-clock stamps on its wall clock,
    or None when the log has one clock.

    A master on a bus whose server stamps the drive's frames with the
    simulation's clock writes its own frames with Unix time and the drive's
    with simulated time, in the order it saw them. That order bounds the
    offset: a wall-stamped frame w written between run-clock frames p and n
    has w - n <= offset <= w - p. The offset is the median of those
    intervals' midpoints (the one bound there is at either end)."""
    t = np.asarray(t, dtype=np.float64)
    sim = t < SIM_CLOCK_MAX_S
    wall = t >= WALL_CLOCK_MIN_S
    if not sim.any() or not wall.any():
        return None
    idx = np.arange(t.size)
    prev_i = np.maximum.accumulate(np.where(sim, idx, -1))
    next_i = np.minimum.accumulate(np.where(sim, idx, t.size)[::-1])[::-1]
    w = np.flatnonzero(wall)
    have_p = prev_i[w] >= 0
    have_n = next_i[w] < t.size
    hi = t[w] - t[np.clip(prev_i[w], 0, None)]
    lo = t[w] - t[np.clip(next_i[w], None, t.size - 1)]
    mid = np.where(have_p & have_n, 0.5 * (lo + hi), np.where(have_p, hi, lo))
    return float(np.median(mid))


def _two_clock_offset(path: os.PathLike, warn: Callable) -> Optional[float]:
    """clock_offset of the log at path when its first batch of frames holds
    both clocks (a master's log has its own frames among the first), with a
    warning that says so; None otherwise, without a second pass."""
    def quiet(*_args) -> None:
        return None

    first = next(iter(_read_batches_raw(path, warn=quiet)), None)
    if first is None or clock_offset(first.t) is None:
        return None
    t = np.concatenate([b.t for b in _read_batches_raw(path, warn=quiet)])
    offset = clock_offset(t)
    if offset is not None:
        warn(path, "", f"two clocks in one log (the drive's frames on the simulation's "
                       f"clock, the master's on the wall clock): the drive's moved by "
                       f"{offset:+.6f} s onto the wall clock, by the order the master "
                       "wrote them")
    return offset


def read_batches(path: os.PathLike, warn: Optional[Callable] = None,
                 progress: Optional[bool] = None,
                 size: Optional[int] = None) -> Iterator[FrameBatch]:
    """_read_batches_raw on one clock: a log whose frames carry two clocks
    has the run's own clock moved onto the wall clock (clock_offset), as
    read_frames does."""
    warn = warn if warn is not None else Warnings()
    offset = _two_clock_offset(path, warn)
    for batch in _read_batches_raw(path, warn, progress, size):
        if offset is not None:
            batch.t = np.where(batch.t < SIM_CLOCK_MAX_S, batch.t + offset, batch.t)
        yield batch


def _read_batches_raw(path: os.PathLike, warn: Optional[Callable] = None,
                      progress: Optional[bool] = None,
                      size: Optional[int] = None) -> Iterator[FrameBatch]:
    """Yield the frames of a log as FrameBatch arrays of up to ``size``
    frames (default BATCH_FRAMES), streaming (memory stays flat).

    The same frames, values and warnings as read_frames (tests check it):
    a candump .log is parsed a batch of lines at a time (one regular
    expression over the batch, numpy for the numbers; a batch with a line it
    does not take is read line by line, and a bad line warned about as in
    read_frames); .asc and .blf go through python-can's readers.
    """
    path = Path(path)
    fmt, gz = log_format(path)
    if not path.is_file():
        raise BadInput(f"{path}: no such file")
    warn = warn if warn is not None else Warnings()
    size = BATCH_FRAMES if size is None else int(size)
    if fmt != "log":
        yield from _batches_of_messages(_read_frames_raw(path, warn=warn, progress=progress),
                                        size, "object" if fmt == "blf" else "line")
        return
    nbytes = path.stat().st_size
    bar = _progress_bar(path, nbytes, progress)
    raw = open(path, "rb")
    try:
        stream = gzip.GzipFile(fileobj=raw, mode="rb") if gz else raw
        lineno = 0
        pos = 0
        for lines in _line_blocks(path, stream, gz, size, warn, lambda: lineno):
            batch = _parse_log_lines(path, lines, lineno, warn)
            lineno += len(lines)
            if bar is not None:
                now = raw.tell()
                bar.update(now - pos)
                pos = now
            if len(batch):
                yield batch
    finally:
        if bar is not None:
            bar.update(max(0, nbytes - bar.n))
            bar.close()
        raw.close()


def _line_blocks(path, stream, gz, size, warn, lineno) -> Iterator[list]:
    """Lists of up to ``size`` lines (bytes). A damaged or truncated gzip
    stream ends the file with a warning, as in read_frames; gzip is read a
    line at a time so that no line before the damage is lost."""
    if not gz:
        while True:
            lines = stream.readlines(size * 40)
            if not lines:
                return
            yield lines
    block: list = []
    while True:
        try:
            line = stream.readline()
        except (EOFError, OSError, zlib.error) as exc:
            if block:
                yield block
            warn(path, f"{lineno() + len(block) + 1}",
                 f"file ends early or is damaged ({exc}); rest skipped")
            return
        if not line:
            break
        block.append(line)
        if len(block) >= size:
            yield block
            block = []
    if block:
        yield block


_IS_DIGIT = np.zeros(256, dtype=bool)
_IS_DIGIT[list(b"0123456789")] = True
_IS_HEX = np.zeros(256, dtype=bool)
_IS_HEX[list(b"0123456789abcdefABCDEF")] = True
_IS_DIR = np.zeros(256, dtype=bool)
_IS_DIR[list(b"RrTt")] = True


def _token_spans(tokens: list) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(joined bytes as uint8, start, end) of a list of byte strings."""
    lens = np.fromiter(map(len, tokens), dtype=np.int64, count=len(tokens))
    end = np.cumsum(lens)
    return np.frombuffer(b"".join(tokens), dtype=np.uint8), end - lens, end


def _count_in(flags: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """How many True flags lie in [start, end) of each span."""
    cs = np.concatenate(([0], np.cumsum(flags, dtype=np.int64)))
    return cs[end] - cs[start]


def _parse_fast(chunk: bytes, lines: list, first_lineno: int) -> Optional[FrameBatch]:
    """The block as a FrameBatch when every line is a classic candump -L
    frame line with the same number of fields (3, or 4 with the direction)
    -- what LOG_LINE and python-can accept, checked with numpy on the whole
    block; None otherwise (the caller then goes line by line)."""
    n = len(lines)
    toks = chunk.split()
    if len(toks) not in (3 * n, 4 * n) or n == 0:
        return None
    k = len(toks) // n
    whole = np.frombuffer(chunk, dtype=np.uint8)
    newlines = np.flatnonzero(whole == ord("\n"))
    if newlines.size not in (n, n - 1):
        return None                                # a lone '\r' line break
    starts = np.concatenate(([0], newlines[:n - 1] + 1))
    if not np.all(whole[starts] == ord("(")):
        return None
    # (timestamp): digits with at most one inner dot
    buf, a, b = _token_spans(toks[0::k])
    a1, b1 = a + 1, b - 1
    if not (np.all(b1 - a1 >= 1) and np.all(buf[b - 1] == ord(")"))
            and np.all(_IS_DIGIT[buf[a1]]) and np.all(_IS_DIGIT[buf[b1 - 1]])):
        return None
    dots = _count_in(buf == ord("."), a1, b1)
    if np.any(dots > 1) or np.any(_count_in(_IS_DIGIT[buf], a1, b1) + dots != b1 - a1):
        return None
    t = np.array(b"".join(toks[0::k]).replace(b"(", b" ").replace(b")", b" ").split(),
                 dtype=np.float64)
    if k == 4:                                     # the direction flag
        dbuf, da, db = _token_spans(toks[3::4])
        if not (np.all(db - da == 1) and np.all(_IS_DIR[dbuf[da]])):
            return None
    # ID#DATA
    buf, a, b = _token_spans(toks[2::k])
    hashes = np.flatnonzero(buf == ord("#"))
    if hashes.size != n:
        return None                                # CAN FD (##) or no '#'
    idlen = hashes - a
    dlen_chars = b - hashes - 1
    if not np.all((idlen == 3) | (idlen == 8)):
        return None
    if not np.all(_count_in(_IS_HEX[buf], a, hashes) == idlen):
        return None
    first = buf[np.minimum(hashes + 1, buf.size - 1)]
    rtr = (dlen_chars > 0) & ((first == ord("R")) | (first == ord("r")))
    data_hex = _count_in(_IS_HEX[buf], hashes + 1, b)
    ok_data = (dlen_chars % 2 == 0) & (dlen_chars <= 16) & (data_hex == dlen_chars)
    ok_remote = rtr & ((dlen_chars == 1) | ((dlen_chars == 2)
                                             & _IS_DIGIT[buf[np.minimum(hashes + 2,
                                                                        buf.size - 1)]]))
    if not np.all(np.where(rtr, ok_remote, ok_data)):
        return None
    arb = np.zeros(n, dtype=np.uint32)
    for width in (3, 8):
        sel = np.flatnonzero(idlen == width)
        for col in range(width):
            arb[sel] = (arb[sel] << np.uint32(4)) | _HEXVAL[buf[a[sel] + col]]
    cols = np.arange(16, dtype=np.int32)
    idx = np.minimum(hashes[:, None].astype(np.int32) + 1 + cols, buf.size - 1)
    chars = np.where((cols < dlen_chars[:, None]) & ~rtr[:, None], buf[idx], np.uint8(48))
    nib = _HEXNIB[chars]
    data = (nib[:, 0::2] << np.uint8(4)) | nib[:, 1::2]
    dlc = np.where(rtr, 0, dlen_chars // 2).astype(np.int64)
    if rtr.any():
        digit = buf[np.minimum(hashes + 2, buf.size - 1)].astype(np.int64) - ord("0")
        dlc = np.where(rtr & (dlen_chars == 2), digit, dlc)
    ext = idlen > 3
    where = np.arange(first_lineno + 1, first_lineno + 1 + n, dtype=np.int64)
    return _candump_batch(t, arb, ext, rtr, np.zeros(n, dtype=bool), dlc, data, where)


def _parse_log_lines(path, lines: list, first_lineno: int, warn) -> FrameBatch:
    """One block of candump -L lines (bytes) as a FrameBatch."""
    fast = _parse_fast(b"".join(lines), lines, first_lineno)
    if fast is not None:
        return fast
    # the slow way: line by line, FD frames, blank and bad lines
    good, where, fd = [], [], []
    for k, line in enumerate(lines):
        m = _FAST_LINE.match(line)
        if m:
            good.append(tuple(g or b"" for g in m.groups()))
            where.append(first_lineno + 1 + k)
            fd.append(False)
            continue
        m = _FD_LINE.match(line)
        if m:
            ts, ident, data = m.groups()
            good.append((ts, ident, b"", b"", data))
            where.append(first_lineno + 1 + k)
            fd.append(True)
            continue
        if not line.strip():
            continue
        text = line.decode("ascii", "replace").rstrip("\r\n")
        if len(text) > 60:
            text = text[:57] + "..."
        warn(path, f"{first_lineno + 1 + k}",
             f"malformed or truncated candump line: {text!r} (skipped)")
    return _rows_to_batch(good, np.array(where, dtype=np.int64), np.array(fd, dtype=bool))


def _rows_to_batch(rows: list, where: np.ndarray, fd: np.ndarray) -> FrameBatch:
    n = len(rows)
    if n == 0:
        return _empty_batch()
    ts, ids, rflag, rdlc, datas = zip(*rows)
    t = np.array(ts, dtype=np.float64)
    idlen = np.fromiter(map(len, ids), dtype=np.int64, count=n)
    arb = np.zeros(n, dtype=np.uint32)
    for width in (3, 8):
        sel = np.flatnonzero(idlen == width)
        if sel.size:
            chars = np.frombuffer(b"".join(ids[i] for i in sel) if sel.size < n
                                  else b"".join(ids), dtype=np.uint8).reshape(-1, width)
            nib = _HEXVAL[chars]
            value = np.zeros(sel.size, dtype=np.uint32)
            for col in range(width):
                value = (value << np.uint32(4)) | nib[:, col]
            arb[sel] = value
    ext = idlen > 3
    dlen = np.fromiter(map(len, datas), dtype=np.int64, count=n) // 2
    if fd.any():
        datas = tuple(d[:16] for d in datas)
    padded = b"".join(d.ljust(16, b"0") for d in datas)
    data = np.frombuffer(binascii.unhexlify(padded), dtype=np.uint8).reshape(n, 8).copy()
    dlc = dlen.copy()
    rtr = np.zeros(n, dtype=bool)
    if any(rflag):
        rtr = np.fromiter((bool(f) for f in rflag), dtype=bool, count=n)
        rd = np.fromiter((int(x) if x else 0 for x in rdlc), dtype=np.int64, count=n)
        dlc[rtr] = rd[rtr]
    return _candump_batch(t, arb, ext, rtr, fd, dlc, data, where)


def _candump_batch(t, arb, ext, rtr, fd, dlc, data, where) -> FrameBatch:
    """The batch of parsed candump ids: an id with CAN_ERR_FLAG and
    CAN_ERR_BUSERROR is an error frame (id 0, no data), as python-can reads
    it; the other ids lose candump's flag bits."""
    err = ((arb & np.uint32(CAN_ERR_FLAG)) != 0) & ((arb & np.uint32(CAN_ERR_BUSERROR)) != 0)
    arb &= np.uint32(0x1FFFFFFF)
    if err.any():
        arb[err] = 0
        dlc[err] = 0
        data[err] = 0
        ext[err] = True            # python-can's Message default
        rtr[err] = False
    return FrameBatch(t, arb, ext, rtr, err, fd, dlc, data, where)


def _empty_batch(kind: str = "line") -> FrameBatch:
    z = np.zeros(0)
    return FrameBatch(z, z.astype(np.uint32), z.astype(bool), z.astype(bool), z.astype(bool),
                      z.astype(bool), z.astype(np.int64), np.zeros((0, 8), dtype=np.uint8),
                      z.astype(np.int64), kind)


def _batches_of_messages(frames, size: int, kind: str) -> Iterator[FrameBatch]:
    """(can.Message, location) pairs gathered into FrameBatch arrays."""
    cols: dict = {k: [] for k in ("t", "arb", "ext", "rtr", "err", "fd", "dlc", "data",
                                  "where")}
    for msg, where in frames:
        cols["t"].append(msg.timestamp)
        cols["arb"].append(msg.arbitration_id)
        cols["ext"].append(msg.is_extended_id)
        cols["rtr"].append(msg.is_remote_frame)
        cols["err"].append(msg.is_error_frame)
        cols["fd"].append(msg.is_fd)
        cols["dlc"].append(msg.dlc if msg.is_remote_frame else min(len(msg.data), 64))
        cols["data"].append(bytes(msg.data[:8]).ljust(8, b"\0"))
        cols["where"].append(int(where.split()[-1]))
        if len(cols["t"]) >= size:
            yield _columns_to_batch(cols, kind)
            cols = {k: [] for k in cols}
    if cols["t"]:
        yield _columns_to_batch(cols, kind)


def _columns_to_batch(cols: dict, kind: str) -> FrameBatch:
    n = len(cols["t"])
    return FrameBatch(np.array(cols["t"], dtype=np.float64),
                      np.array(cols["arb"], dtype=np.uint32),
                      np.array(cols["ext"], dtype=bool), np.array(cols["rtr"], dtype=bool),
                      np.array(cols["err"], dtype=bool), np.array(cols["fd"], dtype=bool),
                      np.array(cols["dlc"], dtype=np.int64),
                      np.frombuffer(b"".join(cols["data"]), dtype=np.uint8).reshape(n, 8).copy(),
                      np.array(cols["where"], dtype=np.int64), kind)


# --------------------------------------------------------------------------
# writing (convert)

def open_writer(path: os.PathLike):
    """A python-can writer for .log, .log.gz, .asc or .blf."""
    path = Path(path)
    fmt, gz = log_format(path)
    if gz and fmt != "log":
        raise BadInput(f"{path}: only .log may be written gzipped")
    if not path.parent.exists():
        raise BadInput(f"{path}: folder {path.parent} does not exist")
    if gz:
        return CanutilsLogWriter(gzip.open(path, "wt", encoding="ascii"))
    if fmt == "log":
        return CanutilsLogWriter(path)
    if fmt == "asc":
        return ASCWriter(path)
    return BLFWriter(path)


def _prime_writer(writer, first_timestamp: float) -> None:
    """Set the writer's time origin so that timestamps survive the format.

    ASC stores times relative to a header date with millisecond resolution
    (python-can writes the milliseconds without zero padding), so the origin
    is put on the whole second before the first frame. BLF stores its origin
    as a calendar date that python-can leaves empty before 1990; for such
    (simulation) times the origin is 0.
    """
    if isinstance(writer, ASCWriter):
        start = float(int(first_timestamp)) if first_timestamp >= 0 else 0.0
        writer.started = writer.last_timestamp = start
        date = writer._format_header_datetime(datetime.fromtimestamp(start))
        writer.file.write(f"Begin Triggerblock {date}\n")
        writer.header_written = True
        writer.log_event("Start of measurement", start)
    elif isinstance(writer, BLFWriter):
        if first_timestamp < 631152000:
            writer.start_timestamp = 0.0
        else:
            writer.start_timestamp = int(first_timestamp * 1000) / 1000


def convert(src: os.PathLike, dst: os.PathLike, warn=None,
            progress: Optional[bool] = None) -> int:
    """Copy every frame of src into dst (format by suffix); returns the count."""
    if Path(src).resolve() == Path(dst).resolve():
        raise BadInput(f"{dst}: output is the input file")
    frames = read_frames(src, warn=warn, progress=progress)
    writer = open_writer(dst)
    n = 0
    try:
        for msg, _ in frames:
            if n == 0:
                _prime_writer(writer, msg.timestamp or 0.0)
            writer.on_message_received(msg)
            n += 1
    finally:
        writer.stop()
    return n
