"""The epac CAN protocol, as a small layer over cantools and the DBC.

The DBC (firmware/protocol/epac.dbc) is the protocol: CAN 2.0A, 11-bit ids,
frame id = node_id << 5 | cmd_id, node ids 1..62, 63 = broadcast. The DBC
holds node 1's ids (0x20 | cmd_id) and the broadcast Command (0x7E0); this
module maps them to any node. Nothing here touches a bus: it turns names and
values into ``can.Message`` objects and back, counts Seq gaps, and generates
the SIL's desired-velocity scenarios, so the master tool and the log tools
share one implementation.

Reusable pieces:

* ``find_dbc`` / ``Protocol`` -- locate and load the DBC; ``frame_id``,
  ``split_id``, ``encode``, ``decode`` and the value-table names
  (``state_name``, ``fault_name``, ``status_name``, ``param_id``...).
* ``SeqTracker`` -- gap counting on a modulo-256 sample counter.
* ``parse_scenario`` -- ``sine[:AMP[:OMEGA]]``, ``square[:AMP[:PERIOD]]``,
  ``step[:AMP[:T0]]``, ``file:PATH``, evaluated exactly like
  sil/sil_scenario.c.
"""

from __future__ import annotations

import bisect
import dataclasses
import math
import os
import pathlib
from typing import Any, Callable, NamedTuple

import can
import cantools

#: Where the DBC lives inside the repository.
DBC_RELATIVE = pathlib.Path("firmware") / "protocol" / "epac.dbc"
#: Environment variable that overrides the DBC location (like --dbc).
DBC_ENV = "EPAC_DBC"

NODE_MIN = 1           # lowest drive node id
NODE_MAX = 62          # highest drive node id
BROADCAST_NODE = 63    # node id of the broadcast Command (id 0x7E0)
CMD_MASK = 0x1F        # low 5 bits of a frame id: the command id
NODE_SHIFT = 5         # frame id = node << NODE_SHIFT | cmd

SEQ_MODULO = 256       # telemetry Seq and heartbeat Counter wrap here

TELEMETRY_NAMES = ("TelemetryA", "TelemetryB", "TelemetryC")


class ProtocolError(Exception):
    """A frame or a name that does not fit the protocol."""


def find_dbc(path: str | os.PathLike | None = None) -> pathlib.Path:
    """The DBC file to use.

    Order: ``path`` (the --dbc option) if given, then $EPAC_DBC, then
    firmware/protocol/epac.dbc in the repository that holds this package
    (tools/epac_tools/ -> ../../), then the same relative path searched
    upwards from the current directory. Raises FileNotFoundError naming
    every place tried.
    """
    if path is not None:
        p = pathlib.Path(path)
        if not p.is_file():
            raise FileNotFoundError(f"{p}: DBC file not found")
        return p
    tried = []
    env = os.environ.get(DBC_ENV)
    if env:
        p = pathlib.Path(env)
        if p.is_file():
            return p
        tried.append(f"{p} (${DBC_ENV})")
    here = pathlib.Path(__file__).resolve().parent
    candidates = [parent / DBC_RELATIVE for parent in here.parents]
    candidates += [parent / DBC_RELATIVE
                   for parent in [pathlib.Path.cwd(), *pathlib.Path.cwd().parents]]
    for p in candidates:
        if p.is_file():
            return p
        tried.append(str(p))
    raise FileNotFoundError("epac.dbc not found (give --dbc PATH); tried: "
                            + ", ".join(dict.fromkeys(tried)))


class Decoded(NamedTuple):
    """One received frame, decoded."""

    name: str                 # DBC message name, e.g. "Heartbeat"
    node: int                 # node id (1..62, 63 for the broadcast)
    signals: dict[str, Any]   # signal name -> value (raw ints for choices)
    timestamp: float          # the frame's timestamp, s


