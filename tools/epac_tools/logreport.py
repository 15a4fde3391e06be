"""The report of a CAN log (`epac-log report`), computed on numpy batches.

``LogReport.add_batch`` takes the frames of a ``logio.FrameBatch`` at once:
bus bits, arrival statistics per id, the DBC's messages decoded with
``protocol.decode_arrays`` (no per-frame cantools call), and per drive node
(``NodeStats``) the telemetry Seq counters, tracking, estimates, heartbeats,
states, faults and the OperationEnabled stretches. Memory stays flat: what
is kept per node is counts, sums and the first MAX_POSITIONS positions.

Which samples count for the tracking figures is ``logstats.Window``: by
default only those where the drive was OperationEnabled (Stopping, a stop
ramp that no longer tracks v_d, does not count), within --t-start/--t-end,
outside --exclude, and away from the steps of Vd by --edge-window. Each
sample's state comes from its own TelemetryD where the log has it, else
from the master's Command frames between the heartbeats, else from the last
heartbeat (``logstate``); the report says which. A TelemetryA whose
TelemetryD may still come in the next batch waits for it (at most
JOIN_HORIZON samples normally, MAX_PENDING ever).

Units: time s, velocity m/s, force N, bristle deflection m, alpha
dimensionless.
"""

from __future__ import annotations

import math
from typing import Callable, Optional

import numpy as np

from .logstate import (JOIN_HORIZON, SOURCES, SRC_COMMANDS, SRC_D, SRC_HEARTBEAT,
                       SRC_NONE, UNKNOWN, StateTimeline,
                       d_after, join_seq, state_name)
from .logstats import Arrivals, BusLoad, Running, Window
from .protocol import (BROADCAST_NODE, NODE_MAX, NODE_MIN, SAMPLE_NAMES, STATE_STOPPING,
                       TELEMETRY_D, Decoder, decode_arrays, format_id)
from .seq import SEQ_MODULO, SeqTracker

#: Gap, pause, late-heartbeat and stretch positions kept per report (all are counted).
MAX_POSITIONS = 10000
#: Heartbeats kept to tell telemetry steps longer than a Seq wrap (about 7 min at 10 Hz).
HEARTBEAT_HISTORY = 4096
#: Warnings per kind of problem and node; the rest are counted.
WARN_EACH = 20
#: TelemetryA samples at most that wait for their TelemetryD in the next batch.
MAX_PENDING = 1024
#: Margin on the heartbeat period when it bounds the drive's time (the
#: drive counts ticks; the margin is for a period measured from timestamps).
HB_MARGIN = 1.1


#: The flags of TelemetryD counted per sample.
AXIS_FLAGS = ("FlagSaturated", "FlagModelBad", "FlagTravelBrake", "FlagSetpointLimited")
#: Event kinds of the state timeline.
EV_HEARTBEAT, EV_COMMAND = 0, 1


def _choice_name(choices: dict, value: int) -> str:
    """A value-table name; 'unknown' for a state not known (-1)."""
    return state_name(choices, value)


