"""CPU and memory of a process from ``/proc`` (Linux), sampled in a background thread.

CPU is user + system time from ``/proc/<pid>/stat`` (all threads), as a percentage
of one core over each interval; memory is the resident set (RSS) from
``/proc/<pid>/statm``.
"""

from __future__ import annotations

import os
import threading
import time
from dataclasses import dataclass, field

import numpy as np

CLOCK_TICKS = os.sysconf("SC_CLK_TCK")
PAGE_BYTES = os.sysconf("SC_PAGE_SIZE")


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of ``pid`` so far [s] (OSError if it is gone)."""
    with open(f"/proc/{pid}/stat") as f:
        text = f.read()
    fields = text[text.rindex(")") + 2:].split()  # the command name may hold spaces
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS  # utime, stime: fields 14 and 15


def rss_bytes(pid: int) -> int:
    """Resident set size of ``pid`` [bytes]."""
    with open(f"/proc/{pid}/statm") as f:
        return int(f.read().split()[1]) * PAGE_BYTES


@dataclass
class ProcessSamples:
    """Per interval: its end [s, monotonic], CPU [% of one core], RSS [bytes] at its end."""

    times: list[float] = field(default_factory=list)
    cpu_pct: list[float] = field(default_factory=list)
    rss: list[int] = field(default_factory=list)

    def between(self, start: float, end: float) -> ProcessSamples:
        keep = [i for i, t in enumerate(self.times) if start <= t <= end]
        return ProcessSamples([self.times[i] for i in keep], [self.cpu_pct[i] for i in keep],
                              [self.rss[i] for i in keep])

    def summary(self) -> dict[str, float | int | None]:
        """Median and max CPU, RSS at the start, end and max [MB], and the growth [%] of the
        last tenth of the samples over the first tenth (medians of each)."""
        if not self.times:
            return {"samples": 0, "cpu_pct_median": None, "cpu_pct_max": None, "rss_mb_start": None,
                    "rss_mb_end": None, "rss_mb_max": None, "rss_growth_pct": None}
        rss = np.array(self.rss, dtype=np.float64) / 2 ** 20
        k = max(1, len(rss) // 10)
        first, last = float(np.median(rss[:k])), float(np.median(rss[-k:]))
        return {"samples": len(self.times), "cpu_pct_median": round(float(np.median(self.cpu_pct)), 1),
                "cpu_pct_max": round(float(np.max(self.cpu_pct)), 1), "rss_mb_start": round(first, 1),
                "rss_mb_end": round(last, 1), "rss_mb_max": round(float(rss.max()), 1),
                "rss_growth_pct": round(100.0 * (last - first) / first, 2)}


class ProcessSampler:
    """Samples ``pid`` every ``interval_s`` [s] until :meth:`stop`; a vanished process ends it."""

    def __init__(self, pid: int, interval_s: float = 1.0) -> None:
        self.pid, self.interval_s = pid, interval_s
        self.samples = ProcessSamples()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"procstat-{pid}", daemon=True)

    def start(self) -> ProcessSampler:
        self._thread.start()
        return self

    def _run(self) -> None:
        try:
            last_t, last_cpu = time.monotonic(), cpu_seconds(self.pid)
            while not self._stop.wait(self.interval_s):
                t, cpu = time.monotonic(), cpu_seconds(self.pid)
                self.samples.times.append(t)
                self.samples.cpu_pct.append(100.0 * (cpu - last_cpu) / max(t - last_t, 1e-9))
                self.samples.rss.append(rss_bytes(self.pid))
                last_t, last_cpu = t, cpu
        except OSError:
            return  # the process ended

    def stop(self) -> ProcessSamples:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(5.0)
        return self.samples