class Protocol:
    """The DBC, mapped to every node id.

    ``encode`` and ``decode`` work with plain dicts of signal values (SI
    units, value-table signals as their integer codes).
    """

    def __init__(self, dbc: str | os.PathLike | None = None):
        self.path = find_dbc(dbc)
        try:
            self.db = cantools.database.load_file(str(self.path))
        except Exception as exc:  # cantools raises several parse errors
            raise ProtocolError(f"{self.path}: cannot load DBC: {exc}") from None
        self._by_cmd: dict[int, Any] = {}
        self._broadcast = None
        for msg in self.db.messages:
            node, cmd = split_id(msg.frame_id)
            if node == BROADCAST_NODE:
                self._broadcast = msg
            elif node == 1:
                self._by_cmd[cmd] = msg
            else:
                raise ProtocolError(f"{self.path}: message {msg.name} has id "
                                    f"0x{msg.frame_id:X}, neither node 1 nor "
                                    "the broadcast")
        self._by_name = {m.name: m for m in self.db.messages}
        self.param_ids: dict[str, int] = {
            str(name): int(pid) for pid, name in
            self.choices("ParamRead", "ParamId").items()}
        self.param_names: dict[int, str] = {v: k for k, v in
                                            self.param_ids.items()}

    # -- ids ------------------------------------------------------------
    def cmd_id(self, name: str) -> int:
        """Command id (low 5 bits) of DBC message ``name``."""
        return self.message(name).frame_id & CMD_MASK

    def frame_id(self, name: str, node: int) -> int:
        """Frame id of message ``name`` for ``node``: node << 5 | cmd_id.

        ``Command`` to node 63 is the broadcast (CommandBroadcast, 0x7E0).
        """
        check_node(node, allow_broadcast=name in ("Command",
                                                  "CommandBroadcast"))
        if name == "CommandBroadcast":
            node = BROADCAST_NODE
        return node << NODE_SHIFT | self.cmd_id(name)

    def message(self, name: str):
        """The cantools message called ``name``."""
        try:
            return self._by_name[name]
        except KeyError:
            raise ProtocolError(f"no message {name!r} in {self.path}") from None

    def message_for_id(self, frame_id: int):
        """The cantools message of a frame id of any node, or None."""
        node, cmd = split_id(frame_id)
        if node == BROADCAST_NODE:
            if self._broadcast is not None and \
                    cmd == self._broadcast.frame_id & CMD_MASK:
                return self._broadcast
            return None
        if NODE_MIN <= node <= NODE_MAX:
            return self._by_cmd.get(cmd)
        return None

    # -- frames ---------------------------------------------------------
    def encode(self, name: str, node: int, signals: dict[str, Any] | None
               = None) -> can.Message:
        """A ``can.Message`` for message ``name`` to/from ``node``.

        ``signals`` maps signal names to values (SI units; choices as ints
        or their names). Values out of the DBC's range raise ProtocolError.
        """
        if name == "Command" and node == BROADCAST_NODE:
            name = "CommandBroadcast"
        msg = self.message(name)
        try:
            data = msg.encode(signals or {}, strict=True)
        except Exception as exc:
            raise ProtocolError(f"{name}: cannot encode {signals}: {exc}") \
                from None
        return can.Message(arbitration_id=self.frame_id(name, node),
                           is_extended_id=False, data=data)

    def decode(self, msg: can.Message) -> Decoded | None:
        """Decode a received frame; None when it is not an epac frame.

        Raises ProtocolError when the id is an epac id but the payload does
        not decode (wrong length).
        """
        if msg.is_extended_id or msg.is_error_frame or msg.is_remote_frame:
            return None
        spec = self.message_for_id(msg.arbitration_id)
        if spec is None:
            return None
        try:
            values = spec.decode(bytes(msg.data), decode_choices=False)
        except Exception as exc:
            raise ProtocolError(f"{spec.name} (id 0x{msg.arbitration_id:03X})"
                                f": cannot decode {bytes(msg.data).hex()}: "
                                f"{exc}") from None
        node = msg.arbitration_id >> NODE_SHIFT
        return Decoded(spec.name, node, dict(values), float(msg.timestamp))

    # -- value tables ---------------------------------------------------
    def choices(self, message: str, signal: str) -> dict[int, str]:
        """Value table of one signal, code -> name."""
        sig = self.message(message).get_signal_by_name(signal)
        return {int(k): str(v) for k, v in (sig.choices or {}).items()}

    def _choice(self, message: str, signal: str, code: int) -> str:
        return self.choices(message, signal).get(int(code), f"?{int(code)}")

    def state_name(self, code: int) -> str:
        """Heartbeat State code -> name (e.g. 3 -> "Fault")."""
        return self._choice("Heartbeat", "State", code)

    def fault_name(self, code: int) -> str:
        """Heartbeat FaultCode code -> name (e.g. 1 -> "Watchdog")."""
        return self._choice("Heartbeat", "FaultCode", code)

    def status_name(self, code: int) -> str:
        """ParamResponse Status code -> name (e.g. 3 -> "RefusedInState")."""
        return self._choice("ParamResponse", "Status", code)

    def command_code(self, name: str) -> int:
        """Command name ("Enable", ...) -> code."""
        for code, text in self.choices("Command", "Command").items():
            if text == name:
                return code
        raise ProtocolError(f"unknown command {name!r}")

    def code_of(self, message: str, signal: str, name: str) -> int:
        """Value-table name -> code for any signal."""
        for code, text in self.choices(message, signal).items():
            if text == name:
                return code
        raise ProtocolError(f"{message}.{signal}: no value {name!r}")

    def param_id(self, text: str | int) -> int:
        """A parameter given by name ("sigma0") or number ("2", "0x21")."""
        if isinstance(text, int):
            return text
        if text in self.param_ids:
            return self.param_ids[text]
        try:
            pid = int(text, 0)
        except ValueError:
            raise ProtocolError(
                f"unknown parameter {text!r} (known: "
                + " ".join(self.param_ids) + ")") from None
        if not 1 <= pid <= 255:
            raise ProtocolError(f"parameter id {pid} out of range 1..255")
        return pid

    def param_label(self, pid: int) -> str:
        """'sigma0' for a known id, 'id 99' otherwise."""
        return self.param_names.get(int(pid), f"id {int(pid)}")


