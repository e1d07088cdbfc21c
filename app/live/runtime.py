"""One live participant: a world, its controller and detectors, a viser server, a loop.

The loop runs in its own thread at the world's 60 Hz, just after the participant's input
arrives (:mod:`app.live.phase`); each tick it applies the commands and the input, steps
the world, checks the subtasks, sends one sample to the sink and the poses to the
session's viser server. It is the only code that touches the world, and nothing the
participant receives names the condition. A tick step by step: docs/design.md,
"app/live/runtime.py".
"""

from __future__ import annotations

import dataclasses
import logging
import queue
import threading
import time
from collections import Counter
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass
from typing import Any

import numpy as np
import viser

from app.live.channel import InputChannel, InputSnapshot, InputState
from app.live.clock import ManualClock
from app.live.conditions import Condition, ControllerFactory, mode_label
from app.live.errors import SessionClosedError, TrialError
from app.live.input import BUTTON_BITS
from app.live.latency import LatencyWindow
from app.live.page_health import PageHealth
from app.live.phase import PhaseLock, PhaseLockConfig
from app.live.sampling import SampleBuilder, sample_flags
from app.live.session import LiveSession
from app.live.sinks import SampleSink
from app.live.threads import realtime_here, single_thread_blas_here
from app.live.timing import TickTimer
from app.live.trial import (
    SUBTASKS,
    ClockPolicy,
    EndReason,
    Trial,
    TrialClock,
    TrialSummary,
)
from app.robot.target import RobotTarget
from app.sim.arm import Arm
from app.sim.controllers import Controller, ModeSwitching
from app.sim.detectors import SubtaskMonitor
from app.sim.viewer.stream import SceneStream, hide_gui
from app.sim.world import World

log = logging.getLogger(__name__)

EventCallback = Callable[[str, dict[str, Any]], None]
TrialEndCallback = Callable[[TrialSummary], None]


@dataclass(frozen=True)
class RuntimeConfig:
    """stale_after_s: input older than this counts as a centred stick [s];
    max_messages_per_s: flood limit per connection; max_presses: presses of one button
    applied per message; host/port: the viser server (port 0: any free port);
    timing_window: ticks in the timing statistics; max_lag_ticks: further behind than
    this, the loop skips ahead instead of catching up; error_log_every: a failing step
    is logged the first time and then every this many times; single_thread_blas: the
    loop thread's BLAS calls run on one thread (see :mod:`app.live.threads`);
    phase_lock: shift the ticks' phase to just after the input arrives (None: a
    free-running loop; see :mod:`app.live.phase`); realtime_priority: the loop thread
    asks for this SCHED_FIFO priority (1-99; None: an ordinary thread; refused without
    the right, e.g. CAP_SYS_NICE, and then it stays ordinary; see
    :func:`app.live.threads.realtime_here`); compiled_maps: a worker runs its maps through
    their numba kernels (False: the NumPy path, without numba's memory); robot: the
    session drives this real arm (:class:`app.robot.target.RobotTarget`) instead of the
    simulated world."""

    stale_after_s: float = 0.25
    max_messages_per_s: float = 240.0
    max_presses: int = 4
    host: str = "127.0.0.1"
    port: int = 0
    timing_window: int = 600
    max_lag_ticks: int = 15
    error_log_every: int = 600
    single_thread_blas: bool = True
    phase_lock: PhaseLockConfig | None = PhaseLockConfig()
    realtime_priority: int | None = 10
    # NumPy, not numba, in a worker: 157 against 225 MB PSS after a NOAH trial, for about
    # 20 us more per call of the map (docs/performance.md, "A session worker's memory")
    compiled_maps: bool = False
    robot: RobotTarget | None = None


def open_arm(robot: RobotTarget | None) -> Arm:
    """The arm a session drives: the simulated world, or the real one ``robot`` names
    (RobotUnavailableError if it does not answer)."""
    return World() if robot is None else robot.open()


