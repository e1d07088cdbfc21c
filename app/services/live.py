"""The live side of the server: each participant's runtime, and what it reports, stored.

The runtime's loop must never wait on the database, so everything it reports goes
through a queue: samples into the storage layer's ``SampleWriter`` (flushed in the
background at least once a second), events into a small writer thread, and the
end of a trial into a single worker that records it through the flow. A
participant's live session is named by a random key, which is what the viser
relay path carries (``/viser/{key}/``); it says nothing about the condition.
"""

from __future__ import annotations

import logging
import queue
import secrets
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from datetime import UTC, datetime
from typing import Any, TypedDict

from sqlalchemy.orm import Session
from tenacity import RetryCallState, Retrying, retry_if_not_exception_type, stop_after_delay, wait_fixed

from app import storage
from app.db import Database
from app.db.models import Participant
from app.live.control import ControlSeats
from app.live.errors import TrialError
from app.live.heap import freeze_long_lived
from app.live.registry import LiveSessions
from app.live.runtime import EventCallback, RuntimeConfig, SessionRuntime, TrialEndCallback
from app.live.session import LiveSession
from app.live.sinks import SampleSink
from app.live.trial import ClockPolicy, TrialSummary
from app.live.warm import WarmWorkers
from app.live.worker import Launcher, WorkerSessionRuntime
from app.robot.target import RobotTarget
from app.services.abandoned import AbandonPolicy, PageAbsence
from app.services.conditions import StudyConditions
from app.services.flow import Flow, Where

log = logging.getLogger(__name__)

EVENT_FLUSH_S = 0.25
MAX_PENDING_EVENTS = 100_000  # per participant, while the database is away
TRIAL_END_RETRY_S = 120.0  # how long the end of a trial is retried while the database is away
ABANDON_CHECK_S = 1.0  # how often sessions whose page has gone are looked for
STATUS_FOLLOWS_S = 2.0  # a command's effect reaches a worker's status within this [s] (its batches: 50 ms)


class _Reports(TypedDict):
    """Where a session runtime reports its samples, events and trial ends, and its name."""

    sink: SampleSink
    on_event: EventCallback
    on_trial_end: TrialEndCallback
    name: str


