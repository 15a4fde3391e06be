"""Sequence counters: the telemetry Seq and the heartbeat Counter.

Both step by one per sample (per heartbeat) modulo 256. One tracker, one
rule, used by epac-master (live) and epac-log (logs).
"""

from __future__ import annotations

import dataclasses
import math

SEQ_MODULO = 256       # telemetry Seq and heartbeat Counter wrap here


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

    ``update(value, t)`` once per frame in arrival order. Without a period
    (``period_s`` None) or without timestamps a gap is the counter
    difference, at most modulo - 1, and a repeated value is a duplicate.
    With ``period_s`` (the nominal time per step) and timestamps, the period
    is refined from the steps of 1 that take less than 1.5 periods, and a
    gap is resolved from the elapsed time (the step count congruent to the
    counter difference that is nearest to elapsed / period, so whole wraps
    are counted); a repeated value is then a duplicate only when less than
    half a wrap of time has passed. Only the first ``keep`` gaps are stored
    (all are counted).
    """

    def __init__(self, name: str = "", modulo: int = SEQ_MODULO,
                 period_s: float | None = None, keep: int = 1000):
        self.name = name
        self.modulo = int(modulo)
        self.nominal_period_s = period_s
        self.keep = keep
        self.count = 0            # values seen
        self.duplicates = 0       # values equal to the previous one
        self.gap_count = 0        # number of gaps
        self.missing = 0          # values missing in all gaps
        self.gaps: list[SeqGap] = []
        self.last: int | None = None
        self.last_t: float | None = None
        self._period_n = 0
        self._period_mean = 0.0

    @property
    def period_s(self) -> float | None:
        """The refined period once three steps were measured, else the
        nominal one (None without)."""
        if self._period_n >= 3:
            return self._period_mean
        return self.nominal_period_s

    def update(self, value: int, t: float | None = None) -> int:
        """Feed one value; returns how many values were skipped before it."""
        value = int(value) % self.modulo
        skipped = 0
        if self.last is not None:
            diff = (value - self.last) % self.modulo
            timed = (t is not None and self.last_t is not None
                     and self.nominal_period_s is not None)
            dt = (t - self.last_t) if timed else math.nan
            period = self.period_s or 0.0
            if diff == 1 and timed and dt < 1.5 * period:
                if dt > 0:
                    self._period_n += 1
                    self._period_mean += (dt - self._period_mean) / self._period_n
            elif diff == 0 and (not timed or dt < 0.5 * self.modulo * period):
                self.duplicates += 1
            else:
                steps = samples_between(diff, dt, period, self.modulo) if timed \
                    else (diff if diff else self.modulo)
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

    def result(self) -> dict:
        """The counts as a JSON-able dict."""
        return {"frames": self.count, "seq_gaps": self.gap_count,
                "frames_lost": self.missing, "duplicates": self.duplicates,
                "period_s": self.period_s}