def arm_state(world: Arm) -> dict[str, Any]:
    """The arm as the page and the dashboard show it: needs_enable (move only while the
    enabling button is held), enabled (it is held now), resetting, fault (why a real arm
    stopped, or None)."""
    return {"needs_enable": world.requires_enabling, "enabled": bool(world.enabled),
            "resetting": world.is_resetting, "fault": world.fault}


def clock_state(trial: Trial | None) -> str | None:
    """The trial clock as the page and the dashboard show it: None (no trial),
    ``waiting`` (for the page to be ready), ``running``, ``paused`` (the experimenter)
    or ``page_away`` (held while the page is not ready)."""
    if trial is None:
        return None
    if not trial.clock.started:
        return "waiting"
    holds = trial.clock.holds
    if "experimenter" in holds:
        return "paused"
    return "page_away" if holds else "running"


def page_state(snap: InputSnapshot) -> dict[str, Any]:
    """What the loop knows of the page, for an event: connected, hidden, view, input."""
    page = snap.page
    return {"connected": page is not None, "hidden": snap.hidden, "view": page is not None and page.view,
            "input": None if page is None else page.input}


class SessionRuntime(LiveSession):
    """The live session of one participant (see the module docstring), in this process.
    Starts its viser server and loop thread at construction; :meth:`close` stops both."""

    def __init__(self, *, sink: SampleSink | None = None, on_event: EventCallback | None = None,
                 on_trial_end: TrialEndCallback | None = None, world: Arm | None = None,
                 config: RuntimeConfig = RuntimeConfig(), controllers: ControllerFactory | None = None,
                 name: str = "session", clock: ManualClock | None = None) -> None:
        """clock: None runs the loop on its own thread on ``time.monotonic``; a
        :class:`~app.live.clock.ManualClock` starts no thread and :meth:`step` runs the ticks
        (tests)."""
        self.config, self.name = config, name
        self._clock = clock
        self._now = time.monotonic if clock is None else clock.now  # [s]
        self.world: Arm = world if world is not None else open_arm(config.robot)
        self._fault: str | None = None  # the arm's fault as last reported
        self.monitor = SubtaskMonitor(self.world)
        self.controller: Controller = ModeSwitching()  # replaced at each trial start
        self._sink, self._on_event, self._on_trial_end = sink, on_event, on_trial_end
        self._controllers = controllers or ControllerFactory()
        self._state_dim = 8 if self.world.config.state_includes_gripper else 7
        self.input = InputState(clock=self._now)
        self._requests: queue.SimpleQueue[tuple[str, Any, Future]] = queue.SimpleQueue()
        self._trial: Trial | None = None
        self.last_summary: TrialSummary | None = None
        self._last_end: dict[str, Any] | None = None  # {trial_id, reason} of the last trial ended
        self._waiting_for: list[str] = []  # what the page lacks for the trial's clock to run
        self._subtasks: dict[str, float | None] = dict.fromkeys(SUBTASKS)
        self._status_lock = threading.Lock()
        self._status: dict[str, Any] = {}
        self._rtt: float | None = None
        self._errors: Counter[str] = Counter()
        self._frames = 0  # pose frames pushed to the viser server
        self._input_error_at, self._unreported_errors = -float("inf"), 0
        self._timer = TickTimer(self.world.dt, config.timing_window)
        self._latency = LatencyWindow(config.timing_window)
        self._phase = None if config.phase_lock is None else PhaseLock(self.world.dt, config.phase_lock)
        self._used_arrival = -float("inf")  # arrival of the input the last tick used [s, monotonic]
        self._stop = threading.Event()
        self._closed = False
        self._command_lock = threading.Lock()  # a command is queued before close() or refused
        self._sample = SampleBuilder(self.world)
        self.page_health = PageHealth(window_ticks=config.timing_window)
        self._server = viser.ViserServer(host=config.host, port=config.port, verbose=False)
        try:
            hide_gui(self._server)
            self.stream = SceneStream(self._server, self.world)
            self._publish_status(self._now())
            self._thread: threading.Thread | None = None
            if clock is None:
                self._thread = threading.Thread(target=self._run, name=f"live-{name}", daemon=True)
                self._thread.start()
        except BaseException:
            self._server.stop()
            self.world.close()
            raise

    # --- the network's and the experimenter's side -------------------------------------
    @property
    def port(self) -> int:
        return self._server.get_port()

    @property
    def alive(self) -> bool:
        return not self._closed

    def open_input(self) -> InputChannel:
        if self._closed:
            raise SessionClosedError("this live session has ended")
        return InputChannel(self.input, self.config.max_messages_per_s, self.config.max_presses)

    def start_trial(self, trial_id: int, duration_s: float, condition: Condition,
                    clock: ClockPolicy = ClockPolicy()) -> Future:
        """See :meth:`LiveSession.start_trial`; ConditionError and ValueError are raised here."""
        TrialClock(duration_s, 0.0)  # validates the duration before anything is queued
        controller = self._controllers.build(condition, self._state_dim)
        return self._command("start", (int(trial_id), float(duration_s), controller, clock))

    def status(self) -> dict[str, Any]:
        with self._status_lock:
            out = dict(self._status)
        out["subtasks"] = dict(out["subtasks"])
        return out

    def stats(self) -> dict[str, Any]:
        """Loop health for the experimenter: timing (rate_hz, missed, skipped, tick p50/p99
        [ms]...), frames (pose frames pushed to viser), input_to_flush p50/p99 [ms] (see
        :mod:`app.live.latency`), loop_errors per step, input refused/dropped, viewers
        connected."""
        snap = {**self._timer.stats().as_dict(), **self._latency.stats()}
        try:
            viewers = len(self._server.get_clients())
        except Exception:  # noqa: BLE001 - a statistic, never a failure
            viewers = -1
        with self._status_lock:
            errors = dict(self._errors)
        return {**snap, "frames": self._frames, "loop_errors": errors, "input_refused": self.input.refused,
                "input_dropped": self.input.dropped, "viewers": viewers, **self.page_health.stats()}

    def joint_positions(self) -> np.ndarray:
        """The arm's joint positions now (7,) [rad]: what a check of "did the robot move" reads."""
        return self.world.joint_positions()

    def close(self) -> None:
        """Stop the loop (ending a running trial as ``aborted``) and the viser server."""
        with self._command_lock:
            if self._closed:
                return
            self._closed = True
        self.input.closed = True
        self._stop.set()
        thread = self._thread
        if thread is not None and thread.is_alive() and threading.current_thread() is not thread:
            thread.join(timeout=5.0)
        now = self._now()
        if self._trial is not None:
            self._end("aborted", now)
        while True:
            try:
                _, _, future = self._requests.get_nowait()
            except queue.Empty:
                break
            future.set_exception(SessionClosedError("the live session closed before the command ran"))
        self._server.stop()
        self.world.close()  # a real arm: stopped, and its robot let go

    # --- the loop ----------------------------------------------------------------------
    def _command(self, kind: str, payload: Any = None) -> Future:
        future: Future = Future()
        with self._command_lock:
            if not self._closed:
                self._requests.put((kind, payload, future))
                return future
        future.set_exception(SessionClosedError("this live session has ended"))
        return future

    def _single_thread_blas(self) -> None:
        if self.config.single_thread_blas:
            self._guard("blas", single_thread_blas_here)

    def _run(self) -> None:
        self._single_thread_blas()
        if self.config.realtime_priority is not None:
            realtime_here(self.config.realtime_priority, f"the control loop of live session {self.name}")
        period, lag = self.world.dt, self.config.max_lag_ticks
        deadline = time.perf_counter()
        while not self._stop.is_set():
            start, now = time.perf_counter(), time.monotonic()
            self._guard("tick", self._tick, now)
            end = time.perf_counter()
            deadline += period
            if self._phase is not None:
                deadline += self._phase.shift(self._used_arrival, now)
            self._timer.record(start, end - start, end > deadline)
            wait = deadline - time.perf_counter()
            if wait > 0:
                self._stop.wait(wait)
            elif -wait > lag * period:
                self._timer.skip(int(-wait / period))
                deadline = time.perf_counter()

    def step(self, ticks: int = 1) -> None:
        """Run ``ticks`` loop ticks now, on this thread: each at the manual clock's time, which
        then moves on by one control period (``world.dt`` [s]). Only for a runtime built with a
        :class:`~app.live.clock.ManualClock`. The ticks are those of the loop thread without its
        waits: no phase lock, never late."""
        clock = self._clock
        if clock is None:
            raise RuntimeError("this runtime runs its own loop thread; step() needs a ManualClock")
        if self._closed:
            raise SessionClosedError("this live session has ended")
        for _ in range(ticks):
            now, began = clock.now(), time.perf_counter()
            self._guard("tick", self._tick, now)
            self._timer.record(now, time.perf_counter() - began, False)
            clock.advance(self.world.dt)

    def _tick(self, now: float) -> None:
        done: list[tuple[Future, BaseException | None]] = []
        try:
            while True:
                try:
                    kind, payload, future = self._requests.get_nowait()
                except queue.Empty:
                    break
                done.append((future, self._guard("command", self._apply, kind, payload, now, return_error=True)))
            snap = self.input.take(now)
            self._rtt, self._used_arrival = snap.rtt_ms, snap.received_at
            self._input_errors(snap, now)
            trial = self._trial
            if trial is not None:
                if self._gate(trial, snap, now):
                    # the press that woke the page (a pad is seen only after one) is not a command
                    snap = dataclasses.replace(snap, presses=dict.fromkeys(snap.presses, 0))
                if not trial.clock.paused and trial.clock.elapsed(now) >= trial.clock.duration_s:
                    self._end("completed", now)
                    trial = None
            for kind, payload in self.page_health.page(snap.page, now, running=trial is not None):
                self._emit(kind, payload)
            stepped = trial is not None and not trial.clock.paused
            if stepped and trial is not None:
                self._step(trial, snap, now)
            elif self.world.requires_enabling:
                self._hold(trial, snap)
            self._watch_fault(now)
            if self._guard("push", self.stream.push, default=0):
                self._frames += 1
                if stepped:
                    self._latency.frame_sent(snap.received_at, self._now())
            self._publish_status(now)
        finally:
            for future, error in done:
                if error is None:
                    future.set_result(None)
                else:
                    future.set_exception(error)

    def _input_errors(self, snap: InputSnapshot, now: float) -> None:
        """``input_error`` events: at most one per second, with the count of the refused
        messages not reported since (a client sending garbage must not flood the log)."""
        self._unreported_errors += len(snap.errors)
        if snap.errors and now - self._input_error_at >= 1.0:
            first = snap.errors[0]
            self._emit("input_error", {"code": first.code, "message": first.message,
                                       "suppressed": self._unreported_errors - 1})
            self._input_error_at, self._unreported_errors = now, 0

    def _apply(self, kind: str, payload: Any, now: float) -> None:
        trial = self._trial
        if kind == "start":
            if trial is not None:
                raise TrialError(f"trial {trial.trial_id} is still running: abort it before starting another")
            trial_id, duration_s, controller, policy = payload
            self._single_thread_blas()  # a map may have loaded another BLAS
            if self.world.fault is not None:
                raise TrialError(f"the robot has stopped with an error ({self.world.fault}): recover it first")
            self.world.reset_scene()
            self.monitor.reset()
            self.controller = controller
            # a real arm's reset takes seconds: the clock waits for it (see _gate)
            waits = policy.wait_for_page or self.world.is_resetting
            self._trial = Trial(trial_id, TrialClock(duration_s, now, waiting=waits), controller, policy=policy)
            self._subtasks = self._trial.subtasks
            self.page_health.trial_started()
            self._emit("trial_start", {"trial_id": trial_id, "duration_s": duration_s,
                                       "waits_for_page": policy.wait_for_page})
            return
        if kind == "recover":
            self._recover()
            return
        if trial is None:
            raise TrialError(f"cannot {kind}: no trial is running")
        if kind == "mark":
            self._mark(trial, payload, now)
        elif kind == "pause":
            if not trial.clock.hold("experimenter", now):
                raise TrialError("the trial is already paused")
            self._emit("pause", {"t": trial.clock.elapsed(now), "reason": "experimenter"})
        elif kind == "resume":
            if not trial.clock.release("experimenter", now):
                raise TrialError("the trial is not paused")
            self._emit("resume", {"t": trial.clock.elapsed(now), "reason": "experimenter",
                                  "paused_s": round(trial.clock.paused_s(now), 4)})
        elif kind == "abort":
            self._end("aborted", now)
        else:
            raise TrialError(f"unknown command {kind!r}")

    def _recover(self) -> None:
        """The experimenter's recovery of a real arm's error (TrialError: none, or refused)."""
        world = self.world
        if world.fault is None:
            raise TrialError("the robot has no error to recover from")
        if not world.recover():
            raise TrialError(f"the robot did not recover: {world.fault or 'it still reports an error'}")

    def _mark(self, trial: Trial, name: Any, now: float) -> None:
        """The experimenter marks a subtask done now (a real arm has no detectors; in
        simulation it corrects one): its time replaces a detector's."""
        if name not in SUBTASKS:
            raise TrialError(f"unknown subtask {name!r}: one of {', '.join(SUBTASKS)}")
        if not trial.clock.started:
            raise TrialError("the trial's clock has not started yet: nothing to mark")
        t, before = round(trial.clock.elapsed(now), 4), trial.subtasks.get(name)
        trial.subtasks[name] = t
        self._emit("subtask", {"name": name, "t": t, "by": "experimenter", "replaces": before})

    def _watch_fault(self, now: float) -> None:
        """A real arm's error ends the running trial (aborted: it is offered again) and is
        reported once as ``robot_fault`` (a failed recovery may change its message: the
        status shows the latest); its recovery as ``robot_recovered``."""
        fault = self.world.fault
        was, self._fault = self._fault, fault
        if (fault is None) == (was is None):
            return
        if fault is None:
            self._emit("robot_recovered", {})
            return
        trial = self._trial
        self._emit("robot_fault", {"message": fault, "trial_id": None if trial is None else trial.trial_id})
        if trial is not None:
            self._end("aborted", now)
            self._last_end = {"trial_id": trial.trial_id, "reason": "aborted", "robot_stopped": True}

    def _hold(self, trial: Trial | None, snap: InputSnapshot) -> None:
        """A tick without a running clock on a real arm: zero commands keep its state read
        and a lost robot noticed; before the clock starts, the trial's reset to the start
        pose moves while the participant holds the enabling button."""
        world = self.world
        stale = snap.age_s > self.config.stale_after_s or snap.hidden
        world.enabled = trial is not None and not trial.clock.started and snap.enable and not stale
        self._guard("world", world.step, np.zeros(7))

    def _gate(self, trial: Trial, snap: InputSnapshot, now: float) -> bool:
        """The page decides when the clock runs (see :class:`ClockPolicy`): start a waiting
        clock once the page is ready (and a real arm has reached its start pose); hold it
        (reason ``page``) while the page is away. True when the clock started or went on
        in this tick."""
        clock, policy = trial.clock, trial.policy
        self._waiting_for = policy.page_missing(snap.page, snap.hidden)
        ready = not self._waiting_for
        if not clock.started:
            if not policy.wait_for_page:
                self._waiting_for, ready = [], True
            if self.world.is_resetting:
                self._waiting_for, ready = [*self._waiting_for, "arm"], False
            if ready:
                clock.begin(now)
                self._emit("clock_start", {"waited_s": round(clock.waited_s, 4)})
            return ready
        if not policy.pause_when_page_away:
            return False
        if not ready and clock.hold("page", now):
            self._emit("pause", {"t": round(clock.elapsed(now), 4), "reason": "page", "page": page_state(snap)})
        elif ready and clock.release("page", now):
            self._emit("resume", {"t": round(clock.elapsed(now), 4), "reason": "page",
                                  "paused_s": round(clock.paused_s(now), 4)})
            return not clock.paused
        return False

    def _step(self, trial: Trial, snap: InputSnapshot, now: float) -> None:
        world, t = self.world, trial.clock.elapsed(now)
        stale = snap.age_s > self.config.stale_after_s or snap.hidden
        stick = np.zeros(2) if stale else np.array(snap.stick, dtype=np.float64)
        if world.requires_enabling:  # a real arm: it moves only while the button is held
            world.enabled = snap.enable and not stale
        buttons = 0
        for _ in range(snap.presses["gripper"]):
            world.toggle_gripper()
            trial.gripper_toggles += 1
            buttons |= BUTTON_BITS["gripper"]
            self._emit("gripper", {"t": t, "closed": world.gripper_closed})
        for _ in range(snap.presses["reset"]):
            world.reset_arm()
            trial.resets += 1
            buttons |= BUTTON_BITS["reset"]
            self._emit("reset", {"t": t, "count": trial.resets})
        for _ in range(snap.presses["mode"]):
            buttons |= BUTTON_BITS["mode"]
            if self.controller.mode is not None:
                self.controller.next_mode()
                trial.mode_switches += 1
                self._emit("mode", {"t": t, "mode": mode_label(self.controller.mode)})
        qdot = self._guard("controller", self.controller.joint_velocity, world, stick, default=None)
        qdot = np.zeros(7) if qdot is None else np.asarray(qdot, dtype=np.float64)
        if self._guard("world", world.step, qdot, default=False) is False:
            qdot = np.zeros(7)  # refused (NaN from a map): the arm did not move
        for event in self._guard("detectors", self.monitor.update, default=[]) or []:
            if trial.subtasks.get(event.name) is None:
                trial.subtasks[event.name] = round(t, 4)
                self._emit("subtask", {"name": event.name, "t": round(t, 4)})
        flags = sample_flags(world, stale)
        if self._sink is not None:
            self._guard("sink", self._sink.append, trial.trial_id, self._sample(t, stick, buttons, qdot, flags))
        trial.samples += 1
        trial.stale_samples += stale
        self.page_health.sample(stale)

    def _end(self, reason: EndReason, now: float) -> None:
        trial, self._trial = self._trial, None
        if trial is None:
            return
        summary = trial.summary(reason, now)
        self.last_summary = summary
        self._last_end = {"trial_id": trial.trial_id, "reason": reason}
        self._emit("trial_end", summary.as_dict())
        if self._on_trial_end is not None:
            self._guard("on_trial_end", self._on_trial_end, summary)

    def _emit(self, kind: str, payload: dict[str, Any]) -> None:
        if self._on_event is not None:
            self._guard("on_event", self._on_event, kind, payload)

    def _publish_status(self, now: float) -> None:
        trial = self._trial
        status = {
            "t_left": None if trial is None else round(trial.clock.left(now), 3),
            "subtasks": dict(self._subtasks),
            "mode": None if trial is None else mode_label(self.controller.mode),
            "latency_ms": self._rtt,
            "running": trial is not None,
            "paused": trial is not None and "experimenter" in trial.clock.holds,
            "clock": clock_state(trial),
            "waiting_for": list(self._waiting_for) if trial is not None and trial.clock.paused else [],
            "last_end": self._last_end,
            "arm": arm_state(self.world),
        }
        with self._status_lock:
            self._status = status

    def _guard(self, step: str, fn: Callable[..., Any], *args: Any, default: Any = None,
               return_error: bool = False) -> Any:
        """Run one step of the loop; an exception is counted and logged (first, then every
        ``error_log_every``), never raised out of the loop. ``return_error``: return the
        exception (None on success) instead of the result."""
        try:
            result = fn(*args)
            return None if return_error else result
        except Exception as exc:  # noqa: BLE001 - the loop must keep running
            if return_error and isinstance(exc, TrialError):
                return exc
            with self._status_lock:
                self._errors[step] += 1
                count = self._errors[step]
            if count % self.config.error_log_every == 1 or self.config.error_log_every == 1:
                log.exception("live session %s: %s failed (%d times)", self.name, step, count)
            return exc if return_error else default
