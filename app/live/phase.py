"""Phase lock of the control loop to the participant's input, so a new stick value does not
wait most of a period for the next tick.

A browser sends input on its page's 60 Hz timer, at about the loop's own rate but at
an arbitrary phase: with a free-running loop an input waits anywhere from 0 to one
period (16.7 ms) before a tick uses it. :class:`PhaseLock` moves the loop's
deadlines, a little at each tick, until ticks start ``lead_s`` after the input
arrives. It changes the phase only: each shift is at most ``max_shift`` of a
period, so the loop's rate never deviates more than that from nominal, and a
client whose rate is further off (a 50 Hz or a 59 Hz display) is simply not
followed (the wrapped errors average out).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class PhaseLockConfig:
    """lead_s: wanted time from an input's arrival to the start of the tick using it [s];
    gain: fraction of the phase error corrected per tick; max_shift: the largest shift of
    one deadline, as a fraction of the period.

    The lead is the room for jitter in the input's arrival: an input later than that
    misses its tick and waits a whole period. With 8 sessions on 2 cores (``bench live``)
    a lead of 2 ms gave an input-to-flush p99 of 4.3 to 4.9 ms in 3 runs of 5 and 17 to
    21 ms in the other 2; 5 ms gave 7.4 to 9.1 ms in 3 of 3, for a median 3 ms longer
    (5.9 ms)."""

    lead_s: float = 0.005
    gain: float = 0.2
    max_shift: float = 0.005


class PhaseLock:
    """Call :meth:`shift` once per tick; add its result to the next deadline [s]."""

    def __init__(self, period_s: float, config: PhaseLockConfig = PhaseLockConfig()) -> None:
        if not period_s > 0:
            raise ValueError(f"period_s must be positive, got {period_s}")
        if not 0 <= config.lead_s < period_s or not 0 < config.gain <= 1 or not 0 <= config.max_shift < 0.5:
            raise ValueError(f"bad phase lock settings {config} for a period of {period_s} s")
        self.period_s, self.config = period_s, config
        self._last_arrival = -math.inf
        self.error_s = 0.0  # the last phase error [s]: the tick started this much later than wanted

    def shift(self, arrival: float, tick_start: float) -> float:
        """The shift [s] of the next deadline (negative: earlier), given the arrival time of the
        input this tick used and the tick's start [s, same clock]. Zero for an input already
        seen (held), never received (-inf) or older than a period."""
        if not math.isfinite(arrival) or arrival == self._last_arrival:
            return 0.0
        self._last_arrival = arrival
        waited = tick_start - arrival
        if not 0.0 <= waited < self.period_s:
            return 0.0
        p = self.period_s
        error = (waited - self.config.lead_s + p / 2) % p - p / 2  # wrapped into [-p/2, p/2)
        self.error_s = error
        cap = self.config.max_shift * p
        return -min(max(self.config.gain * error, -cap), cap)
