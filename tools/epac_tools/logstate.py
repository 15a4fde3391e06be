"""The drive's state at each telemetry sample of a log.

Which samples of a log count as "the drive was enabled" decides the tracking
figures of `epac-log report`, the shading of `epac-log plot` and the State
column of `epac-log decode`'s samples.csv. The state of a sample comes from,
best first:

1. **TelemetryD** (protocol 4 on): every sample carries the drive's State
   in its own TelemetryD frame, with the Seq of its TelemetryA; exact to the
   sample. ``join_seq`` pairs each TelemetryA with the TelemetryD that
   follows it with the same Seq (the drive sends A, B, C, D of a sample in
   that order); a sample whose TelemetryD was lost falls back to 2 or 3.
2. **Command frames** (a log of older firmware or of another master, with
   the master's frames in it): between heartbeats, each Command frame to the
   node (or broadcast, id 0x7E0) changes the state at its place in the log,
   as the drive's state machine does (``command_state``, after
   ``epac_drive_command``): Enable from SwitchOnDisabled gives
   OperationEnabled, Disable and EmergencyStop end it at once, ClearFault
   leaves Fault/QuickStopActive. Each heartbeat sets the state it shows
   (the drive's word, later in the log, wins).
3. **heartbeat fallback** (no TelemetryD, no Command frames): a sample
   takes the State of the last heartbeat before it. Firmware before
   protocol 2 sent heartbeats only every heartbeat period (100 ms): the
   samples between a Disable and the next heartbeat then look enabled,
   which is why this is the last resort.

Before the first heartbeat or command the state is unknown (-1, source
``SOURCE_NONE``) and such a sample never counts as enabled.

The rule is the same in every command: ``StateTimeline`` follows heartbeats
and commands one event at a time (events are few: 10 Hz heartbeats and a
master's commands), ``join_seq`` pairs batches of frames with numpy.
"""

from __future__ import annotations

from typing import Optional

import numpy as np

from .protocol import (CMD_CLEAR_FAULT, CMD_DISABLE, CMD_EMERGENCY_STOP, CMD_ENABLE,
                       STATE_DISABLED, STATE_ENABLED, STATE_FAULT, STATE_QUICKSTOP,
                       STATE_STOPPING)

#: Where a sample's state came from (the report's and samples.csv's words).
SOURCE_D = "TelemetryD"
SOURCE_COMMANDS = "Command frames"
SOURCE_HEARTBEAT = "heartbeat"
SOURCE_NONE = "unknown"
SOURCES = (SOURCE_D, SOURCE_COMMANDS, SOURCE_HEARTBEAT, SOURCE_NONE)
#: Small codes of the sources, for numpy arrays (index into SOURCES).
SRC_D, SRC_COMMANDS, SRC_HEARTBEAT, SRC_NONE = range(4)

#: What a source means, for the report's text.
SOURCE_TEXT = {
    SOURCE_D: "TelemetryD (each sample's own State)",
    SOURCE_COMMANDS: "Command frames (no TelemetryD: the master's Command frames change "
                     "the state between the heartbeats)",
    SOURCE_HEARTBEAT: "heartbeat fallback (no TelemetryD, no Command frames: the State "
                      "of the last heartbeat before each sample)",
    SOURCE_NONE: "unknown (no heartbeat, command or TelemetryD before the samples)",
}

#: --state-source: where the state may come from.
#:   auto      TelemetryD where the sample has one, else commands and heartbeats
#:   commands  commands and heartbeats, TelemetryD ignored
#:   heartbeat heartbeats only (the rule of epac-log 0.5 and older)
STATE_SOURCE_MODES = ("auto", "commands", "heartbeat")

UNKNOWN = -1            # state code of a sample whose state is not known

#: A TelemetryA is paired with a TelemetryD of its Seq among the next this
#: many TelemetryD frames of the node (the drive sends the D right after
#: B and C; a few more allow for reordering by a logger).
JOIN_HORIZON = 8


