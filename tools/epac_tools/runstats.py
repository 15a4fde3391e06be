"""epac-master run statistics: what the run summary reports, fed with every
decoded frame of the node in the Notifier thread, and the summary itself
(as a dict for --json and as text).

Figures: telemetry samples (complete when A, B and C of one Seq arrived,
and D from a drive that sends TelemetryD, protocol 4), Seq gaps per message
(``seq.SeqTracker``), tracking |V - Vd| and the AlphaHat range while the
drive is enabled and the scenario streams (a sample with a TelemetryD counts
only if its State is OperationEnabled: a Stopping ramp or a fault the sender
has not seen yet are left out), the heartbeat Counter, its intervals and
the faults seen.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from .link import PROG, Link
from .protocol import (SAMPLE_NAMES, STATE_ENABLED, STATE_FAULT, STATE_QUICKSTOP,
                       TELEMETRY_D, TELEMETRY_NAMES, Decoded)
from .seq import SeqTracker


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
        self.seq = {n: SeqTracker() for n in TELEMETRY_NAMES}   # + TelemetryD once seen
        self.samples = 0              # distinct Seq values seen
        self.complete = 0             # samples with A, B and C (and D from a protocol-4 drive)
        self._cur_seq: int | None = None
        self._cur_mask = 0
        self._cur_e: float | None = None   # this sample's V - Vd, waiting for its TelemetryD
        self.d_seen = False
        self.not_enabled = 0          # window samples whose TelemetryD State was not enabled
        self.track = _Track()
        self.nonfinite = 0            # NaN/inf V, Vd or AlphaHat left out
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
        if d.name in SAMPLE_NAMES:
            s = d.signals
            if d.name == TELEMETRY_D and not self.d_seen:
                self.d_seen = True
                self.seq[TELEMETRY_D] = SeqTracker()
            self.seq[d.name].update(s["Seq"])
            bit = 1 << SAMPLE_NAMES.index(d.name)
            if s["Seq"] != self._cur_seq or self._cur_mask & bit:
                self._finish_sample()
                self._cur_seq = s["Seq"]
                self.samples += 1
                if self.window:
                    self.window_samples += 1
            self._cur_mask |= bit
            if d.name == TELEMETRY_D:
                # the sample's own state decides whether its error counts
                if self._cur_e is not None:
                    if s["State"] == STATE_ENABLED:
                        self.track.add(self._cur_e)
                    else:
                        self.not_enabled += 1
                    self._cur_e = None
            elif self.window:
                if d.name == "TelemetryA":
                    e = s["V"] - s["Vd"]
                    if math.isfinite(e):
                        self._cur_e = e            # counted when its TelemetryD says
                    else:
                        self.nonfinite += 1
                elif d.name == "TelemetryB":
                    a = s["AlphaHat"]
                    if math.isfinite(a):
                        self.alpha_min = min(self.alpha_min, a)
                        self.alpha_max = max(self.alpha_max, a)
                    else:
                        self.nonfinite += 1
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
        want = 0b1111 if self.d_seen else 0b0111
        if self._cur_seq is not None and self._cur_mask & want == want:
            self.complete += 1
        if self._cur_e is not None:        # no TelemetryD (older drive, or lost)
            self.track.add(self._cur_e)
            self._cur_e = None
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
    doc["shutdown"] = {"drain_s": link.drain_s, "frames_read": link.drained,
                       "unread": link.unread}
    doc["rx_buffer_bytes"] = link.rx_buffer_bytes
    doc["pacing"] = dataclasses.asdict(pacing)
    doc["telemetry_samples"] = stats.samples
    doc["telemetry_complete_samples"] = stats.complete
    doc["telemetry_samples_enabled"] = stats.window_samples
    doc["telemetry_nonfinite"] = stats.nonfinite
    doc["seq_gaps"] = {
        name: {"gaps": t.gap_count, "missing": t.missing,
               "duplicates": t.duplicates,
               "where": [{"after_frame": g.index, "before": g.before,
                          "after": g.after, "missing": g.missing}
                         for g in t.gaps]}
        for name, t in stats.seq.items()}
    doc["tracking"] = {"samples": stats.track.n,
                       "left_out_not_enabled": stats.not_enabled,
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
    if doc.get("shutdown", {}).get("unread"):
        add(f"  WARNING: the bus was busier than this master could read: "
            f"{doc['shutdown']['unread']}")
    abc = "A, B, C and D" if "TelemetryD" in doc["seq_gaps"] else "A, B and C"
    add(f"  telemetry samples: {doc['telemetry_samples']} "
        f"({doc['telemetry_complete_samples']} with {abc}; "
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
    if doc.get("telemetry_nonfinite"):
        add(f"  WARNING: {doc['telemetry_nonfinite']} NaN/inf telemetry values "
            "left out of the figures below")
    t = doc["tracking"]
    if t["samples"]:
        add(f"  tracking |V - Vd| (TelemetryA, {t['samples']} samples while "
            f"enabled): RMS {t['rms_m_per_s']:.6g} m/s, max "
            f"{t['max_abs_m_per_s']:.6g} m/s"
            + (f"; {t['left_out_not_enabled']} samples whose TelemetryD State was not "
               "OperationEnabled left out" if t.get("left_out_not_enabled") else ""))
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