class NodeStats:
    """Everything the report says about one drive node, fed in batches.

    Per batch, in this order: ``add_heartbeats`` (figures, states[],
    faults[]), ``set_events`` (heartbeats and Command frames in log order:
    the state timeline), ``add_telemetry`` for TelemetryB, C and D (D's
    State is kept for the join), then ``add_samples`` with TelemetryA,
    then ``end_batch``; ``finish`` once at the end.
    """

    def __init__(self, node: int, window: Window, heartbeat_period_s: float,
                 telemetry_period_s: Optional[float], t0: float, choices: dict,
                 warn: Optional[Callable[[str, str], None]] = None):
        self.node = node
        self.window = window
        self.heartbeat_period_s = heartbeat_period_s
        self.t0 = t0
        self.choices = choices                # {"State": {...}, "FaultCode": {...}}
        self.warn = warn
        self.seq = {name: SeqTracker(name, period_s=telemetry_period_s, keep=MAX_POSITIONS)
                    for name in SAMPLE_NAMES}
        self.hb_counter = SeqTracker("Heartbeat", period_s=heartbeat_period_s,
                                     keep=MAX_POSITIONS)
        # tracking
        self.err_sumsq = 0.0
        self.err_n = 0
        self.err_max = 0.0
        self.err_max_t: Optional[float] = None
        self.last_vd: Optional[float] = None
        self.last_edge_t = -math.inf
        self.samples_not_selected = 0         # TelemetryA samples outside the states
        self.by_state: dict[int, int] = {}    # window samples per state code
        self.by_source: dict[int, int] = {}   # window samples per state source
        # estimates
        self.alpha = Running()
        self.alpha_final: Optional[float] = None
        self.force = Running()
        self.zhat = Running()
        self.eo_sumsq = 0.0
        self.eo_n = 0
        self.nonfinite: dict[str, int] = {}
        self._warned: dict[str, int] = {}
        # the axis (TelemetryD)
        self.d_frames = 0
        self.position = Running()
        self.position_final: Optional[float] = None
        self.axis_flags: dict[str, int] = {}
        # heartbeats
        self.hb_count = 0
        self.hb_last_t: Optional[float] = None
        self.hb_max_gap: Optional[float] = None
        self.hb_max_gap_t: Optional[float] = None
        self.hb_late = 0
        self.hb_late_positions: list = []
        self.flags: dict[str, int] = {}
        self.state: Optional[int] = None      # the last heartbeat's State
        self.fault = 0
        self.states: list = []
        self.faults: list = []
        self._hb_t = np.zeros(0)              # recent heartbeats: times, s
        self._hb_cum = np.zeros(0, dtype=np.int64)   # and Counter steps since the first
        self._hb_trimmed = False
        self._cum = 0
        # the state of each sample (logstate): the timeline of heartbeats and
        # commands, this batch's events and TelemetryD frames, TelemetryA
        # samples waiting for their TelemetryD
        mode = window.state_source
        self.use_d = mode == "auto"
        self.timeline = StateTimeline(use_commands=mode != "heartbeat")
        self.commands = 0                     # Command frames to this node (or broadcast)
        self._ev_pos = np.zeros(0, dtype=np.int64)
        self._ev_state = np.zeros(0, dtype=np.int64)
        self._ev_src = np.zeros(0, dtype=np.int64)
        self._tl_carry = (UNKNOWN, SRC_NONE)
        self._d_pos = np.zeros(0, dtype=np.int64)
        self._d_seq = np.zeros(0, dtype=np.int64)
        self._d_state = np.zeros(0, dtype=np.int64)
        self._pending: Optional[dict] = None
        self._finished = False
        # per-sample state changes and the stretches of the selected states:
        # [start_t, end_t, state, n, sumsq, max, max_t]
        self.sample_states: list = []
        self.sample_state_changes = 0
        self._last_state = -2                 # no sample yet
        self.stretches: list = []
        self.stretch_count = 0
        self._open: Optional[int] = None      # index in stretches (or -1 past the limit)
        self._carry_stretch = -2              # stretch in force after the last sample; -2 none

    # -- heartbeats --------------------------------------------------------
    def add_heartbeats(self, t: np.ndarray, pos: np.ndarray, sig: dict) -> None:
        """Valid heartbeats of this node (State and FaultCode in the DBC's
        tables), in log order; ``pos`` their frame numbers in the log."""
        n = t.size
        if n == 0:
            return
        t_rel = t - self.t0
        self.hb_count += n
        prev = np.concatenate(([np.nan if self.hb_last_t is None else self.hb_last_t], t[:-1]))
        gaps = t - prev
        if np.isfinite(gaps).any():
            i = int(np.nanargmax(gaps))
            if self.hb_max_gap is None or gaps[i] > self.hb_max_gap:
                self.hb_max_gap, self.hb_max_gap_t = float(gaps[i]), float(t_rel[i])
            late = np.flatnonzero(gaps > 1.5 * self.heartbeat_period_s)
            self.hb_late += int(late.size)
            for i in late[:max(0, MAX_POSITIONS - len(self.hb_late_positions))]:
                self.hb_late_positions.append({"t_s": float(t_rel[i]),
                                               "interval_s": float(gaps[i])})
        self.hb_last_t = float(t[-1])
        counter = sig["Counter"].astype(np.int64)
        last = self.hb_counter.last
        self.hb_counter.update_many(counter, t)
        steps = np.diff(np.concatenate(([counter[0] if last is None else last], counter)))
        cum = self._cum + np.cumsum(steps % SEQ_MODULO)
        self._cum = int(cum[-1])
        self._hb_t = np.concatenate((self._hb_t, t))
        self._hb_cum = np.concatenate((self._hb_cum, cum))
        if self._hb_t.size > HEARTBEAT_HISTORY:
            self._hb_t = self._hb_t[-HEARTBEAT_HISTORY:]
            self._hb_cum = self._hb_cum[-HEARTBEAT_HISTORY:]
            self._hb_trimmed = True
        for key, values in sig.items():
            if key.startswith("Flag"):
                k = int(np.count_nonzero(values))
                if k:
                    self.flags[key] = self.flags.get(key, 0) + k
        state = sig["State"].astype(np.int64)
        fault = sig["FaultCode"].astype(np.int64)
        prev_state = np.concatenate(([-1 if self.state is None else self.state], state[:-1]))
        prev_fault = np.concatenate(([self.fault], fault[:-1]))
        for i in np.flatnonzero((state != prev_state) | (fault != prev_fault)):
            st, ft = int(state[i]), int(fault[i])
            if st != self.state:
                self.states.append({"t_s": float(t_rel[i]), "node": self.node, "state": st,
                                    "name": _choice_name(self.choices["State"], st)})
                self.state = st
            if ft != self.fault:
                if ft != 0:
                    self.faults.append({"t_s": float(t_rel[i]), "node": self.node,
                                        "code": ft,
                                        "name": _choice_name(self.choices["FaultCode"], ft),
                                        "state": _choice_name(self.choices["State"], st)})
                elif self.faults and "cleared_t_s" not in self.faults[-1]:
                    self.faults[-1]["cleared_t_s"] = float(t_rel[i])
                self.fault = ft

    # -- the state timeline ------------------------------------------------
    def set_events(self, pos: np.ndarray, kind: np.ndarray, value: np.ndarray) -> None:
        """This batch's heartbeats (EV_HEARTBEAT, State) and Command frames
        (EV_COMMAND, code) in log order: the state after each (logstate)."""
        tl = self.timeline
        self._tl_carry = (tl.code, tl.source)
        n = int(pos.size)
        self._ev_pos = np.asarray(pos, dtype=np.int64)
        self._ev_state = np.empty(n, dtype=np.int64)
        self._ev_src = np.empty(n, dtype=np.int64)
        for i in range(n):
            if kind[i] == EV_HEARTBEAT:
                tl.heartbeat(int(value[i]))
            else:
                self.commands += 1
                tl.command(int(value[i]))
            self._ev_state[i] = tl.code
            self._ev_src[i] = tl.source

    def _fallback(self, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """State and source of the timeline at each log position of this batch."""
        carry_state, carry_src = self._tl_carry
        if self._ev_pos.size == 0:
            return (np.full(pos.size, carry_state, dtype=np.int64),
                    np.full(pos.size, carry_src, dtype=np.int64))
        k = np.searchsorted(self._ev_pos, pos, side="right") - 1
        kc = np.maximum(k, 0)
        return (np.where(k >= 0, self._ev_state[kc], carry_state),
                np.where(k >= 0, self._ev_src[kc], carry_src))

    def end_batch(self) -> None:
        """The timeline carries into the next batch; this batch's events and
        TelemetryD frames are done with."""
        self._tl_carry = (self.timeline.code, self.timeline.source)
        self._ev_pos = np.zeros(0, dtype=np.int64)
        self._ev_state = np.zeros(0, dtype=np.int64)
        self._ev_src = np.zeros(0, dtype=np.int64)
        self._d_pos = np.zeros(0, dtype=np.int64)
        self._d_seq = np.zeros(0, dtype=np.int64)
        self._d_state = np.zeros(0, dtype=np.int64)

    # -- telemetry ---------------------------------------------------------
    def _finite(self, name: str, sig: dict, where: Callable[[int], str]) -> dict:
        """Finiteness per signal (the Seq left out); non-finite values are
        counted and the first WARN_EACH per signal warned about."""
        finite = {}
        for key, values in sig.items():
            if key == "Seq":
                continue
            ok = np.isfinite(values)
            finite[key] = ok
            bad = np.flatnonzero(~ok)
            if bad.size:
                label = f"{name}.{key}"
                self.nonfinite[label] = self.nonfinite.get(label, 0) + int(bad.size)
                if self.warn is not None:
                    done = self._warned.get(label, 0)
                    for i in bad[:max(0, WARN_EACH - done)]:
                        self.warn(where(int(i)), f"node {self.node} {name} {key} = "
                                  f"{float(values[i])!r}: left out of the metrics")
                    self._warned[label] = done + int(bad.size)
        return finite

    def add_telemetry(self, name: str, t: np.ndarray, pos: np.ndarray, sig: dict,
                      where: Callable[[int], str]) -> dict:
        """TelemetryA/B/C/D frames of this node, in log order (``where(i)``
        names the i-th one's place in the log, for warnings): the Seq
        counters, non-finite values, the estimates (B, C) and the axis (D).
        Returns the finiteness per signal."""
        tracker = self.seq[name]
        tracker.update_many(sig["Seq"], t, resolve=self._resolver(tracker))
        finite = self._finite(name, sig, where)
        if name == "TelemetryB":
            a = sig["AlphaHat"][finite["AlphaHat"]]
            if a.size:
                self.alpha.add_many(a)
                self.alpha_final = float(a[-1])
            self.force.add_many(sig["U"][finite["U"]])
        elif name == "TelemetryC":
            self.zhat.add_many(sig["ZHat"][finite["ZHat"]])
            eo = sig["Eo"][finite["Eo"]]
            self.eo_sumsq += float(np.sum(eo * eo))
            self.eo_n += int(eo.size)
        elif name == TELEMETRY_D:
            self.d_frames += int(t.size)
            self._d_pos = np.asarray(pos, dtype=np.int64)
            self._d_seq = sig["Seq"].astype(np.int64)
            self._d_state = sig["State"].astype(np.int64)
            valid = (sig["FlagPositionValid"] != 0) & finite["Position"]
            p = sig["Position"][valid]
            if p.size:
                self.position.add_many(p)
                self.position_final = float(p[-1])
            for key in AXIS_FLAGS:
                k = int(np.count_nonzero(sig[key]))
                if k:
                    self.axis_flags[key] = self.axis_flags.get(key, 0) + k
        return finite

    def add_samples(self, t: np.ndarray, pos: np.ndarray, sig: dict,
                    where: Callable[[int], str]) -> None:
        """The TelemetryA frames of this node in this batch (after
        add_telemetry of the batch's TelemetryD): each sample's state, then
        the tracking figures."""
        finite = self.add_telemetry("TelemetryA", t, pos, sig, where)
        fb_state, fb_src = self._fallback(pos)
        self._join({"t": t, "pos": np.asarray(pos, dtype=np.int64), "v": sig["V"],
                    "vd": sig["Vd"], "ok": finite["V"] & finite["Vd"],
                    "seq": sig["Seq"].astype(np.int64), "state": fb_state, "src": fb_src,
                    "joined": np.zeros(t.size, dtype=bool),
                    "d_seen": np.zeros(t.size, dtype=np.int64)})

    def join_pending(self) -> None:
        """A batch with TelemetryD but no TelemetryA of the node: the
        samples waiting for their TelemetryD may find it here."""
        if self._pending is not None:
            self._join(None)

    def _join(self, cur: Optional[dict]) -> None:
        """Pair the samples (those waiting from earlier batches, then
        ``cur``) with this batch's TelemetryD; the samples that may still
        find theirs wait; the others go to the tracking figures, in order.
        A sample waits until JOIN_HORIZON TelemetryD frames or JOIN_HORIZON
        samples of the node came after it (a batch may end within a sample;
        a log of older firmware has no TelemetryD at all), MAX_PENDING
        samples at most; it then takes the timeline's state at its place."""
        rows = cur
        if self._pending is not None:
            rows = self._pending if cur is None else {
                k: np.concatenate((self._pending[k], cur[k])) for k in cur}
        self._pending = None
        if rows is None or rows["t"].size == 0:
            return
        if not self.use_d:
            self._samples(rows)
            return
        if self._d_pos.size:
            open_ = ~rows["joined"]
            j = join_seq(rows["pos"][open_], rows["seq"][open_], self._d_pos, self._d_seq)
            hit = j >= 0
            idx = np.flatnonzero(open_)[hit]
            rows["state"][idx] = self._d_state[j[hit]]
            rows["src"][idx] = SRC_D
            rows["joined"][idx] = True
            rows["d_seen"] += d_after(rows["pos"], self._d_pos)
        n = rows["t"].size
        a_seen = n - 1 - np.arange(n)              # samples after it
        wait = np.flatnonzero(~rows["joined"] & (rows["d_seen"] < JOIN_HORIZON)
                              & (a_seen < JOIN_HORIZON))
        if wait.size:
            cut = max(int(wait[0]), n - MAX_PENDING)
            self._pending = {k: v[cut:] for k, v in rows.items()}
            rows = {k: v[:cut] for k, v in rows.items()}
        self._samples(rows)

    def finish(self) -> None:
        """The samples still waiting for a TelemetryD take the timeline's
        state (their TelemetryD never came)."""
        if self._finished:
            return
        self._finished = True
        if self._pending is not None:
            rows, self._pending = self._pending, None
            self._samples(rows)

    def _samples(self, rows: dict) -> None:
        ok = rows["ok"]
        if not ok.any():
            return
        self._tracking(rows["t"][ok] - self.t0, rows["v"][ok], rows["vd"][ok],
                       rows["state"][ok], rows["src"][ok])

    def _state_runs(self, t_rel: np.ndarray, state: np.ndarray,
                    src: np.ndarray) -> Optional[np.ndarray]:
        """The per-sample state changes (sample_states[]) and the stretch of
        the selected states each sample is in (index; -1 past the limit, -2
        none), or None when every state counts."""
        states = self.window.states
        prev = np.concatenate(([self._last_state], state[:-1]))
        change = np.flatnonzero(state != prev)
        marks = np.empty(change.size, dtype=np.int64)
        for c, i in enumerate(change):
            st, ti = int(state[i]), float(t_rel[i])
            self.sample_state_changes += 1
            if len(self.sample_states) < MAX_POSITIONS:
                self.sample_states.append({"t_s": ti, "node": self.node, "state": st,
                                           "name": _choice_name(self.choices["State"], st),
                                           "source": SOURCES[int(src[i])]})
            if states is None:
                continue
            if self._open is not None:                 # a stretch is one state's
                if self._open >= 0:
                    self.stretches[self._open][1] = ti
                self._open = None
            if st in states:
                self.stretch_count += 1
                if len(self.stretches) < MAX_POSITIONS:
                    self.stretches.append([ti, None, st, 0, 0.0, 0.0, None])
                    self._open = len(self.stretches) - 1
                else:
                    self._open = -1
            marks[c] = -2 if self._open is None else self._open
        self._last_state = int(state[-1])
        if states is None:
            return None
        at = np.full(state.size, -1, dtype=np.int64)
        at[change] = np.arange(change.size)
        last = np.maximum.accumulate(at)
        stretch = np.where(last >= 0, marks[np.maximum(last, 0)] if marks.size else -2,
                           self._carry_stretch)
        self._carry_stretch = int(stretch[-1])
        return stretch

    def _tracking(self, t_rel: np.ndarray, v: np.ndarray, vd: np.ndarray,
                  state: np.ndarray, src: np.ndarray) -> None:
        if t_rel.size == 0:
            return
        w = self.window
        prev = np.concatenate(([np.nan if self.last_vd is None else self.last_vd], vd[:-1]))
        jump = np.abs(vd - prev) > w.edge_jump_m_per_s          # NaN prev: no edge
        edge_t = np.where(jump, t_rel, -np.inf)
        last_edge = np.maximum.accumulate(np.concatenate(([self.last_edge_t], edge_t)))[1:]
        self.last_edge_t = float(last_edge[-1])
        self.last_vd = float(vd[-1])
        keep = (t_rel >= w.t_start_s - w.SLACK_S) & (t_rel <= w.t_end_s + w.SLACK_S)
        if w.exclude:
            keep &= ~w.excluded(t_rel)
        if w.edge_window_s > 0:
            keep &= ~((t_rel - last_edge) < w.edge_window_s - w.SLACK_S)
        stretch = self._state_runs(t_rel, state, src)
        for arr, counts in ((state, self.by_state), (src, self.by_source)):
            codes, n = np.unique(arr[keep], return_counts=True)
            for c, k in zip(codes, n):
                counts[int(c)] = counts.get(int(c), 0) + int(k)
        if stretch is not None:
            selected = stretch >= -1
            self.samples_not_selected += int(np.count_nonzero(keep & ~selected))
            keep &= selected
        if not keep.any():
            return
        e = (v - vd)[keep]
        tk = t_rel[keep]
        ae = np.abs(e)
        self.err_sumsq += float(np.sum(e * e))
        self.err_n += int(e.size)
        i = int(np.argmax(ae))
        if self.err_max_t is None or ae[i] > self.err_max:
            self.err_max, self.err_max_t = float(ae[i]), float(tk[i])
        if stretch is not None:
            sk = stretch[keep]
            for s in np.unique(sk):
                if s < 0:
                    continue
                m = sk == s
                rec = self.stretches[s]
                rec[3] += int(np.count_nonzero(m))
                rec[4] += float(np.sum(e[m] * e[m]))
                j = int(np.argmax(ae[m]))
                if rec[6] is None or ae[m][j] > rec[5]:
                    rec[5], rec[6] = float(ae[m][j]), float(tk[m][j])

    def _resolver(self, tracker: SeqTracker):
        """For SeqTracker.update_many: a telemetry step long enough for a
        whole Seq wrap more holds none when the heartbeat Counter shows the
        drive's time across it was too short for one: the Counter steps k
        between the last heartbeats before the two frames bound that time by
        (k + 1) heartbeat periods (x HB_MARGIN, the longer of the nominal and
        the measured period), which over the telemetry period (the shorter
        of the two) bounds the samples in the step."""
        def resolve(t_before, t_after, steps):
            hb_t = self._hb_t
            out = np.zeros(len(steps), dtype=bool)
            p_tm = min(p for p in (tracker.nominal_period_s, tracker.measured_period_s,
                                   math.inf) if p)
            p_hb = max(p for p in (self.hb_counter.nominal_period_s,
                                   self.hb_counter.measured_period_s, 0.0) if p is not None)
            if hb_t.size == 0 or not math.isfinite(p_tm) or not p_hb > 0:
                return out
            i1 = np.searchsorted(hb_t, t_before, side="right") - 1
            i2 = np.searchsorted(hb_t, t_after, side="right") - 1
            known = (i1 >= (1 if self._hb_trimmed else 0)) & (i2 >= i1)
            i1c, i2c = np.maximum(i1, 0), np.maximum(i2, 0)
            k = self._hb_cum[i2c] - self._hb_cum[i1c]
            span = hb_t[i2c] - hb_t[i1c]
            no_hb_wrap = span < (k + SEQ_MODULO - 0.5) * p_hb
            most = (k + 1) * p_hb * HB_MARGIN / p_tm
            return known & no_hb_wrap & (most < steps + SEQ_MODULO)
        return resolve

    # -- result ------------------------------------------------------------
    def state_sources(self) -> dict:
        """Window samples per state source (logstate.SOURCES names), and the
        one-line label: the sources that gave states, best first. Samples
        without TelemetryD take the timeline's state: "Command frames" when
        the log has Command frames for the node (before the first one only
        heartbeats had spoken, but the method is the same), else the
        "heartbeat" fallback."""
        by = dict(self.by_source)
        timeline = by.pop(SRC_COMMANDS, 0) + by.pop(SRC_HEARTBEAT, 0)
        if timeline:
            by[SRC_COMMANDS if self.timeline.commands else SRC_HEARTBEAT] = timeline
        counts = {SOURCES[k]: n for k, n in sorted(by.items())}
        known = [SOURCES[k] for k in sorted(by) if k != SRC_NONE]
        return {"counts": counts, "label": " + ".join(known) if known else SOURCES[SRC_NONE]}

    def result(self) -> dict:
        self.finish()

        def rel(ts):
            return ts - self.t0
        gaps = [{"message": s.name, "t_s": rel(g.timestamp), "after_seq": g.before,
                 "seq": g.after, "lost": g.missing}
                for s in self.seq.values() for g in s.gaps]
        gaps.sort(key=lambda p: p["t_s"])
        pauses = [{"message": s.name, "t_s": rel(p.timestamp), "after_seq": p.before,
                   "seq": p.after, "interval_s": p.interval_s, "pause_s": p.extra_s,
                   "lost": p.missing}
                  for s in self.seq.values() for p in s.pauses]
        pauses.sort(key=lambda p: p["t_s"])
        unresolved = [{"message": s.name, "t_s": rel(p.timestamp), "after_seq": p.before,
                       "seq": p.after, "interval_s": p.interval_s, "lost": p.missing,
                       "lost_if_the_time_is_right": p.missing_by_time}
                      for s in self.seq.values() for p in s.unresolved]
        unresolved.sort(key=lambda p: p["t_s"])
        per = {name: s.result() for name, s in self.seq.items()}
        hb = self.hb_counter.result()
        stretches = [{"start_t_s": r[0], "end_t_s": r[1], "state": r[2],
                      "name": _choice_name(self.choices["State"], r[2]), "samples": r[3],
                      "rms_error_m_per_s": math.sqrt(r[4] / r[3]) if r[3] else None,
                      "max_error_m_per_s": r[5] if r[3] else None, "max_error_t_s": r[6]}
                     for r in self.stretches]
        states = self.window.states
        src = self.state_sources()
        return {
            "tracking": {
                "rms_error_m_per_s": math.sqrt(self.err_sumsq / self.err_n) if self.err_n else None,
                "max_error_m_per_s": self.err_max if self.err_n else None,
                "max_error_t_s": self.err_max_t,
                "samples": self.err_n,
                "t_start_s": self.window.t_start_s,
                "t_end_s": self.window.t_end_s if math.isfinite(self.window.t_end_s) else None,
                "edge_window_s": self.window.edge_window_s,
                "exclude": [list(x) for x in self.window.exclude],
                "states": None if states is None else
                [_choice_name(self.choices["State"], s) for s in states],
                "state_source": src["label"],
                "state_source_mode": self.window.state_source,
                "state_sources": src["counts"],
                "command_frames": self.commands,
                "samples_by_state": {_choice_name(self.choices["State"], k): n
                                     for k, n in sorted(self.by_state.items())},
                "samples_in_other_states": self.samples_not_selected,
                "stopping_left_out": (self.by_state.get(STATE_STOPPING, 0)
                                      if states is not None and STATE_STOPPING not in states
                                      else 0),
                "stretch_count": self.stretch_count,
                "stretches": stretches,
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
            "axis": {
                "samples": self.d_frames,
                "position_samples": self.position.n,
                "position_min_m": self.position.min if self.position.n else None,
                "position_max_m": self.position.max if self.position.n else None,
                "position_final_m": self.position_final,
                "flags": {k: self.axis_flags.get(k, 0) for k in AXIS_FLAGS},
            },
            "telemetry": {
                "frames": sum(s.count for s in self.seq.values()),
                "seq_gaps": sum(s.gap_count for s in self.seq.values()),
                "frames_lost": sum(s.missing for s in self.seq.values()),
                "duplicates": sum(s.duplicates for s in self.seq.values()),
                "per_message": per,
                "gaps": gaps,
                "pauses": {"count": sum(s.pause_count for s in self.seq.values()),
                           "longest_s": max((s.longest_pause_s for s in self.seq.values()
                                             if s.pause_count), default=None),
                           "positions": pauses},
                "unresolved": {"count": sum(s.unresolved_count for s in self.seq.values()),
                               "resolved_by_heartbeat": sum(s.resolved_count
                                                            for s in self.seq.values()),
                               "positions": unresolved},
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
                "counter_unresolved": hb["unresolved"],
                "flags": dict(sorted(self.flags.items())),
            },
            "states": self.states,
            "sample_states": self.sample_states,
            "sample_state_changes": self.sample_state_changes,
            "faults": self.faults,
            "nonfinite": dict(sorted(self.nonfinite.items())),
        }


def _range(r: Running, final=None) -> dict:
    out = {"min": r.min if r.n else None, "max": r.max if r.n else None,
           "samples": r.n}
    if final is not None or r.n == 0:
        out["final"] = final
    return out


class LogReport:
    """Feeds on logio.FrameBatch batches; ``result()`` gives the report.

    Times in the result are seconds after the time origin: the first frame's
    timestamp (origin='first') or 0 (origin='zero', for simulation logs).
    ``warn(source, where, text)`` gets the problems found in the frames.
    """

    def __init__(self, db, window: Window = Window(), bitrate: float = 1e6,
                 stuffing: str = "count", node: Optional[int] = None,
                 origin: str = "first", heartbeat_period_s: Optional[float] = None,
                 telemetry_period_s: Optional[float] = None, warn=None, source: str = ""):
        self.window = window
        self.decoder = Decoder(db)
        self.bus = BusLoad(bitrate=bitrate, stuffing=stuffing)
        self.node = node
        self.origin = origin
        self.warn = warn
        self.source = source
        self.t0: Optional[float] = None if origin == "first" else 0.0
        self.hb_period = heartbeat_period_s or _cycle_s(db, "Heartbeat", 0.1)
        self.tm_period = telemetry_period_s        # None: measured from the log
        self.arrivals: dict = {}
        self.nodes: dict[int, NodeStats] = {}
        self.unknown: dict = {}
        self.decode_errors: dict = {}
        self.invalid_heartbeats: dict[int, int] = {}
        self.frames = 0
        self.remote_frames = 0
        self._pos = 0
        hb = db.get_message_by_name("Heartbeat")
        self._choices = {s.name: {int(k): str(v) for k, v in (s.choices or {}).items()}
                         for s in hb.signals}
        self._warned: dict = {}

    def _warn(self, where: str, text: str) -> None:
        if self.warn is not None:
            self.warn(self.source, where, text)

    def add_batch(self, batch) -> None:
        n = len(batch)
        if n == 0:
            return
        if self.t0 is None:
            self.t0 = float(batch.t[0])
        pos = self._pos + np.arange(n, dtype=np.int64)
        self._pos += n
        self.bus.add_batch(batch)
        ok = ~batch.err
        self.frames += int(np.count_nonzero(ok))
        self.remote_frames += int(np.count_nonzero(batch.rtr & ok))
        idx = np.flatnonzero(ok)
        if idx.size == 0:
            return
        keys = (batch.ext[idx].astype(np.uint64) << np.uint64(32)) | batch.arb[idx].astype(np.uint64)
        uniq, inverse, counts = np.unique(keys, return_inverse=True, return_counts=True)
        order = np.argsort(inverse, kind="stable")
        bounds = np.concatenate(([0], np.cumsum(counts)))
        specs = []
        for u, key in enumerate(uniq):
            ext, arb = bool(int(key) >> 32), int(key) & 0xFFFFFFFF
            spec, node = self.decoder.lookup(arb, ext)
            specs.append(spec)
            arr = self.arrivals.get((ext, arb))
            if arr is None:
                arr = self.arrivals[(ext, arb)] = Arrivals(
                    spec.name if spec is not None else None, node, format_id(arb, ext), ext)
            arr.add_times(batch.t[idx[order[bounds[u]:bounds[u + 1]]]])
            if spec is None:
                self.unknown[(ext, arb)] = self.unknown.get((ext, arb), 0) + int(counts[u])
        # the DBC's messages of the drive nodes, a message of a node at a time,
        # and the master's Command frames (to a node, or broadcast)
        by_message: dict = {}
        commands: dict = {}                    # node -> [rows]; BROADCAST_NODE: all
        for u, spec in enumerate(specs):
            if spec is None:
                continue
            rows = idx[order[bounds[u]:bounds[u + 1]]]
            rows = rows[~batch.rtr[rows]]
            if rows.size == 0:
                continue
            short = rows[batch.dlc[rows] < spec.length]
            if short.size:
                key = (bool(batch.ext[rows[0]]), int(batch.arb[rows[0]]))
                self.decode_errors[key] = self.decode_errors.get(key, 0) + int(short.size)
                rows = rows[batch.dlc[rows] >= spec.length]
            node = int(batch.arb[rows[0]]) >> 5 if rows.size and not batch.ext[rows[0]] else None
            if rows.size == 0 or node is None:
                continue
            if spec.name in ("Command", "CommandBroadcast"):
                if node == BROADCAST_NODE or (NODE_MIN <= node <= NODE_MAX and (
                        self.node is None or node == self.node)):
                    commands.setdefault(node, []).append((spec, rows))
                continue
            if (not NODE_MIN <= node <= NODE_MAX
                    or (self.node is not None and node != self.node)
                    or spec.name not in SAMPLE_NAMES + ("Heartbeat",)):
                continue
            by_message.setdefault(node, []).append((spec, np.sort(rows)))
        # heartbeats first, then B, C, D, then A (the samples take D's State)
        rank = {"Heartbeat": 0, "TelemetryB": 1, "TelemetryC": 2, TELEMETRY_D: 3,
                "TelemetryA": 4}
        broadcast = commands.pop(BROADCAST_NODE, [])
        for node in sorted(set(by_message) | (set(commands) & set(self.nodes))
                           | (set(self.nodes) if broadcast else set())):
            items = [(spec, rows, decode_arrays(spec, batch.data[rows])) for spec, rows in
                     sorted(by_message.get(node, []), key=lambda it: rank[it[0].name])]
            valid_hb = None
            if items and items[0][0].name == "Heartbeat":
                valid_hb = self._valid_heartbeats(node, items[0][2], batch, items[0][1])
                if not valid_hb.any():
                    items = items[1:]
            if not items and node not in self.nodes:
                continue                  # nothing of a drive (random heartbeat ids)
            stats = self._stats(node)
            ev_rows, ev_kind, ev_val = [], [], []
            for spec, rows in commands.get(node, []) + broadcast:
                code = decode_arrays(spec, batch.data[rows])["Command"].astype(np.int64)
                ev_rows.append(rows)
                ev_kind.append(np.full(rows.size, EV_COMMAND))
                ev_val.append(code)
            for spec, rows, sig in items:
                where = (lambda i, rows=rows: batch.where_text(int(rows[i])))
                if spec.name == "Heartbeat":
                    valid = valid_hb
                    hb_sig = {k: v[valid] for k, v in sig.items()}
                    stats.add_heartbeats(batch.t[rows[valid]], pos[rows[valid]], hb_sig)
                    ev_rows.append(rows[valid])
                    ev_kind.append(np.full(int(np.count_nonzero(valid)), EV_HEARTBEAT))
                    ev_val.append(hb_sig["State"].astype(np.int64))
                    continue
                if spec.name == "TelemetryA":
                    self._events(stats, pos, ev_rows, ev_kind, ev_val)
                    ev_rows = None
                    stats.add_samples(batch.t[rows], pos[rows], sig, where)
                else:
                    stats.add_telemetry(spec.name, batch.t[rows], pos[rows], sig, where)
            if ev_rows is not None:
                self._events(stats, pos, ev_rows, ev_kind, ev_val)
                stats.join_pending()
        for stats in self.nodes.values():
            stats.end_batch()

    @staticmethod
    def _events(stats: NodeStats, pos, rows: list, kind: list, val: list) -> None:
        """Heartbeats and Command frames of a node into its state timeline,
        in log order."""
        if not rows:
            stats.set_events(np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64),
                             np.zeros(0, dtype=np.int64))
            return
        r = np.concatenate(rows)
        order = np.argsort(r, kind="stable")
        stats.set_events(pos[r[order]], np.concatenate(kind)[order],
                         np.concatenate(val)[order])

    def _valid_heartbeats(self, node: int, sig: dict, batch, rows) -> np.ndarray:
        """Heartbeats whose State and FaultCode are codes of the DBC's tables;
        others (random traffic on a heartbeat id) are counted and warned
        about, and never shown as drive states."""
        valid = np.isin(sig["State"], list(self._choices["State"])) & \
            np.isin(sig["FaultCode"], list(self._choices["FaultCode"]))
        bad = np.flatnonzero(~valid)
        if bad.size:
            self.invalid_heartbeats[node] = self.invalid_heartbeats.get(node, 0) + int(bad.size)
            done = self._warned.get(node, 0)
            for i in bad[:max(0, WARN_EACH - done)]:
                self._warn(batch.where_text(int(rows[i])),
                           f"node {node} Heartbeat State = {int(sig['State'][i])}, FaultCode = "
                           f"{int(sig['FaultCode'][i])}: not a drive's heartbeat (left out)")
            self._warned[node] = done + int(bad.size)
        return valid

    def _stats(self, node: int) -> NodeStats:
        stats = self.nodes.get(node)
        if stats is None:
            stats = self.nodes[node] = NodeStats(
                node, self.window, self.hb_period, self.tm_period, self.t0, self._choices,
                warn=self._warn)
        return stats

    def result(self, source: str = "") -> dict:
        nodes = sorted(self.nodes)
        with_hb = [n for n in nodes if self.nodes[n].hb_count]
        chosen = self.node if self.node is not None else (
            (with_hb or nodes)[0] if nodes else None)
        stats = self.nodes.get(chosen) if chosen is not None else None
        if stats is None:
            stats = NodeStats(chosen or 0, self.window, self.hb_period, self.tm_period,
                              self.t0 or 0.0, self._choices)
        out = {"source": source, "node": chosen, "nodes_seen": nodes,
               "time_origin_s": self.t0, "frames": self.frames,
               "remote_frames": self.remote_frames}
        out.update(stats.result())
        out["heartbeat"]["invalid"] = self.invalid_heartbeats.get(chosen, 0)
        out["invalid_heartbeats"] = [{"node": n, "count": c}
                                     for n, c in sorted(self.invalid_heartbeats.items())]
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