def command_state(state: Optional[int], code: int) -> Optional[int]:
    """The drive's state after Command ``code`` reaches it in ``state``
    (None: unknown), as epac_drive_command does it.

    * Enable: SwitchOnDisabled (or unknown) -> OperationEnabled; refused in
      Fault, QuickStopActive and Stopping (the state stays).
    * Disable: OperationEnabled -> SwitchOnDisabled (a drive with stop_cat 1
      enters Stopping instead; it sends TelemetryD, which then decides);
      unknown -> SwitchOnDisabled (not enabled, whatever it was); others stay.
    * ClearFault: Fault, QuickStopActive -> SwitchOnDisabled; others stay.
    * EmergencyStop: any -> QuickStopActive (latched until ClearFault).
    * an unknown code changes nothing.
    """
    if code == CMD_ENABLE:
        if state is None or state == STATE_DISABLED:
            return STATE_ENABLED
        return state
    if code == CMD_DISABLE:
        if state is None or state == STATE_ENABLED:
            return STATE_DISABLED
        return state
    if code == CMD_CLEAR_FAULT:
        if state in (STATE_FAULT, STATE_QUICKSTOP):
            return STATE_DISABLED
        return state
    if code == CMD_EMERGENCY_STOP:
        return STATE_QUICKSTOP
    return state


class StateTimeline:
    """The drive's state between heartbeats: heartbeats set it, Command
    frames change it (``command_state``) unless ``use_commands`` is False.
    ``state`` is None until the first event; ``source`` says which kind of
    information stands behind it."""

    def __init__(self, use_commands: bool = True):
        self.use_commands = use_commands
        self.state: Optional[int] = None
        self.commands = 0                 # Command frames applied so far

    def heartbeat(self, state: int) -> None:
        self.state = int(state)

    def command(self, code: int) -> None:
        if not self.use_commands:
            return
        self.commands += 1
        self.state = command_state(self.state, int(code))

    @property
    def code(self) -> int:
        return UNKNOWN if self.state is None else self.state

    @property
    def source(self) -> int:
        """SRC_NONE, SRC_COMMANDS (a command has been seen) or SRC_HEARTBEAT."""
        if self.state is None:
            return SRC_NONE
        return SRC_COMMANDS if self.commands else SRC_HEARTBEAT


def join_seq(a_pos: np.ndarray, a_seq: np.ndarray, d_pos: np.ndarray, d_seq: np.ndarray,
             horizon: int = JOIN_HORIZON) -> np.ndarray:
    """For each TelemetryA (log position, Seq) the index of its TelemetryD:
    the first of the next ``horizon`` TelemetryD frames after it (positions
    sorted) with the same Seq; -1 where there is none."""
    a_pos = np.asarray(a_pos, dtype=np.int64)
    out = np.full(a_pos.size, -1, dtype=np.int64)
    n = int(np.asarray(d_pos).size)
    if n == 0 or a_pos.size == 0:
        return out
    a_seq = np.asarray(a_seq, dtype=np.int64)
    d_seq = np.asarray(d_seq, dtype=np.int64)
    k = np.searchsorted(d_pos, a_pos, side="right")
    for j in range(horizon):
        idx = k + j
        free = (out < 0) & (idx < n)
        if not free.any():
            break
        idxc = np.minimum(idx, n - 1)
        hit = free & (d_seq[idxc] == a_seq)
        out[hit] = idxc[hit]
    return out


def d_after(a_pos: np.ndarray, d_pos: np.ndarray) -> np.ndarray:
    """How many TelemetryD frames (positions sorted) follow each TelemetryA."""
    return int(np.asarray(d_pos).size) - np.searchsorted(d_pos, a_pos, side="right")


#: samples.csv (epac-log decode): one row per telemetry sample of a node.
SAMPLE_COLUMNS = ("t", "node", "seq", "V", "Vd", "U", "AlphaHat", "ZHat", "Eo", "State",
                  "state_name", "state_source", "FaultCode", "Position", "PositionValid",
                  "FlagSaturated", "FlagModelBad", "FlagTravelBrake", "FlagSetpointLimited")