def split_id(frame_id: int) -> tuple[int, int]:
    """(node_id, cmd_id) of an 11-bit frame id."""
    return frame_id >> NODE_SHIFT, frame_id & CMD_MASK


def check_node(node: int, allow_broadcast: bool = False) -> None:
    """Raise ProtocolError unless ``node`` is 1..62 (or 63 if allowed)."""
    top = BROADCAST_NODE if allow_broadcast else NODE_MAX
    if not NODE_MIN <= int(node) <= top:
        raise ProtocolError(f"node id {node} out of range {NODE_MIN}..{top}")


# ---------------------------------------------------------------------------
# Sequence counters

@dataclasses.dataclass(frozen=True)
class SeqGap:
    """One hole in a modulo-256 counter."""

    index: int          # how many values had been seen before the gap
    before: int         # last value before the gap
    after: int          # first value after the gap
    missing: int        # values skipped
    timestamp: float    # time of the frame after the gap, s (nan if unknown)


def samples_between(delta_seq: int, dt: float, period: float, modulo: int = SEQ_MODULO) -> int:
    """Number of sample steps between two frames whose counters differ by
    delta_seq (mod modulo) and whose times differ by dt: the n = delta + k
    modulo, k >= 0, closest to dt / period (so 256 lost frames are not taken
    for none).  Without a usable period or dt, the counter difference alone
    (a whole wrap for a difference of 0)."""
    d = delta_seq % modulo
    if not (period and period > 0 and math.isfinite(dt)) or dt <= 0:
        return d if d else modulo
    k = max(0, round((dt / period - d) / modulo))
    n = d + k * modulo
    return n if n else modulo


