"""Input-to-frame latency of a live session: from an input message's arrival to the flush of
the first viser frame that used it.

The loop records, for each new input snapshot it applies, the time between the
message's arrival (``time.monotonic()`` when the network thread stored it) and the
moment right after ``SceneStream.push()`` returned with a frame sent. A held input
(zero-order hold: no new message since the last tick) is not counted again, so the
figure is the server's own delay, not the client's send interval.
"""

from __future__ import annotations

import math
import threading
from collections import deque

import numpy as np


class LatencyWindow:
    """The last ``window`` latencies [s]; thread-safe reads (:meth:`stats`)."""

    def __init__(self, window: int = 600) -> None:
        if window < 1:
            raise ValueError(f"window must be at least 1, got {window}")
        self._values: deque[float] = deque(maxlen=window)
        self._lock = threading.Lock()
        self._last_arrival = -math.inf
        self.count = 0  # latencies recorded since the start

    def frame_sent(self, arrival: float, flushed: float) -> None:
        """A frame was flushed at ``flushed`` [s] using the input that arrived at ``arrival``
        [s, same clock]; counted once per input (a held input is skipped)."""
        if not math.isfinite(arrival) or arrival == self._last_arrival:
            return
        self._last_arrival = arrival
        with self._lock:
            self._values.append(max(0.0, flushed - arrival))
            self.count += 1

    def stats(self) -> dict[str, float | int | None]:
        """``input_to_flush_p50_ms``, ``input_to_flush_p99_ms`` (None before any frame) and
        ``input_to_flush_n`` (latencies recorded since the start)."""
        with self._lock:
            values = np.array(self._values, dtype=np.float64) * 1e3
            count = self.count
        if len(values) == 0:
            return {"input_to_flush_p50_ms": None, "input_to_flush_p99_ms": None, "input_to_flush_n": count}
        p50, p99 = np.percentile(values, [50, 99])
        return {"input_to_flush_p50_ms": round(float(p50), 3), "input_to_flush_p99_ms": round(float(p99), 3),
                "input_to_flush_n": count}