_FROM = {"TelemetryA": ("V", "Vd"), "TelemetryB": ("U", "AlphaHat"),
         "TelemetryC": ("ZHat", "Eo"),
         "TelemetryD": ("State", "FaultCode", "Position", "FlagSaturated", "FlagModelBad",
                        "FlagTravelBrake", "FlagSetpointLimited")}


class SampleJoiner:
    """The frames of each telemetry sample (TelemetryA/B/C/D of one node
    and one Seq, in a row) as one row, with the drive's state at the
    sample: TelemetryD's, else the state timeline's (heartbeats and the
    Command frames to the node or broadcast) at the sample's first frame.
    Fed one decoded frame at a time in log order (``frame``); ``emit(row)``
    gets each finished row (a dict of SAMPLE_COLUMNS); ``flush`` at the end.
    Memory: one open sample per node."""

    def __init__(self, state_choices: dict, emit):
        self.choices = state_choices
        self.emit = emit
        self.timelines: dict[int, StateTimeline] = {}
        self.open: dict[int, dict] = {}
        self.counts = {name: 0 for name in SOURCES}

    def _timeline(self, node: int) -> StateTimeline:
        tl = self.timelines.get(node)
        if tl is None:
            tl = self.timelines[node] = StateTimeline()
        return tl

    def frame(self, t: float, name: str, node: Optional[int], signals: dict) -> None:
        if node is None:
            return
        if name == "Heartbeat":
            if int(signals["State"]) in self.choices:
                self._timeline(node).heartbeat(int(signals["State"]))
            return
        if name in ("Command", "CommandBroadcast"):
            for n in (list(self.timelines) if name == "CommandBroadcast" else [node]):
                self._timeline(n).command(int(signals["Command"]))
            return
        if name not in _FROM:
            return
        seq = int(signals["Seq"])
        cur = self.open.get(node)
        if cur is not None and (cur["seq"] != seq or name in cur["_have"]):
            self._finish(node)
            cur = None
        if cur is None:
            tl = self._timeline(node)
            cur = self.open[node] = {"t": t, "node": node, "seq": seq, "_have": set(),
                                     "_state": tl.code, "_src": tl.source}
        cur["_have"].add(name)
        for key in _FROM[name]:
            cur[key] = signals[key]
        if name == "TelemetryD":
            cur["PositionValid"] = int(signals["FlagPositionValid"])
            self._finish(node)                 # D is the last frame of a sample

    def _finish(self, node: int) -> None:
        cur = self.open.pop(node)
        if "State" in cur:
            state, src = int(cur["State"]), SRC_D
        else:
            state, src = cur["_state"], cur["_src"]
        cur["State"] = state
        cur["state_name"] = state_name(self.choices, state)
        cur["state_source"] = SOURCES[src]
        self.counts[SOURCES[src]] += 1
        self.emit({k: cur.get(k, "") for k in SAMPLE_COLUMNS})

    def flush(self) -> None:
        for node in sorted(self.open):
            self._finish(node)


def state_name(choices: dict, code: int) -> str:
    """A state code's name from the DBC's table; 'unknown' for -1."""
    if int(code) == UNKNOWN:
        return "unknown"
    name = choices.get(int(code))
    return str(name) if name is not None else f"unknown({int(code)})"


__all__ = ["SOURCE_D", "SOURCE_COMMANDS", "SOURCE_HEARTBEAT", "SOURCE_NONE", "SOURCES",
           "SOURCE_TEXT", "STATE_SOURCE_MODES", "UNKNOWN", "JOIN_HORIZON", "command_state",
           "StateTimeline", "SampleJoiner", "SAMPLE_COLUMNS", "join_seq", "d_after",
           "state_name", "STATE_STOPPING"]
