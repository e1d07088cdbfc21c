"""Per-tick timing of a fixed-rate loop: achieved rate, missed deadlines, tick durations."""

from __future__ import annotations

import threading
from collections import deque
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TimingStats:
    """A snapshot over the last ``window`` ticks.

    ticks: ticks since the loop started; missed: ticks that ended after their deadline;
    skipped: deadlines given up when the loop fell more than a few periods behind;
    rate_hz: achieved tick rate [1/s]; tick_p50_ms, tick_p99_ms, tick_max_ms: work per
    tick [ms] (not counting the wait for the next deadline); period_ms: the target [ms];
    last_tick_s: when the last tick began [s, the loop's perf_counter], so that two
    snapshots taken at different times give the rate between them.
    """

    ticks: int
    missed: int
    skipped: int
    rate_hz: float
    tick_p50_ms: float
    tick_p99_ms: float
    tick_max_ms: float
    period_ms: float
    last_tick_s: float

    def as_dict(self) -> dict[str, float | int]:
        return dict(self.__dict__)


class TickTimer:
    """Collects tick start times [s, perf_counter] and durations [s]; thread-safe reads."""

    def __init__(self, period_s: float, window: int = 600) -> None:
        self.period_s = period_s
        self._starts: deque[float] = deque(maxlen=window)
        self._durations: deque[float] = deque(maxlen=window)
        self._lock = threading.Lock()
        self.ticks = 0
        self.missed = 0
        self.skipped = 0

    def record(self, start: float, duration: float, late: bool) -> None:
        """One tick that began at ``start`` and worked ``duration`` [s]; ``late``: it ended
        after its deadline."""
        with self._lock:
            self._starts.append(start)
            self._durations.append(duration)
            self.ticks += 1
            self.missed += bool(late)

    def skip(self, periods: int) -> None:
        with self._lock:
            self.skipped += periods

    def stats(self) -> TimingStats:
        with self._lock:
            starts = list(self._starts)
            durations = np.array(self._durations, dtype=np.float64) * 1e3
            ticks, missed, skipped = self.ticks, self.missed, self.skipped
        rate = (len(starts) - 1) / (starts[-1] - starts[0]) if len(starts) > 1 and starts[-1] > starts[0] else 0.0
        if len(durations):
            p50, p99 = np.percentile(durations, [50, 99])
            worst = float(durations.max())
        else:
            p50 = p99 = worst = 0.0
        return TimingStats(ticks, missed, skipped, float(rate), float(p50), float(p99), worst,
                           self.period_s * 1e3, starts[-1] if starts else 0.0)