class SeqTracker:
    """Counts gaps in a counter that steps by 1 modulo ``modulo``.

    ``update(value, t)`` once per frame in arrival order. A repeated value
    counts as a duplicate, not a gap. With ``period_s`` (expected time per
    step) and timestamps, gaps longer than the modulo are resolved from the
    elapsed time (the step count congruent to the counter difference that is
    nearest to elapsed / period); without them a gap is at most modulo - 1.
    Only the first ``keep`` gaps are stored (all are counted).
    """

    def __init__(self, modulo: int = SEQ_MODULO, period_s: float | None = None,
                 keep: int = 1000):
        self.modulo = int(modulo)
        self.period_s = period_s
        self.keep = keep
        self.count = 0            # values seen
        self.duplicates = 0       # values equal to the previous one
        self.gap_count = 0        # number of gaps
        self.missing = 0          # values missing in all gaps
        self.gaps: list[SeqGap] = []
        self.last: int | None = None
        self.last_t: float | None = None

    def update(self, value: int, t: float | None = None) -> int:
        """Feed one value; returns how many values were skipped before it."""
        value = int(value) % self.modulo
        skipped = 0
        if self.last is not None:
            diff = (value - self.last) % self.modulo
            if diff == 0:
                self.duplicates += 1
            else:
                steps = diff
                if t is not None and self.last_t is not None:
                    steps = samples_between(diff, t - self.last_t, self.period_s or 0.0,
                                            self.modulo)
                skipped = steps - 1
                if skipped > 0:
                    self.gap_count += 1
                    self.missing += skipped
                    if len(self.gaps) < self.keep:
                        self.gaps.append(SeqGap(
                            self.count, self.last, value, skipped,
                            math.nan if t is None else float(t)))
        self.last = value
        self.last_t = t
        self.count += 1
        return skipped


# ---------------------------------------------------------------------------
# Scenarios (same specs and values as sil/sil_scenario.c)

class ScenarioError(ValueError):
    """A scenario spec or file that cannot be used (message names it)."""


@dataclasses.dataclass(frozen=True)
class Scenario:
    """A desired trajectory: ``scenario(t_s) -> (vd m/s, vd_dot m/s^2)``."""

    spec: str                                   # as given
    text: str                                   # formula, for reports
    func: Callable[[float], tuple[float, float]]

    def __call__(self, t_s: float) -> tuple[float, float]:
        return self.func(t_s)


def _params(spec: str, tail: str, defaults: tuple[float, float]
            ) -> tuple[float, float]:
    if tail == "":
        return defaults
    if not tail.startswith(":"):
        raise ScenarioError(f"scenario {spec!r}: unknown kind (expected "
                            "sine, square, step or file:PATH)")
    fields = tail[1:].split(":")
    if len(fields) > 2:
        raise ScenarioError(f"scenario {spec!r}: too many parameters "
                            "(at most 2)")
    out = list(defaults)
    for i, f in enumerate(fields):
        try:
            v = float(f.strip())
        except ValueError:
            v = math.nan
        if not math.isfinite(v) or not f.strip():
            raise ScenarioError(f"scenario {spec!r}: parameter {i + 1} is not "
                                "a finite number")
        out[i] = v
    return out[0], out[1]


def sine(amp: float = 10.0, omega: float = 10.0):
    """v_d = AMP sin(OMEGA t), v_d' = AMP OMEGA cos(OMEGA t)."""
    def f(t: float) -> tuple[float, float]:
        return amp * math.sin(omega * t), amp * omega * math.cos(omega * t)
    return f


def square(amp: float = 10.0, period: float = 2.0):
    """+AMP for the first half of each period, -AMP for the second; v_d' 0."""
    def f(t: float) -> tuple[float, float]:
        ph = t - period * math.floor(t / period)
        return (amp if ph < 0.5 * period else -amp), 0.0
    return f


def step(amp: float = 1.0, t0: float = 0.5):
    """0 before T0, AMP from T0 on; v_d' 0."""
    def f(t: float) -> tuple[float, float]:
        return (amp if t >= t0 else 0.0), 0.0
    return f


