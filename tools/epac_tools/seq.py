"""Sequence counters: the telemetry Seq and the heartbeat Counter.

Both step by one per sample (per heartbeat) modulo 256. One tracker, one
rule, used by epac-master (live, a frame at a time) and epac-log (logs, in
numpy batches):

* **loss is what the counters say**: a step of d (modulo 256) means d - 1
  values were skipped; a step of 0 is a duplicate. Time never adds loss: a
  sender that pauses is not a sender that lost frames.
* **a pause** is reported as a pause, with its length: a step whose time
  exceeds what its counter step accounts for by at least two periods and
  PAUSE_MIN_S (dt - d x period >= max(2 period, 20 ms)).
* **where the counters cannot tell**: a step whose time is long enough for
  a whole wrap more (dt >= (d + 256 - 1/2) x period, a repeat included) may
  hide 256 k more lost values; it is counted as *unresolved*, with the loss
  the time would suggest, and the loss above still counts only what the
  counters say (epac-log resolves such a telemetry step with the heartbeat
  Counter where it can, logreport.NodeStats).

The period is the nominal one when given (``period_s``), otherwise the
measured one, over the batch being read and the last PERIOD_HISTORY steps
before it: the median interval of the steps of one (a long gap or a pause
does not move it), unless the timestamps come in bursts (that median less
than a quarter of the time over the counter steps), then the time over the
steps (bunched or jittered timestamps keep the total time).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Optional

import numpy as np

SEQ_MODULO = 256       # telemetry Seq and heartbeat Counter wrap here
#: Steps kept from earlier batches for the period estimate.
PERIOD_HISTORY = 256
#: Steps of one needed for their median to count.
PERIOD_MIN_STEPS = 8
#: Timestamps come in bursts when the median step is this much shorter than
#: the time over the steps.
BURST_RATIO = 4.0
#: A pause is at least this much (and two periods) more than the counter
#: step accounts for: a logger that stamps frames in bursts of a few ms is
#: not pausing.
PAUSE_MIN_S = 0.02


@dataclasses.dataclass(frozen=True)
class SeqGap:
    """One hole in a modulo-256 counter (values skipped, by the counter)."""

    index: int          # how many values had been seen before the gap
    before: int         # last value before the gap
    after: int          # first value after the gap
    missing: int        # values skipped
    timestamp: float    # time of the frame after the gap, s (nan if unknown)


@dataclasses.dataclass(frozen=True)
class SeqPause:
    """A step that took longer than its counter step accounts for."""

    index: int          # how many values had been seen before the step
    before: int         # counter value before the step
    after: int          # counter value after it
    timestamp: float    # time of the frame after the step, s
    interval_s: float   # time of the step, s
    extra_s: float      # interval_s - steps x period: the pause, s
    missing: int        # values skipped by the counter (d - 1)
    missing_by_time: int  # values skipped if the time is believed (unresolved steps)


def samples_between(delta_seq: int, dt: float, period: float, modulo: int = SEQ_MODULO) -> int:
    """What the time suggests: the number n = delta + k modulo, k >= 0, of
    sample steps closest to dt / period between two frames whose counters
    differ by delta_seq (mod modulo) and whose times differ by dt. Without a
    usable period or dt, the counter difference alone (a whole wrap for a
    difference of 0). Only an estimate for reports: loss is counted by the
    counters (SeqTracker)."""
    d = delta_seq % modulo
    if not (period and period > 0 and math.isfinite(dt)) or dt <= 0:
        return d if d else modulo
    k = max(0, round((dt / period - d) / modulo))
    n = d + k * modulo
    return n if n else modulo


class SeqTracker:
    """Counts a counter that steps by 1 modulo ``modulo`` (module docstring).

    ``update(value, t)`` once per frame in arrival order, or
    ``update_many(values, times)`` for a batch: the same rule (update is a
    batch of one). ``t`` may be None (no pause or unresolved steps then).
    Only the first ``keep`` gaps, pauses and unresolved steps are stored
    (all are counted).
    """

    def __init__(self, name: str = "", modulo: int = SEQ_MODULO,
                 period_s: Optional[float] = None, keep: int = 1000):
        self.name = name
        self.modulo = int(modulo)
        self.nominal_period_s = period_s
        self.keep = keep
        self.count = 0            # values seen
        self.duplicates = 0       # values equal to the previous one
        self.gap_count = 0        # number of gaps
        self.missing = 0          # values skipped in all gaps (by the counter)
        self.gaps: list[SeqGap] = []
        self.pause_count = 0
        self.pause_total_s = 0.0  # sum of the pauses' extra time
        self.longest_pause_s = 0.0
        self.pauses: list[SeqPause] = []
        self.unresolved_count = 0
        self.unresolved: list[SeqPause] = []
        self.resolved_count = 0   # long steps another counter showed hold no wrap
        self.last: Optional[int] = None
        self.last_t: Optional[float] = None
        self.pause_min_s = PAUSE_MIN_S
        self._hist_dt = np.zeros(0)        # the last steps: their times, s
        self._hist_d = np.zeros(0, dtype=np.int64)   # and their counter steps
        self._estimate: Optional[float] = None

    @property
    def period_s(self) -> Optional[float]:
        """The nominal period if given, else the latest estimate (None
        before one)."""
        return self.nominal_period_s or self._estimate

    @property
    def measured_period_s(self) -> Optional[float]:
        """The latest estimate from the steps (None before one)."""
        return self._estimate

    def update(self, value: int, t: Optional[float] = None) -> int:
        """Feed one value; returns how many values the counter skipped before it."""
        before = self.missing
        self.update_many(np.array([int(value)]), None if t is None else np.array([float(t)]))
        return self.missing - before

    def update_many(self, values, times=None, resolve=None) -> None:
        """Feed a batch of values (and their times, s) in arrival order.

        ``resolve(t_before, t_after, steps)``, if given, is asked about the
        steps that are long enough for a whole wrap more and returns a bool
        array: True where another counter shows that no wrap fits (the step
        is then not unresolved: counted in ``resolved_count``)."""
        vals = np.asarray(values, dtype=np.int64) % self.modulo
        if vals.size == 0:
            return
        ts = None if times is None else np.asarray(times, dtype=float)
        if self.last is None:            # the first value is no step
            prev_v, cur_v = vals[:-1], vals[1:]
            prev_t = None if ts is None else ts[:-1]
            cur_t = None if ts is None else ts[1:]
            base = self.count + 1
        else:
            prev_v, cur_v = np.concatenate(([self.last], vals[:-1])), vals
            prev_t = None if ts is None else np.concatenate(
                ([math.nan if self.last_t is None else self.last_t], ts[:-1]))
            cur_t = ts
            base = self.count
        # index: how many values were seen before the value after the step
        index = base + np.arange(cur_v.size)
        diff = (cur_v - prev_v) % self.modulo
        self.duplicates += int(np.count_nonzero(diff == 0))
        gap = diff > 1
        ngap = int(np.count_nonzero(gap))
        if ngap:
            self.gap_count += ngap
            self.missing += int(np.sum(diff[gap] - 1))
            for i in np.flatnonzero(gap)[:max(0, self.keep - len(self.gaps))]:
                self.gaps.append(SeqGap(
                    int(index[i]), int(prev_v[i]), int(cur_v[i]), int(diff[i] - 1),
                    math.nan if cur_t is None else float(cur_t[i])))
        if ts is not None and diff.size:
            self._timing(diff, cur_t - prev_t, prev_v, cur_v, cur_t, index, prev_t, resolve)
        self.count += vals.size
        self.last = int(vals[-1])
        self.last_t = None if ts is None else float(ts[-1])

    # -- pauses and unresolved steps ---------------------------------------
    def _timing(self, diff, dts, prev_v, cur_v, cur_t, index, prev_t, resolve) -> None:
        ok = np.isfinite(dts)
        use = ok & (diff > 0) & (dts >= 0)
        hist_dt = np.concatenate((self._hist_dt, dts[use]))
        hist_d = np.concatenate((self._hist_d, diff[use]))
        if hist_d.size:
            est = float(np.sum(hist_dt)) / float(np.sum(hist_d))    # time over steps
            ones = hist_dt[(hist_d == 1) & (hist_dt > 0)]
            if ones.size >= PERIOD_MIN_STEPS:
                median = float(np.median(ones))
                # the median step, unless the timestamps come in bursts (then
                # most steps are far shorter than the period, and only time
                # over steps is right); a long gap does not pull the median
                if median >= est / BURST_RATIO:
                    est = median
            if est > 0:
                self._estimate = est
        self._hist_dt = hist_dt[-PERIOD_HISTORY:]
        self._hist_d = hist_d[-PERIOD_HISTORY:]
        period = self.nominal_period_s or self._estimate
        if not period:
            return
        expected = diff * period
        pause = ok & (dts - expected >= max(2.0 * period, self.pause_min_s))
        wrap = ok & (dts >= (diff + self.modulo - 0.5) * period)
        npause = int(np.count_nonzero(pause))
        if npause:
            extra = dts[pause] - expected[pause]
            self.pause_count += npause
            self.pause_total_s += float(np.sum(extra))
            self.longest_pause_s = max(self.longest_pause_s, float(np.max(dts[pause])))
            self._keep_steps(self.pauses, np.flatnonzero(pause), diff, dts, expected,
                             prev_v, cur_v, cur_t, index, period)
        if resolve is not None and wrap.any():
            cand = np.flatnonzero(wrap)
            done = np.asarray(resolve(prev_t[cand], cur_t[cand], diff[cand]), dtype=bool)
            self.resolved_count += int(np.count_nonzero(done))
            wrap[cand[done]] = False
        nwrap = int(np.count_nonzero(wrap))
        if nwrap:
            self.unresolved_count += nwrap
            self._keep_steps(self.unresolved, np.flatnonzero(wrap), diff, dts, expected,
                             prev_v, cur_v, cur_t, index, period)

    def _keep_steps(self, where: list, idx, diff, dts, expected, prev_v, cur_v,
                    cur_t, index, period) -> None:
        for i in idx[:max(0, self.keep - len(where))]:
            d = int(diff[i])
            where.append(SeqPause(
                int(index[i]), int(prev_v[i]), int(cur_v[i]), float(cur_t[i]),
                float(dts[i]), float(dts[i] - expected[i]), max(0, d - 1),
                samples_between(d, float(dts[i]), period, self.modulo) - 1))

    def result(self) -> dict:
        """The counts as a JSON-able dict."""
        return {"frames": self.count, "seq_gaps": self.gap_count,
                "frames_lost": self.missing, "duplicates": self.duplicates,
                "period_s": self.period_s, "pauses": self.pause_count,
                "pause_total_s": self.pause_total_s,
                "longest_pause_s": self.longest_pause_s if self.pause_count else None,
                "unresolved": self.unresolved_count,
                "resolved_by_heartbeat": self.resolved_count}
