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
    """Yield (message, location) for every frame of a log, streaming.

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
