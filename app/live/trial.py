"""A running trial: its clock (the server's, pauses excluded), counters and summary."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any, Literal

from app.sim.controllers import Controller

EndReason = Literal["completed", "aborted"]
SUBTASKS = ("grab", "pour", "dispose")


class TrialClock:
    """Trial time [s] on a monotonic clock (``time.monotonic``), not counting pauses."""

    def __init__(self, duration_s: float, start: float) -> None:
        if not (math.isfinite(duration_s) and duration_s > 0):
            raise ValueError(f"duration_s must be a positive number of seconds, got {duration_s!r}")
        self.duration_s = float(duration_s)
        self._start = start
        self._paused_at: float | None = None
        self._paused_total = 0.0

    @property
    def paused(self) -> bool:
        return self._paused_at is not None

    def elapsed(self, now: float) -> float:
        """Trial time at ``now`` [s]."""
        stop = self._paused_at if self._paused_at is not None else now
        return max(0.0, stop - self._start - self._paused_total)

    def left(self, now: float) -> float:
        return max(0.0, self.duration_s - self.elapsed(now))

    def pause(self, now: float) -> None:
        if self._paused_at is None:
            self._paused_at = now

    def resume(self, now: float) -> None:
        if self._paused_at is not None:
            self._paused_total += now - self._paused_at
            self._paused_at = None


@dataclass(frozen=True)
class TrialSummary:
    """How a trial went. Times [s] are trial time since its start (pauses excluded).

    subtasks: grab/pour/dispose -> time it was first done, or None; resets: the
    participant's arm resets; gripper_toggles, mode_switches: button presses
    applied; samples: samples sent to the sink; reason: ``completed`` (time up) or
    ``aborted`` (the experimenter, or the session closed)."""

    trial_id: int
    reason: EndReason
    duration_s: float
    elapsed_s: float
    subtasks: dict[str, float | None]
    resets: int
    gripper_toggles: int
    mode_switches: int
    samples: int

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass
class Trial:
    """The loop's record of the trial in progress (owned by the loop thread)."""

    trial_id: int
    clock: TrialClock
    controller: Controller
    subtasks: dict[str, float | None] = field(default_factory=lambda: dict.fromkeys(SUBTASKS))
    resets: int = 0
    gripper_toggles: int = 0
    mode_switches: int = 0
    samples: int = 0

    def summary(self, reason: EndReason, now: float) -> TrialSummary:
        return TrialSummary(self.trial_id, reason, self.clock.duration_s, round(self.clock.elapsed(now), 4),
                            dict(self.subtasks), self.resets, self.gripper_toggles, self.mode_switches,
                            self.samples)
