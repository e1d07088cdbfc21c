"""A clock that moves only when told, for running a live session's loop tick by tick.

A :class:`~app.live.runtime.SessionRuntime` normally reads ``time.monotonic`` and
runs its loop on a thread of its own at the control rate. Given a
:class:`ManualClock` it starts no thread: nothing happens until
:meth:`~app.live.runtime.SessionRuntime.step` runs ticks, each at the clock's time,
moving the clock on by one control period after each. Trial times, pauses, stale
input and sample counts then come out exact, whatever the machine's load.
"""

from __future__ import annotations

import threading


class ManualClock:
    """Monotonic time [s] that changes only through :meth:`advance` (thread-safe).

    Kept in whole nanoseconds, so that steps add up without drift: a step of 1/60 s
    is 16 666 667 ns and 60 of them are a hair over 1 s (1.00000002 s), never under.
    """

    def __init__(self, start_s: float = 1000.0) -> None:
        self._ns = round(start_s * 1e9)
        self._lock = threading.Lock()

    def now(self) -> float:
        """The time now [s]."""
        return self._ns / 1e9

    def advance(self, dt_s: float) -> float:
        """Move the clock on by ``dt_s`` [s] (not negative); returns the new time [s]."""
        if not dt_s >= 0:
            raise ValueError(f"a clock only moves forward, got {dt_s!r} s")
        with self._lock:
            self._ns += round(dt_s * 1e9)
            return self._ns / 1e9
