"""How late this machine wakes a sleeping thread: the floor under any missed-deadline figure.

:class:`WakeupProbe` sleeps to a 60 Hz deadline over and over in a thread of the load
generator (a process apart from the server) and records how late it woke. On a machine
shared with other work, wake-ups later than half a period are deadlines a control loop
would miss however little it had to do.
"""

from __future__ import annotations

import threading
import time

import numpy as np


class WakeupProbe:
    """Records wake-up lateness [s] at ``rate_hz`` until :meth:`stop`."""

    def __init__(self, rate_hz: float = 60.0) -> None:
        self.period = 1.0 / rate_hz
        self.times: list[float] = []
        self.lateness: list[float] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="wakeup-probe", daemon=True)

    def start(self) -> WakeupProbe:
        self._thread.start()
        return self

    def _run(self) -> None:
        deadline = time.perf_counter()
        while not self._stop.is_set():
            deadline += self.period
            wait = deadline - time.perf_counter()
            if wait > 0:
                self._stop.wait(wait)
            now = time.perf_counter()
            self.times.append(time.monotonic())
            self.lateness.append(now - deadline)
            if now - deadline > self.period:
                deadline = now

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(2.0)

    def summary(self, start: float = -np.inf, end: float = np.inf) -> dict[str, float | None]:
        """Over wake-ups in [start, end] (time.monotonic()): the share later than half a
        period [%], p99 and max lateness [ms]."""
        late = np.array([x for t, x in zip(self.times, self.lateness) if start <= t <= end]) * 1e3
        if not len(late):
            return {"late_half_period_pct": None, "p99_ms": None, "max_ms": None}
        return {"late_half_period_pct": round(float(np.mean(late > self.period * 500)) * 100, 2),
                "p99_ms": round(float(np.percentile(late, 99)), 2), "max_ms": round(float(late.max()), 1)}
