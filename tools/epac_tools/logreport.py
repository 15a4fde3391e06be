"""The report of a CAN log (`epac-log report`), computed on numpy batches.

``LogReport.add_batch`` takes the frames of a ``logio.FrameBatch`` at once:
bus bits, arrival statistics per id, the DBC's messages decoded with
``protocol.decode_arrays`` (no per-frame cantools call), and per drive node
(``NodeStats``) the telemetry Seq counters, tracking, estimates, heartbeats,
states, faults and the OperationEnabled stretches. Memory stays flat: what
is kept per node is counts, sums and the first MAX_POSITIONS positions.

Which samples count for the tracking figures is ``logstats.Window``: by
default only those the drive's heartbeat shows OperationEnabled (a sample
takes the State of the last heartbeat before it in the log; before the first
heartbeat the state is unknown and the sample does not count), within
--t-start/--t-end, and away from the steps of Vd by --edge-window.

Units: time s, velocity m/s, force N, bristle deflection m, alpha
dimensionless.
"""

from __future__ import annotations

import math
from typing import Callable, Optional

import numpy as np

from .logstats import Arrivals, BusLoad, Running, Window
from .protocol import (NODE_MAX, NODE_MIN, TELEMETRY_NAMES, Decoder, decode_arrays,
                       format_id)
from .seq import SEQ_MODULO, SeqTracker

#: Gap, pause, late-heartbeat and stretch positions kept per report (all are counted).
MAX_POSITIONS = 10000
#: Heartbeats kept to tell telemetry steps longer than a Seq wrap (about 7 min at 10 Hz).
HEARTBEAT_HISTORY = 4096
#: Warnings per kind of problem and node; the rest are counted.
WARN_EACH = 20
#: Margin on the heartbeat period when it bounds the drive's time (the
#: drive counts ticks; the margin is for a period measured from timestamps).
HB_MARGIN = 1.1


def _choice_name(choices: dict, value: int) -> str:
    name = choices.get(int(value))
    return str(name) if name is not None else f"unknown({int(value)})"


