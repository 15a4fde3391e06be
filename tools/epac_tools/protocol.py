"""The epac CAN protocol, as a small layer over cantools and the DBC.

The DBC (firmware/protocol/epac.dbc) is the protocol: CAN 2.0A, 11-bit ids,
frame id = node_id << 5 | cmd_id, node ids 1..62, 63 = broadcast. The DBC
holds node 1's ids (0x20 | cmd_id) and the broadcast Command (0x7E0); this
module maps them to any node. Nothing here touches a bus: it turns names and
values into ``can.Message`` objects and back, so the master tool and the log
tools share one implementation.

* the id constants (``NODE_SHIFT``, ``CMD_MASK``, ``NODE_MIN``/``NODE_MAX``,
  ``BROADCAST_NODE``), ``split_id``, ``check_node``, ``format_id``;
* ``find_dbc`` / ``load_dbc`` -- locate (``paths.find_repo_file``) and load
  the DBC;
* ``Decoder`` -- the one id -> message map and payload decoder (cached per
  id), used by ``Protocol`` and by every epac-log command;
* ``Protocol`` -- the DBC mapped to every node: ``frame_id``, ``encode``,
  ``decode`` and the value-table names (``state_name``, ``fault_name``,
  ``status_name``, ``param_id``...).
"""

from __future__ import annotations

import os
import pathlib
from typing import Any, NamedTuple, Optional

import can
import cantools
import numpy as np

from .errors import BadInput
from .paths import DBC_RELATIVE, find_repo_file

#: Environment variable that overrides the DBC location (like --dbc).
DBC_ENV = "EPAC_DBC"

NODE_MIN = 1           # lowest drive node id
NODE_MAX = 62          # highest drive node id
BROADCAST_NODE = 63    # node id of the broadcast Command (id 0x7E0)
DEVICE_TYPE_EPAC = 0x4550   # Version's DeviceType of an epac drive ("EP")
CMD_MASK = 0x1F        # low 5 bits of a frame id: the command id
NODE_SHIFT = 5         # frame id = node << NODE_SHIFT | cmd

#: The estimator's telemetry of one sample (protocol 1 on).
TELEMETRY_NAMES = ("TelemetryA", "TelemetryB", "TelemetryC")
#: The axis frame of a sample (protocol 4 on): State, FaultCode, flags, Position.
TELEMETRY_D = "TelemetryD"
#: Every frame of one telemetry sample, in the order the drive sends them
#: (one Seq); a drive of protocol 3 or older sends the first three only.
SAMPLE_NAMES = TELEMETRY_NAMES + (TELEMETRY_D,)

#: Heartbeat / TelemetryD State codes (the DBC's value table, CiA 402 names).
STATE_DISABLED = 0    # SwitchOnDisabled
STATE_ENABLED = 1     # OperationEnabled
STATE_QUICKSTOP = 2   # QuickStopActive (e-stop latched)
STATE_FAULT = 3       # Fault
STATE_STOPPING = 4    # Stopping: a category-1 stop ramp, still under control (protocol 4)

#: Values of parameter ``mode`` (ParamId 17): the compensator's modes, as
#: firmware/src/epac_param_table.c names them (EPAC_MODE_* in epac_params.h).
MODE_NAMES = {0: "adaptive", 1: "viscous", 2: "none", 3: "robust", 4: "pi", 5: "force"}
MODE_CODES = {name: code for code, name in MODE_NAMES.items()}
#: The modes that run the paper's observer and adaptation, and so are held to
#: their bounds at dt (epac_mode_runs_observer, epac_params.h): a model with
#: bristles too stiff for them runs in the others.
OBSERVER_MODES = ("adaptive", "viscous", "none")

#: Command codes (the DBC's Command value table).
CMD_ENABLE = 1
CMD_DISABLE = 2
CMD_CLEAR_FAULT = 3
CMD_EMERGENCY_STOP = 4


class ProtocolError(BadInput):
    """A frame or a name that does not fit the protocol (exit 2 in a CLI)."""