def load_csv_scenario(path: str):
    """CSV ``t,vd[,vd_dot]`` (header line first) -> trajectory function.

    Linear interpolation; without vd_dot the segment slope; before the first
    and after the last row the end value is held with v_d' = 0. t must be
    strictly increasing. Errors name the file and line.
    """
    if not path:
        raise ScenarioError("scenario 'file:': missing path")
    ts: list[float] = []
    vs: list[float] = []
    ds: list[float] = []
    ncols = 0
    header_seen = False
    try:
        fh = open(path, encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot open: {exc.strerror}") from None
    with fh:
        for lineno, line in enumerate(fh, 1):
            text = line.strip()
            fields = text.split(",")
            if not header_seen:
                if not text:
                    raise ScenarioError(f"{path}:{lineno}: expected a header "
                                        "line (t,vd[,vd_dot])")
                if len(fields) >= 2 and all(_is_number(f) for f in fields[:2]):
                    raise ScenarioError(f"{path}:{lineno}: expected a header "
                                        "line (t,vd[,vd_dot]), found numbers")
                header_seen = True
                continue
            if not text:
                continue
            vals = []
            for col, f in enumerate(fields[:3], 1):
                if not _is_number(f):
                    raise ScenarioError(f"{path}:{lineno}: bad number in "
                                        f"column {col}")
                vals.append(float(f))
            n = len(fields)
            if n < 2 or n > 3:
                raise ScenarioError(f"{path}:{lineno}: expected 2 or 3 columns "
                                    f"(t,vd[,vd_dot]), found {n}")
            if ncols == 0:
                ncols = n
            elif n != ncols:
                raise ScenarioError(f"{path}:{lineno}: expected {ncols} columns "
                                    f"like the first row, found {n}")
            if ts and not vals[0] > ts[-1]:
                raise ScenarioError(f"{path}:{lineno}: t = {vals[0]!r} is not "
                                    f"greater than the previous t = {ts[-1]!r}")
            ts.append(vals[0])
            vs.append(vals[1])
            if n == 3:
                ds.append(vals[2])
    if not header_seen:
        raise ScenarioError(f"{path}: empty file (expected a header line and "
                            "data rows)")
    if not ts:
        raise ScenarioError(f"{path}: no data rows after the header")
    has_dot = ncols == 3

    def f(t: float) -> tuple[float, float]:
        if len(ts) == 1 or t < ts[0]:
            return vs[0], 0.0
        if t > ts[-1]:
            return vs[-1], 0.0
        i = min(bisect.bisect_right(ts, t) - 1, len(ts) - 2)
        dt = ts[i + 1] - ts[i]
        r = (t - ts[i]) / dt
        vd = vs[i] + r * (vs[i + 1] - vs[i])
        if has_dot:
            return vd, ds[i] + r * (ds[i + 1] - ds[i])
        return vd, (vs[i + 1] - vs[i]) / dt
    return f


def _is_number(text: str) -> bool:
    try:
        return math.isfinite(float(text.strip()))
    except ValueError:
        return False


def parse_scenario(spec: str) -> Scenario:
    """A Scenario from ``sine[:AMP[:OMEGA]]`` (default 10 m/s, 10 rad/s),
    ``square[:AMP[:PERIOD]]`` (10 m/s, 2 s), ``step[:AMP[:T0]]`` (1 m/s,
    0.5 s) or ``file:PATH``. Raises ScenarioError with a readable message.
    """
    if spec.startswith("file:"):
        path = spec[5:]
        return Scenario(spec, f"file {path}", load_csv_scenario(path))
    if spec.startswith("sine"):
        a, w = _params(spec, spec[4:], (10.0, 10.0))
        if not w > 0.0:
            raise ScenarioError(f"scenario {spec!r}: OMEGA must be > 0 rad/s")
        return Scenario(spec, f"vd = {a:g} sin({w:g} t) m/s, "
                        f"vd_dot = {a * w:g} cos({w:g} t) m/s^2", sine(a, w))
    if spec.startswith("square"):
        a, p = _params(spec, spec[6:], (10.0, 2.0))
        if not p > 0.0:
            raise ScenarioError(f"scenario {spec!r}: PERIOD must be > 0 s")
        return Scenario(spec, f"vd = +{a:g} m/s for the first half of each "
                        f"{p:g} s period, then -{a:g}; vd_dot = 0",
                        square(a, p))
    if spec.startswith("step"):
        a, t0 = _params(spec, spec[4:], (1.0, 0.5))
        return Scenario(spec, f"vd = 0 before {t0:g} s, then {a:g} m/s; "
                        "vd_dot = 0", step(a, t0))
    raise ScenarioError(f"scenario {spec!r}: unknown kind (expected sine, "
                        "square, step or file:PATH)")
