"""CPU and memory of a process and its descendants from ``/proc`` (Linux), sampled in a
background thread.

CPU is user + system time from ``/proc/<pid>/stat`` (all threads), as a percentage
of one core over each interval; memory is the resident set (RSS) from
``/proc/<pid>/statm``. The server runs each live session in a worker process
(``app.live.worker``), so both are summed over the process tree: a worker counts
from the first sample that sees it.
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


def process_tree(pid: int) -> list[int]:
    """``pid`` and every descendant still running (from ``/proc/*/task/*/children``)."""
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        try:
            for task in os.listdir(f"/proc/{p}/task"):
                with open(f"/proc/{p}/task/{task}/children") as f:
                    todo.extend(int(c) for c in f.read().split())
        except OSError:
            continue  # it ended meanwhile
    return out


def tree_usage(pid: int) -> dict[int, tuple[float, int]]:
    """CPU seconds and RSS [bytes] of each process of ``pid``'s tree (OSError if ``pid`` is gone)."""
    usage = {pid: (cpu_seconds(pid), rss_bytes(pid))}
    for p in process_tree(pid)[1:]:
        try:
            usage[p] = (cpu_seconds(p), rss_bytes(p))
        except OSError:
            pass
    return usage


@dataclass
class ProcessSamples:
    """Per interval: its end [s, monotonic], CPU [% of one core] of the tree and of the root
    process alone, RSS [bytes] of the tree at its end."""

    times: list[float] = field(default_factory=list)
    cpu_pct: list[float] = field(default_factory=list)
    rss: list[int] = field(default_factory=list)
    root_cpu_pct: list[float] = field(default_factory=list)

    def between(self, start: float, end: float) -> ProcessSamples:
        keep = [i for i, t in enumerate(self.times) if start <= t <= end]
        return ProcessSamples([self.times[i] for i in keep], [self.cpu_pct[i] for i in keep],
                              [self.rss[i] for i in keep], [self.root_cpu_pct[i] for i in keep])

    def summary(self) -> dict[str, float | int | None]:
        """Median and max CPU, RSS at the start, end and max [MB], and the growth [%] of the
        last tenth of the samples over the first tenth (medians of each)."""
        if not self.times:
            return {"samples": 0, "cpu_pct_median": None, "root_cpu_pct_median": None, "cpu_pct_max": None,
                    "rss_mb_start": None,
                    "rss_mb_end": None, "rss_mb_max": None, "rss_growth_pct": None}
        rss = np.array(self.rss, dtype=np.float64) / 2 ** 20
        k = max(1, len(rss) // 10)
        first, last = float(np.median(rss[:k])), float(np.median(rss[-k:]))
        return {"samples": len(self.times), "cpu_pct_median": round(float(np.median(self.cpu_pct)), 1),
                "root_cpu_pct_median": round(float(np.median(self.root_cpu_pct)), 1),
                "cpu_pct_max": round(float(np.max(self.cpu_pct)), 1), "rss_mb_start": round(first, 1),
                "rss_mb_end": round(last, 1), "rss_mb_max": round(float(rss.max()), 1),
                "rss_growth_pct": round(100.0 * (last - first) / first, 2)}


class ProcessSampler:
    """Samples ``pid``'s process tree every ``interval_s`` [s] until :meth:`stop`; a vanished
    ``pid`` ends it. ``processes``: how many processes the last sample summed."""

    def __init__(self, pid: int, interval_s: float = 1.0) -> None:
        self.pid, self.interval_s = pid, interval_s
        self.samples = ProcessSamples()
        self.processes = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"procstat-{pid}", daemon=True)

    def start(self) -> ProcessSampler:
        self._thread.start()
        return self

    def _run(self) -> None:
        try:
            last_t, last = time.monotonic(), tree_usage(self.pid)
            while not self._stop.wait(self.interval_s):
                t, now = time.monotonic(), tree_usage(self.pid)
                used = sum(cpu - last[p][0] for p, (cpu, _) in now.items() if p in last)
                self.samples.times.append(t)
                self.samples.cpu_pct.append(100.0 * used / max(t - last_t, 1e-9))
                self.samples.root_cpu_pct.append(100.0 * (now[self.pid][0] - last[self.pid][0]) / max(t - last_t, 1e-9))
                self.samples.rss.append(sum(rss for _, rss in now.values()))
                self.processes = len(now)
                last_t, last = t, now
        except OSError:
            return  # the process ended

    def stop(self) -> ProcessSamples:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(5.0)
        return self.samples