def find_dbc(path: str | os.PathLike | None = None) -> pathlib.Path:
    """The DBC file to use: ``path`` (the --dbc option) if given, then
    $EPAC_DBC, then firmware/protocol/epac.dbc of the repository that holds
    this package, then searched upwards from the current directory.
    BadInput names every place tried."""
    return find_repo_file(DBC_RELATIVE, DBC_ENV, path, "DBC file", "--dbc")


def load_dbc(path: str | os.PathLike | None = None) -> cantools.database.Database:
    """Locate (``find_dbc``) and load the DBC; BadInput names the file when
    it is missing or invalid."""
    found = find_dbc(path)
    try:
        return cantools.database.load_file(str(found))
    except Exception as exc:  # cantools raises several parse error types
        raise ProtocolError(f"{found}: cannot load DBC: {exc}") from None


def split_id(frame_id: int) -> tuple[int, int]:
    """(node_id, cmd_id) of an 11-bit frame id."""
    return frame_id >> NODE_SHIFT, frame_id & CMD_MASK


def check_node(node: int, allow_broadcast: bool = False) -> None:
    """Raise ProtocolError unless ``node`` is 1..62 (or 63 if allowed)."""
    top = BROADCAST_NODE if allow_broadcast else NODE_MAX
    if not NODE_MIN <= int(node) <= top:
        raise ProtocolError(f"node id {node} out of range {NODE_MIN}..{top}")


def format_id(arb_id: int, is_extended: bool) -> str:
    """0x028 for a standard id, 0x00000028 for an extended one."""
    return f"0x{arb_id:08X}" if is_extended else f"0x{arb_id:03X}"


class Frame(NamedTuple):
    """What ``Decoder.decode`` makes of one frame."""

    spec: Any                         # cantools Message, None: unknown id / error frame
    node: Optional[int]               # node id of a standard id (id >> 5), else None
    signals: Optional[dict]           # signal -> value ({} for a remote frame), None
                                      # when the payload did not decode
    error: Optional[str]              # why it did not decode


class Decoder:
    """The one map from a frame id to its DBC message and node.

    A standard id N << 5 | cmd of node N (1..62) is node 1's message of
    that cmd; 0x7E0 (node 63) is CommandBroadcast; extended ids are only
    the DBC's own extended ids (it has none): 0x022 and 0x00000022 are
    different frames. Lookups are cached per standard id.
    """

    def __init__(self, db: cantools.database.Database, source: str = "DBC"):
        self.db = db
        self._by_cmd: dict[int, Any] = {}
        self._broadcast: dict[int, Any] = {}
        self._ext = {m.frame_id: m for m in db.messages if m.is_extended_frame}
        for msg in db.messages:
            if msg.is_extended_frame:
                continue
            node, cmd = split_id(msg.frame_id)
            if node == BROADCAST_NODE:
                self._broadcast[cmd] = msg
            elif node == 1:
                self._by_cmd[cmd] = msg
            else:
                raise ProtocolError(f"{source}: message {msg.name} has id "
                                    f"0x{msg.frame_id:X}, neither node 1 nor "
                                    "the broadcast")
        self._cache: dict[int, tuple[Any, int]] = {}

    def lookup(self, arb_id: int, is_extended: bool) -> tuple[Any, Optional[int]]:
        """(cantools Message or None, node id or None) for a frame id."""
        if is_extended:
            return self._ext.get(arb_id), None
        hit = self._cache.get(arb_id)
        if hit is None:
            node, cmd = split_id(arb_id)
            if NODE_MIN <= node <= NODE_MAX:
                spec = self._by_cmd.get(cmd)
            elif node == BROADCAST_NODE:
                spec = self._broadcast.get(cmd)
            else:
                spec = None
            hit = self._cache[arb_id] = (spec, node)
        return hit

    def decode(self, msg: can.Message) -> Frame:
        """The message, node and signals of one received frame (value-table
        signals as their integer codes)."""
        if msg.is_error_frame:
            return Frame(None, None, None, None)
        spec, node = self.lookup(msg.arbitration_id, msg.is_extended_id)
        if spec is None:
            return Frame(None, node, None, None)
        if msg.is_remote_frame:
            return Frame(spec, node, {}, None)
        try:
            return Frame(spec, node, spec.decode(bytes(msg.data), decode_choices=False),
                         None)
        except Exception as exc:  # cantools: DecodeError, struct/bitstruct errors
            return Frame(spec, node, None, str(exc))


