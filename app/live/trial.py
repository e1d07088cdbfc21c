"""A running trial: its clock (the server's, pauses excluded), counters and summary."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any, Literal

from app.live.input import PageMessage
from app.sim.controllers import Controller
from study_protocol import SUBTASKS

__all__ = ["SUBTASKS", "ClockPolicy", "EndReason", "Trial", "TrialClock", "TrialSummary"]

EndReason = Literal["completed", "aborted"]


@dataclass(frozen=True)
class ClockPolicy:
    """When a trial's clock runs (the protocol's ``clock`` section decides).

    A page is ready when it is connected, visible, and has what ``page_needs`` names:
    ``view`` (its 3-D view shows the scene) and ``input`` (a controller works: a
    gamepad seen, or keys used). wait_for_page: the clock starts only once the page is
    ready; until then the trial waits with the robot still. pause_when_page_away: once
    started, the clock pauses (and the robot holds) while the page is not ready:
    hidden, reloading, its view or controller gone, its connection lost. The defaults
    here are a runtime's without a protocol (the clock runs at once); a protocol's
    are both True, with both needs."""

    wait_for_page: bool = False
    pause_when_page_away: bool = False
    page_needs: tuple[str, ...] = ("view", "input")

    def page_missing(self, page: PageMessage | None, hidden: bool) -> list[str]:
        """What a page (None: none connected) lacks to be ready by these rules: any of
        ``page`` (none connected), ``visible``, ``view``, ``input``; empty when ready."""
        if page is None:
            return ["page"]
        missing = ["visible"] if hidden else []
        if "view" in self.page_needs and not page.view:
            missing.append("view")
        if "input" in self.page_needs and page.input == "none":
            missing.append("input")
        return missing

    def page_ready(self, page: PageMessage | None, hidden: bool) -> bool:
        """Whether a page (None: none connected) is ready by these rules."""
        return not self.page_missing(page, hidden)


class TrialClock:
    """Trial time [s] on a monotonic clock (``time.monotonic``), not counting pauses.

    The clock may wait before it starts (``waiting=True``, until :meth:`begin`), and
    is held while any reason holds it (:meth:`hold`, :meth:`release`: the
    experimenter's pause, a page away). ``waited_s`` is the time before it started,
    :meth:`paused_s` the time held since."""

    def __init__(self, duration_s: float, start: float, *, waiting: bool = False) -> None:
        if not (math.isfinite(duration_s) and duration_s > 0):
            raise ValueError(f"duration_s must be a positive number of seconds, got {duration_s!r}")
        self.duration_s = float(duration_s)
        self._created = start
        self._start: float | None = None if waiting else start
        self.waited_s = 0.0
        self._holds: set[str] = set()
        self._held_at: float | None = None
        self._paused_total = 0.0

    @property
    def started(self) -> bool:
        return self._start is not None

    @property
    def paused(self) -> bool:
        """Not running: waiting to start, or held."""
        return self._start is None or self._held_at is not None

    @property
    def holds(self) -> frozenset[str]:
        """The reasons holding the clock now."""
        return frozenset(self._holds)

    def begin(self, now: float) -> None:
        """Start a waiting clock at ``now``."""
        if self._start is None:
            self._start = now
            self.waited_s = max(0.0, now - self._created)

    def waited(self, now: float) -> float:
        """Time the clock waited to start [s] (so far, while it still waits)."""
        return self.waited_s if self._start is not None else max(0.0, now - self._created)

    def elapsed(self, now: float) -> float:
        """Trial time at ``now`` [s]."""
        if self._start is None:
            return 0.0
        stop = self._held_at if self._held_at is not None else now
        return max(0.0, stop - self._start - self._paused_total)

    def left(self, now: float) -> float:
        return max(0.0, self.duration_s - self.elapsed(now))

    def paused_s(self, now: float) -> float:
        """Time held since the clock started [s], the hold now included."""
        return self._paused_total + (now - self._held_at if self._held_at is not None else 0.0)

    def hold(self, reason: str, now: float) -> bool:
        """Hold the clock for ``reason``; False if that reason held it already."""
        if reason in self._holds:
            return False
        self._holds.add(reason)
        if self._held_at is None:
            self._held_at = now
        return True

    def release(self, reason: str, now: float) -> bool:
        """Let ``reason`` go; the clock runs again once no reason holds it. False if
        ``reason`` did not hold it."""
        if reason not in self._holds:
            return False
        self._holds.discard(reason)
        if not self._holds and self._held_at is not None:
            self._paused_total += now - self._held_at
            self._held_at = None
        return True

    def pause(self, now: float) -> None:
        """The experimenter's pause."""
        self.hold("experimenter", now)

    def resume(self, now: float) -> None:
        self.release("experimenter", now)


@dataclass(frozen=True)
class TrialSummary:
    """How a trial went. Times [s] are trial time since its start (pauses excluded).

    elapsed_s: the active time; paused_s: time the clock was held after it started
    (the experimenter's pauses, the page away); waited_s: time before the clock
    started (waiting for the page); subtasks: grab/pour/dispose -> time it was
    first done, or None; resets: the participant's arm resets; gripper_toggles,
    mode_switches: button presses applied; samples: samples sent to the sink,
    stale_samples: those whose input was stale; reason: ``completed`` (time up)
    or ``aborted`` (the experimenter, or the session closed)."""

    trial_id: int
    reason: EndReason
    duration_s: float
    elapsed_s: float
    subtasks: dict[str, float | None]
    resets: int
    gripper_toggles: int
    mode_switches: int
    samples: int
    paused_s: float = 0.0
    waited_s: float = 0.0
    stale_samples: int = 0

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
    stale_samples: int = 0
    policy: ClockPolicy = ClockPolicy()

    def summary(self, reason: EndReason, now: float) -> TrialSummary:
        clock = self.clock
        return TrialSummary(self.trial_id, reason, clock.duration_s, round(clock.elapsed(now), 4),
                            dict(self.subtasks), self.resets, self.gripper_toggles, self.mode_switches,
                            self.samples, round(clock.paused_s(now), 4),
                            round(clock.waited(now), 4), self.stale_samples)