class NodeStats:
    """Everything the report says about one drive node, fed in batches."""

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
                    for name in TELEMETRY_NAMES}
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
        # estimates
        self.alpha = Running()
        self.alpha_final: Optional[float] = None
        self.force = Running()
        self.zhat = Running()
        self.eo_sumsq = 0.0
        self.eo_n = 0
        self.nonfinite: dict[str, int] = {}
        self._warned: dict[str, int] = {}
        # heartbeats
        self.hb_count = 0
        self.hb_last_t: Optional[float] = None
        self.hb_max_gap: Optional[float] = None
        self.hb_max_gap_t: Optional[float] = None
        self.hb_late = 0
        self.hb_late_positions: list = []
        self.flags: dict[str, int] = {}
        self.state: Optional[int] = None
        self.fault = 0
        self.states: list = []
        self.faults: list = []
        self._hb_t = np.zeros(0)              # recent heartbeats: times, s
        self._hb_cum = np.zeros(0, dtype=np.int64)   # and Counter steps since the first
        self._hb_trimmed = False
        self._cum = 0
        # stretches of the selected states: [start_t, end_t, state, n, sumsq, max, max_t]
        self.stretches: list = []
        self.stretch_count = 0
        self._open: Optional[int] = None      # index in stretches (or -1 past the limit)
        self._events_pos = np.zeros(0, dtype=np.int64)
        self._events_val = np.zeros(0, dtype=np.int64)
        self._carry = -2                      # stretch in force before this batch; -2 none

    # -- heartbeats --------------------------------------------------------
    def add_heartbeats(self, t: np.ndarray, pos: np.ndarray, sig: dict) -> None:
        """Valid heartbeats of this node (State and FaultCode in the DBC's
        tables), in log order; ``pos`` their frame numbers in the log."""
        n = t.size
        self._events_pos = np.zeros(0, dtype=np.int64)
        self._events_val = np.zeros(0, dtype=np.int64)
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
        events_pos, events_val = [], []
        for i in np.flatnonzero((state != prev_state) | (fault != prev_fault)):
            st, ft = int(state[i]), int(fault[i])
            if st != self.state:
                self.states.append({"t_s": float(t_rel[i]), "node": self.node, "state": st,
                                    "name": _choice_name(self.choices["State"], st)})
                self._stretch_edge(st, float(t_rel[i]), int(pos[i]), events_pos, events_val)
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
        self._events_pos = np.array(events_pos, dtype=np.int64)
        self._events_val = np.array(events_val, dtype=np.int64)

    def _stretch_edge(self, state: int, t_rel: float, pos: int, events_pos, events_val) -> None:
        """The heartbeat at ``pos`` shows ``state``: open or close a stretch."""
        states = self.window.states
        if states is None:
            return
        if self._open is not None:                 # a stretch is one state's
            if self._open >= 0:
                self.stretches[self._open][1] = t_rel
            self._open = None
        if state in states:
            self.stretch_count += 1
            if len(self.stretches) < MAX_POSITIONS:
                self.stretches.append([t_rel, None, state, 0, 0.0, 0.0, None])
                self._open = len(self.stretches) - 1
            else:
                self._open = -1
        events_pos.append(pos)
        events_val.append(-2 if self._open is None else self._open)

    def _stretch_of(self, pos: np.ndarray) -> np.ndarray:
        """The stretch (index; -1 past the limit, -2 none) each frame is in."""
        if self._events_pos.size == 0:
            return np.full(pos.size, self._carry, dtype=np.int64)
        k = np.searchsorted(self._events_pos, pos, side="right") - 1
        return np.where(k >= 0, self._events_val[np.maximum(k, 0)], self._carry)

    def end_batch(self) -> None:
        """The stretch in force carries into the next batch."""
        self._carry = -2 if self._open is None else self._open
        self._events_pos = np.zeros(0, dtype=np.int64)
        self._events_val = np.zeros(0, dtype=np.int64)

    # -- telemetry ---------------------------------------------------------
    def add_telemetry(self, name: str, t: np.ndarray, pos: np.ndarray, sig: dict,
                      where: Callable[[int], str]) -> None:
        """TelemetryA/B/C frames of this node, in log order (``where(i)``
        names the i-th one's place in the log, for warnings)."""
        tracker = self.seq[name]
        tracker.update_many(sig["Seq"], t, resolve=self._resolver(tracker))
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
        if name == "TelemetryA":
            ok = finite["V"] & finite["Vd"]
            self._tracking(t[ok] - self.t0, pos[ok], sig["V"][ok], sig["Vd"][ok])
        elif name == "TelemetryB":
            a = sig["AlphaHat"][finite["AlphaHat"]]
            if a.size:
                self.alpha.add_many(a)
                self.alpha_final = float(a[-1])
            self.force.add_many(sig["U"][finite["U"]])
        else:
            self.zhat.add_many(sig["ZHat"][finite["ZHat"]])
            eo = sig["Eo"][finite["Eo"]]
            self.eo_sumsq += float(np.sum(eo * eo))
            self.eo_n += int(eo.size)

    def _tracking(self, t_rel: np.ndarray, pos: np.ndarray, v: np.ndarray,
                  vd: np.ndarray) -> None:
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
        if w.edge_window_s > 0:
            keep &= ~((t_rel - last_edge) < w.edge_window_s - w.SLACK_S)
        stretch = None
        if w.states is not None:
            stretch = self._stretch_of(pos)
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
    def result(self) -> dict:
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
        return {
            "tracking": {
                "rms_error_m_per_s": math.sqrt(self.err_sumsq / self.err_n) if self.err_n else None,
                "max_error_m_per_s": self.err_max if self.err_n else None,
                "max_error_t_s": self.err_max_t,
                "samples": self.err_n,
                "t_start_s": self.window.t_start_s,
                "t_end_s": self.window.t_end_s if math.isfinite(self.window.t_end_s) else None,
                "edge_window_s": self.window.edge_window_s,
                "states": None if states is None else
                [_choice_name(self.choices["State"], s) for s in states],
                "samples_in_other_states": self.samples_not_selected,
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
        # the DBC's messages of the drive nodes, a message of a node at a time
        by_message: dict = {}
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
            if (rows.size == 0 or node is None or not NODE_MIN <= node <= NODE_MAX
                    or (self.node is not None and node != self.node)
                    or spec.name not in TELEMETRY_NAMES + ("Heartbeat",)):
                continue
            by_message.setdefault(node, []).append((spec, np.sort(rows)))
        for node, items in sorted(by_message.items()):
            items.sort(key=lambda it: it[0].name != "Heartbeat")    # heartbeats first
            for spec, rows in items:
                sig = decode_arrays(spec, batch.data[rows])
                if spec.name == "Heartbeat":
                    valid = self._valid_heartbeats(node, sig, batch, rows)
                    if not valid.any():
                        continue
                    stats = self._stats(node)
                    stats.add_heartbeats(batch.t[rows[valid]], pos[rows[valid]],
                                         {k: v[valid] for k, v in sig.items()})
                else:
                    stats = self._stats(node)
                    stats.add_telemetry(spec.name, batch.t[rows], pos[rows], sig,
                                        lambda i, rows=rows: batch.where_text(int(rows[i])))
        for stats in self.nodes.values():
            stats.end_batch()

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