def decode_arrays(spec, data: np.ndarray) -> dict[str, np.ndarray]:
    """Every signal of message ``spec`` for a batch of payloads at once.

    ``data`` is an (n, 8) uint8 array, zero padded; the caller leaves out
    payloads shorter than ``spec.length``. Little-endian signals (all of the
    epac DBC's) are cut from the payload as one 64-bit little-endian word:
    float signals as IEEE floats, integers with their sign, then
    raw * scale + offset, the same arithmetic as cantools' decode (value
    tables as their codes). Integer signals without scaling stay int64.
    Raises ProtocolError for a big-endian signal (not in the epac protocol).
    """
    words = np.ascontiguousarray(data, dtype=np.uint8).reshape(-1, 8).view("<u8")[:, 0]
    out = {}
    for sig in spec.signals:
        if sig.byte_order != "little_endian":
            raise ProtocolError(f"{spec.name}.{sig.name}: big-endian signals are not "
                                "decoded in batches")
        raw = (words >> np.uint64(sig.start)) & np.uint64((1 << sig.length) - 1)
        if sig.is_float:
            with np.errstate(invalid="ignore"):      # signalling NaNs stay NaN
                if sig.length == 32:
                    value = raw.astype(np.uint32).view(np.float32).astype(np.float64)
                else:
                    value = raw.view(np.float64).copy()
        else:
            value = raw.astype(np.int64)
            if sig.is_signed:
                top = np.int64(1) << np.int64(sig.length - 1)
                value = np.where(value & top, value - (top << np.int64(1)), value)
        if sig.scale != 1 or sig.offset != 0:
            value = value * sig.scale + sig.offset
        out[sig.name] = value
    return out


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
        self.db = load_dbc(self.path)
        self.decoder = Decoder(self.db, str(self.path))
        self._by_name = {m.name: m for m in self.db.messages}
        self.param_ids: dict[str, int] = {
            str(name): int(pid) for pid, name in
            self.choices("ParamRead", "ParamId").items()}
        self.param_names: dict[int, str] = {v: k for k, v in
                                            self.param_ids.items()}
        self._hb_codes: tuple | None = None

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
        """The cantools message of a standard frame id of any node, or None."""
        return self.decoder.lookup(frame_id, False)[0]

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
        """Decode a received frame; None when it is not an epac frame
        (unknown or extended id, error or remote frame).

        Raises ProtocolError when the id is an epac id but the payload does
        not decode (wrong length).
        """
        if msg.is_extended_id or msg.is_error_frame or msg.is_remote_frame:
            return None
        f = self.decoder.decode(msg)
        if f.spec is None:
            return None
        if f.signals is None:
            raise ProtocolError(f"{f.spec.name} (id 0x{msg.arbitration_id:03X})"
                                f": cannot decode {bytes(msg.data).hex()}: "
                                f"{f.error}")
        return Decoded(f.spec.name, f.node, dict(f.signals), float(msg.timestamp))

    # -- value tables ---------------------------------------------------
    def choices(self, message: str, signal: str) -> dict[int, str]:
        """Value table of one signal, code -> name."""
        sig = self.message(message).get_signal_by_name(signal)
        return {int(k): str(v) for k, v in (sig.choices or {}).items()}

    def _choice(self, message: str, signal: str, code: int) -> str:
        return self.choices(message, signal).get(int(code), f"?{int(code)}")

    def valid_heartbeat(self, signals: dict) -> bool:
        """True when a Heartbeat's State and FaultCode are codes of the
        DBC's tables (anything else is not a drive's heartbeat)."""
        if self._hb_codes is None:
            self._hb_codes = (set(self.choices("Heartbeat", "State")),
                              set(self.choices("Heartbeat", "FaultCode")))
        states, faults = self._hb_codes
        return int(signals["State"]) in states and int(signals["FaultCode"]) in faults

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
