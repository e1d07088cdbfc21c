"""What every live session offers the server, in one process or in a worker.

:class:`LiveSession` is the interface the services, the sockets and the registry
use (:class:`~app.live.runtime.SessionRuntime` runs the loop in a thread of this
process, :class:`~app.live.worker.WorkerSessionRuntime` in a child process) and the
part of it that is the same for both: the trial commands are one ``_command`` each,
whose :class:`~concurrent.futures.Future` resolves when the loop has carried it out.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from concurrent.futures import Future
from typing import Any

import numpy as np

from app.live.channel import InputChannel
from app.live.conditions import Condition
from app.live.trial import ClockPolicy, TrialSummary


class LiveSession(ABC):
    """One participant's live session; ``with`` closes it."""

    name: str
    last_summary: TrialSummary | None
    #: the host of the session's viser server: this machine's loopback, or the address of
    #: the cluster node that runs it (a Ray worker, :mod:`app.live.ray_worker`)
    view_host: str = "127.0.0.1"

    # --- what each runtime implements ---------------------------------------------------------
    @property
    @abstractmethod
    def port(self) -> int:
        """The port of the session's viser server on ``view_host`` (never shown to a client)."""

    @property
    @abstractmethod
    def alive(self) -> bool:
        """False once the session closed (or its worker died)."""

    @abstractmethod
    def open_input(self) -> InputChannel:
        """An input channel for a new participant connection (SessionClosedError once closed)."""

    @abstractmethod
    def start_trial(self, trial_id: int, duration_s: float, condition: Condition,
                    clock: ClockPolicy = ClockPolicy()) -> Future:
        """Start a trial at the next control step: the scene reset, a fresh controller for
        ``condition``, a timer of ``duration_s`` [s] that runs as ``clock`` says (it may
        wait for the participant's page, and pause while the page is away). ConditionError (a bad map) and
        ValueError (a bad duration) are raised here or come through the future;
        TrialError (one is running) comes through the future."""

    @abstractmethod
    def status(self) -> dict[str, Any]:
        """What the participant may see: t_left [s] or None, subtasks {grab, pour, dispose:
        trial time [s] or None}, mode (a neutral label, mode switching only, else None),
        latency_ms (the client's round trip) or None, running, paused (by the
        experimenter), clock (see :func:`app.live.runtime.clock_state`), waiting_for
        (what the page lacks while the clock waits or is held for it: page, visible,
        view, input, see :meth:`ClockPolicy.page_missing`; and arm, a real arm still on
        its way to the start pose), last_end ({trial_id, reason, and robot_stopped when a
        real arm's error ended it} of the last trial that ended, or None), arm (see
        :func:`app.live.runtime.arm_state`; None until the worker's first report)."""

    @abstractmethod
    def stats(self) -> dict[str, Any]:
        """Loop health for the experimenter (see :meth:`SessionRuntime.stats`), as of now."""

    def recent_stats(self) -> dict[str, Any]:
        """:meth:`stats` without waiting: what pages polled by the dashboard show. A runtime
        whose stats cost a round trip (a worker) answers from a copy at most a second old."""
        return self.stats()

    @abstractmethod
    def joint_positions(self) -> np.ndarray:
        """The arm's joint positions now (7,) [rad]."""

    @abstractmethod
    def close(self) -> None:
        """Stop the session; a running trial ends as ``aborted`` and is reported."""

    @abstractmethod
    def _command(self, kind: str, payload: Any = None) -> Future:
        """Queue a command for the loop; SessionClosedError through the future once closed."""

    # --- the same for every runtime ------------------------------------------------------------
    def pause(self) -> Future:
        """Hold the robot and stop the trial's timer (TrialError: no trial running)."""
        return self._command("pause")

    def resume(self) -> Future:
        return self._command("resume")

    def abort(self) -> Future:
        """End the running trial now, reason ``aborted``."""
        return self._command("abort")

    def recover(self) -> Future:
        """The experimenter's recovery of a real arm's error (TrialError through the future:
        no error stands, or the robot refused)."""
        return self._command("recover")

    def mark(self, subtask: str) -> Future:
        """The experimenter marks ``subtask`` (grab, pour, dispose) done now in the running
        trial; its time replaces a detector's (TrialError: no trial, an unknown subtask, or
        a clock not yet started)."""
        return self._command("mark", subtask)

    def status_message(self) -> dict[str, Any]:
        """:meth:`status` as a message for the participant's WebSocket."""
        return {"type": "status", **self.status()}

    def __enter__(self) -> LiveSession:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