class LiveHub:
    """Runtimes by participant, with the writers that store what they report."""

    def __init__(self, db: Database, flow: Flow, conditions: StudyConditions, max_sessions: int = 16,
                 workers: bool = True, abandon: AbandonPolicy | None = None,
                 view_origin: str | None = None, warm_workers: int = 0, ray_address: str | None = None,
                 robot: RobotTarget | None = None) -> None:
        """workers: each participant's session in a process of its own (:mod:`app.live.worker`);
        False: in threads of this process (one core for all of them). abandon: when a session
        whose page has gone is closed (:mod:`app.services.abandoned`). view_origin: the
        address the pages load the 3-D view from (``TELEOP_STUDY_VIEW_URL``; None: a path on
        the page's own address, or on the other loopback name, see live-view.js). warm_workers:
        idle workers kept started (:mod:`app.live.warm`; with ``workers`` only). ray_address:
        each worker is an actor on this Ray cluster (:mod:`app.live.ray_worker`, imported only
        then), not a child process. robot: the sessions drive this real arm, one session at
        a time (the settings refuse warm workers and Ray with it)."""
        self.db, self.flow, self.conditions, self.workers = db, flow, conditions, workers or bool(ray_address)
        self.launcher: Launcher | None = None
        if ray_address:
            from app.live.ray_worker import RayWorkers

            self.launcher = RayWorkers(ray_address)
        self.view_origin = view_origin
        self.absence = PageAbsence(abandon or AbandonPolicy())
        self.samples = storage.SampleWriter(db)
        #: what each session's runtime is built with (the arm it drives)
        self.runtime_config = RuntimeConfig(robot=robot)
        self.sessions = LiveSessions(self._build, max_sessions=1 if robot is not None else max_sessions,
                                     full_reason=None if robot is None else (
                                         f"the robot at {robot.host} is driven by another live session (a "
                                         "participant's or the demonstrations page's); close it on the "
                                         "dashboard first"))
        self._keys: dict[int, str] = {}  # participant id -> live key
        self._owner: dict[str, int] = {}  # live key -> participant id
        self._trial: dict[int, int] = {}  # participant id -> running trial id
        self.builders: dict[str, Callable[[], LiveSession]] = {}  # keys of non-participant sessions
        self.seats = ControlSeats()  # which of a participant's connections controls (two tabs)
        self._lock = threading.Lock()
        self._events: queue.SimpleQueue[tuple[int, storage.NewEvent] | None] = queue.SimpleQueue()
        self._events_deadline: float | None = None  # at shutdown: retry until then
        self._event_thread = threading.Thread(target=self._write_events, name="live-events", daemon=True)
        self._event_thread.start()
        self._worker = ThreadPoolExecutor(1, thread_name_prefix="live-trial-end")
        self._closing = threading.Event()
        self._watchman = threading.Thread(target=self._close_abandoned, name="live-abandoned", daemon=True)
        self._watchman.start()
        self.warm = WarmWorkers(warm_workers if workers else 0, self._idle_worker)

    # --- runtimes -------------------------------------------------------------------------
    def _build(self, key: str) -> LiveSession:
        special = self.builders.get(key)
        if special is not None:
            return special()
        pid = self._owner[key]

        def trial_ended(summary: TrialSummary) -> None:  # stored on the worker thread
            self._worker.submit(self._store_trial_end, pid, summary)

        reports = _Reports(sink=self.samples,
                           on_event=lambda kind, payload: self._queue_event(pid, kind, payload),
                           on_trial_end=trial_ended,
                           name=key[:8])
        if self.workers:
            idle = self.warm.take()
            if idle is not None:
                idle.bind(**reports)
                return idle
            return self._idle_worker(**reports)
        runtime = SessionRuntime(**reports, controllers=self.conditions.factory, config=self.runtime_config)
        freeze_long_lived()  # the world and viewer live as long as the session (app.live.heap)
        return runtime

    def _idle_worker(self, **reports: Any) -> WorkerSessionRuntime:
        """A worker with the maps the server checked at its start loaded before the first
        trial; without ``reports`` (sink, callbacks, name) an idle one, bound when taken."""
        return WorkerSessionRuntime(**{"name": "idle", **reports}, preload_maps=self.conditions.factory.loaded(),
                                    launcher=self.launcher, config=self.runtime_config)

    def key_of(self, participant_id: int) -> str:
        with self._lock:
            if participant_id not in self._keys:
                key = secrets.token_hex(16)  # hex: no letters to spell a condition with
                self._keys[participant_id], self._owner[key] = key, participant_id
            return self._keys[participant_id]

    def runtime(self, participant_id: int) -> LiveSession:
        """The participant's runtime, started on first use (about a second)."""
        return self.sessions.get_or_create(self.key_of(participant_id))

    def existing(self, participant_id: int) -> LiveSession | None:
        key = self._keys.get(participant_id)
        return None if key is None else self.sessions.get(key)

    def port_of_key(self, key: str) -> int | tuple[str, int] | None:
        """Where a live key's viser server listens (for the relay); None if unknown."""
        return self.sessions.port(key)

    def view_path(self, participant_id: int) -> str | None:
        """Where the participant's page finds its 3-D view, once the runtime runs: a path, or
        a URL on ``view_origin``."""
        key = self._keys.get(participant_id)
        return None if key is None or key not in self.sessions else f"{self.view_origin or ''}/viser/{key}/"

    # --- trials ---------------------------------------------------------------------------
    def start_trial(self, db: Session, participant: Participant, step_id: str) -> Where:
        """Record the start (the rules refuse a wrong step before anything runs), then run it."""
        protocol = self.flow.protocol(db, participant)
        step = self.flow.trial_step(self.flow.where(db, participant), step_id)  # refused before any work
        assert step.condition_id is not None and step.duration_s is not None  # a trial step has both
        live_condition = self.conditions.live(protocol.condition(step.condition_id))
        runtime = self.runtime(participant.id)
        fault = (runtime.status().get("arm") or {}).get("fault")
        if fault:  # refused before a trial is recorded (the loop refuses it too)
            raise TrialError(f"the robot has stopped with an error ({fault}): the experimenter must recover it "
                             "first")
        started = self.flow.start_trial(db, participant, step_id)
        if not started.new:  # a double click, or a retry whose answer was lost: the trial runs already
            return started.where
        where, trial_id = started.where, started.trial_id
        self._trial[participant.id] = trial_id
        try:
            rules = protocol.clock
            clock = ClockPolicy(wait_for_page=rules.wait_for_page, pause_when_page_away=rules.pause_when_page_away,
                                page_needs=tuple(rules.page_needs))
            runtime.start_trial(trial_id, step.duration_s, live_condition, clock).result(timeout=5.0)
        except Exception:
            self._trial.pop(participant.id, None)
            self.flow.end_trial(db, participant, trial_id, completed=False, resets=0, gripper_toggles=0,
                                subtasks={})
            raise
        return where

    def _store_trial_end(self, participant_id: int, summary: TrialSummary) -> None:
        """Record a trial's end once its samples are written; while the database is away,
        retried every second for up to TRIAL_END_RETRY_S (then the trial stays running in
        the database until the restart rule marks it interrupted). A refusal of the storage
        layer (a StorageError) is final: trying again would not change it."""
        def store() -> None:
            self.samples.flush(timeout_s=5.0)
            with self.db.session() as s:
                p = storage.get_participant(s, participant_id=participant_id)
                self.flow.end_trial(s, p, summary.trial_id, completed=summary.reason == "completed",
                                    resets=summary.resets, gripper_toggles=summary.gripper_toggles,
                                    subtasks=summary.subtasks, active_s=summary.elapsed_s,
                                    paused_s=summary.paused_s, waited_s=summary.waited_s)

        def waiting(state: RetryCallState) -> None:
            log.warning("cannot store the end of trial %s yet: %s", summary.trial_id,
                        str(state.outcome.exception() if state.outcome is not None else None).splitlines()[0][:200])

        try:
            Retrying(retry=retry_if_not_exception_type(storage.StorageError), stop=stop_after_delay(TRIAL_END_RETRY_S),
                     wait=wait_fixed(1.0), before_sleep=waiting, reraise=True)(store)
        except Exception:  # noqa: BLE001 - logged; the trial stays running in the database until the restart rule
            log.exception("could not store the end of trial %s", summary.trial_id)
        finally:
            if self._trial.get(participant_id) == summary.trial_id:
                self._trial.pop(participant_id, None)

    def control(self, participant_id: int, command: str) -> None:
        """``pause``, ``resume`` or ``abort`` the participant's running trial (experimenter)."""
        runtime = self.existing(participant_id)
        if runtime is None:
            raise storage.NotFoundError("this participant has no live session")
        getattr(runtime, command)().result(timeout=5.0)
        if command == "abort":
            self.settle()

    def mark(self, participant_id: int, subtask: str) -> None:
        """The experimenter marks ``subtask`` done now in the participant's running trial."""
        self._existing_or_404(participant_id).mark(subtask).result(timeout=5.0)

    def recover(self, participant_id: int) -> None:
        """The experimenter's recovery of the robot's error in the participant's session;
        returns once the session's status says so too (a worker's status follows its reply
        within a batch period), so that the dashboard and the next trial's start see it."""
        runtime = self._existing_or_404(participant_id)
        runtime.recover().result(timeout=10.0)
        deadline = time.monotonic() + STATUS_FOLLOWS_S
        while (runtime.status().get("arm") or {}).get("fault") and time.monotonic() < deadline:
            time.sleep(0.01)

    def _existing_or_404(self, participant_id: int) -> LiveSession:
        runtime = self.existing(participant_id)
        if runtime is None:
            raise storage.NotFoundError("this participant has no live session")
        return runtime

    def settle(self) -> None:
        """Wait until every trial end reported so far is stored."""
        self._worker.submit(lambda: None).result(timeout=30.0)

    def stop(self, participant_id: int) -> bool:
        """Close the participant's runtime (a running trial ends as aborted) and store it all;
        False if there was none."""
        key = self._keys.get(participant_id)
        self.absence.forget(participant_id)
        if key is not None and self.sessions.close(key):
            self.settle()
            return True
        return False

    def close_session(self, participant_id: int, reason: str) -> bool:
        """Close the participant's live session and log why (a ``session_closed`` event);
        a running trial ends as aborted and is offered again. False if none was live."""
        trial_id = self._trial.get(participant_id)
        if not self.stop(participant_id):
            return False
        log.info("closed the live session of participant %s: %s", participant_id, reason)
        self._queue_event(participant_id, "session_closed", {"reason": reason, "trial_id": trial_id})
        return True

    def _close_abandoned(self) -> None:
        """Every ABANDON_CHECK_S: close the sessions whose page has been gone too long."""
        while not self._closing.wait(ABANDON_CHECK_S):
            for participant_id, key in list(self._keys.items()):
                if key not in self.sessions:
                    self.absence.forget(participant_id)
                    continue
                gone = self.absence.due(participant_id, self.seats.count(participant_id),
                                        in_trial=participant_id in self._trial, now=time.monotonic())
                if gone is None:
                    continue
                try:
                    self.close_session(participant_id, f"the participant's page was gone for {gone:.0f} s")
                except Exception:  # noqa: BLE001 - the next round tries again; the others go on
                    log.exception("could not close the abandoned session of participant %s", participant_id)

    # --- status ---------------------------------------------------------------------------
    def participant_status(self, participant_id: int) -> dict[str, Any] | None:
        """What the participant may see of their live session (no condition, no map)."""
        runtime = self.existing(participant_id)
        return None if runtime is None else runtime.status()

    def status_of(self, participant_id: int) -> dict[str, Any] | None:
        """For the experimenter: the participant's status, loop health (never waited for: a
        copy at most a second old), view path and ``pages_open``, the participant's pages
        connected now (0: the session lives on with no page; its latency and subtasks are
        then the last page's and the last trial's)."""
        runtime = self.existing(participant_id)
        if runtime is None:
            return None
        return {**runtime.status(), "stats": runtime.recent_stats(), "view": self.view_path(participant_id),
                "trial_id": self._trial.get(participant_id), "pages_open": self.seats.count(participant_id)}

    def writer_status(self) -> dict[str, Any]:
        """The sample writer's health (is the database keeping up?), JSON-ready."""
        s = self.samples.status
        return {"state": s.state.value, "appended": s.appended, "written": s.written, "pending": s.pending,
                "rejected": s.rejected, "last_error": s.last_error,
                "failing_since": None if s.failing_since is None else s.failing_since.isoformat()}

    # --- events ---------------------------------------------------------------------------
    def _queue_event(self, participant_id: int, kind: str, payload: dict[str, Any]) -> None:
        trial_id = payload.get("trial_id", self._trial.get(participant_id))
        self._events.put((participant_id, storage.NewEvent(kind=kind, payload=payload, trial_id=trial_id,
                                                           time=datetime.now(UTC))))

    def _write_events(self) -> None:
        """Batches of events per participant; a batch the database refuses (it is away) is
        kept and retried with the next one, up to MAX_PENDING_EVENTS (then the oldest go)."""
        stop = False
        pending: dict[int, list[storage.NewEvent]] = {}
        while not stop or pending:
            try:
                item = self._events.get(timeout=EVENT_FLUSH_S)
                while True:
                    if item is None:
                        stop = True
                        break
                    pending.setdefault(item[0], []).append(item[1])
                    item = self._events.get_nowait()
            except queue.Empty:
                pass
            for pid in list(pending):
                events = pending[pid]
                try:
                    with self.db.session() as s:
                        storage.add_events(s, participant_id=pid, events=events)
                    del pending[pid]
                except storage.StorageError:  # refused for good (an unknown trial...): retrying will not help
                    log.exception("could not store %d live events of participant %s", len(events), pid)
                    del pending[pid]
                except Exception as exc:  # noqa: BLE001 - the database is away: kept for the next attempt
                    if len(events) > MAX_PENDING_EVENTS:
                        log.error("dropping %d live events of participant %s", len(events) - MAX_PENDING_EVENTS, pid)
                        del events[:len(events) - MAX_PENDING_EVENTS]
                    log.warning("cannot store %d live events of participant %s yet: %s", len(events), pid,
                                str(exc).splitlines()[0][:200])
            if stop and pending:
                if self._events_deadline is None:
                    self._events_deadline = time.monotonic() + 10.0
                if time.monotonic() > self._events_deadline:
                    log.error("could not store %d live events at shutdown",
                              sum(len(v) for v in pending.values()))
                    return
                time.sleep(0.5)

    def close(self) -> None:
        """Stop every runtime, store what they reported, stop the writers."""
        self._closing.set()
        self._watchman.join(timeout=10.0)
        self.warm.close()
        self.sessions.close_all()
        self._worker.shutdown(wait=True)
        self._events.put(None)
        self._event_thread.join(timeout=10.0)
        self.samples.close()
