"""A participant's way through the protocol, kept in the database.

The protocol's rules (``study_protocol``) decide what may happen next; this
module carries an allowed step out and records it: every transition is a
``session`` event (action and step), so the state is rebuilt by replaying them
(:func:`study_protocol.replay`) after a restart, and the trials, answers and
condition runs are written through ``app.storage``, in the same transaction as
that event. Each step holds the participant's row in the database
(:func:`app.storage.lock_participant`) until it commits, so a double click, two tabs,
the trial's end racing a request, or two server processes on one PostgreSQL cannot
apply two transitions at once.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime

from sqlalchemy.orm import Session

from app import storage
from app.db.models import Participant
from study_protocol import (
    SUBTASKS,
    Assignment,
    Protocol,
    SessionPlan,
    SessionState,
    Step,
    apply,
    build_plan,
    classify_outcome,
    parse_protocol,
    replay,
    validate_response,
)

SESSION_EVENT = "session"


def utcnow() -> datetime:
    return datetime.now(UTC)


@dataclass(frozen=True)
class Where:
    """A participant's plan and current state."""

    plan: SessionPlan
    state: SessionState

    @property
    def step(self) -> Step | None:
        return None if self.state.step is None else self.plan.step(self.state.step)


@dataclass(frozen=True)
class StartedTrial:
    """A started trial step: the state after it, the trial's id, and whether it was started
    now (False: a retry found it running already)."""

    where: Where
    trial_id: int
    new: bool


class ProtocolCache:
    """Parsed protocols by study id (a study's protocol text never changes)."""

    def __init__(self) -> None:
        self._by_study: dict[int, Protocol] = {}
        self._lock = threading.Lock()

    def get(self, db: Session, study_id: int) -> Protocol:
        with self._lock:
            if study_id not in self._by_study:
                study = storage.get_study(db, study_id=study_id)
                self._by_study[study_id] = parse_protocol(study.protocol_yaml, f"study {study.name!r}")
            return self._by_study[study_id]


def plan_of(protocol: Protocol, participant: Participant) -> SessionPlan:
    """The participant's session plan from the stored assignment."""
    a = participant.assignment
    assert a is not None  # stored with the participant at enrolment
    assignment = Assignment(participant_index=participant.enrolment_index, order=tuple(a.condition_order),
                            method=a.method, row=a.latin_square_row, seed=a.seed)
    return build_plan(protocol, assignment)


@contextmanager
def one_step(db: Session, participant: Participant) -> Iterator[None]:
    """One protocol step of ``participant``: a transaction that holds their row from its
    start to its commit, so their steps happen one at a time wherever they are taken.
    Steps nest (the inner one joins the outer). ``participant`` is refreshed."""
    with storage.transaction(db):
        storage.lock_participant(db, participant=participant)
        yield


class Flow:
    """Transitions of participants' sessions; stateless apart from the protocols' cache."""

    def __init__(self, protocols: ProtocolCache | None = None, server_id: str | None = None) -> None:
        """server_id: this server's (``app.db.server_presence``), recorded with each trial it
        starts, so that other servers on the database leave its running trials alone."""
        self.protocols = protocols or ProtocolCache()
        self.server_id = server_id

    # --- reading --------------------------------------------------------------------------
    def where(self, db: Session, participant: Participant) -> Where:
        """The participant's plan and state, replayed from the stored session events."""
        plan = plan_of(self.protocols.get(db, participant.study_id), participant)
        events = storage.list_events(db, participant_id=participant.id, kind=SESSION_EVENT)
        state = replay(plan, [e.payload for e in events])
        return Where(plan, state)

    def protocol(self, db: Session, participant: Participant) -> Protocol:
        return self.protocols.get(db, participant.study_id)

    # --- transitions ----------------------------------------------------------------------
    # Each step is one transaction (storage.transaction): its data rows and the session event
    # its state is replayed from commit together or not at all, so a failure anywhere (the
    # database gone, the process killed) leaves the step undone and it can simply be tried
    # again. A retry of a step that did commit (its answer was lost on the way) changes
    # nothing and answers with the current state.
    def record(self, db: Session, participant: Participant, where: Where, action: str,
                step_id: str | None, trial_id: int | None = None) -> Where:
        """Check the transition against the rules, then stage it as a session event (the
        steps below, and the start-up repair, call it inside their transaction)."""
        state = apply(where.plan, where.state, action, step_id)
        payload = {"action": action} if step_id is None else {"action": action, "step": step_id}
        storage.add_event(db, participant_id=participant.id, kind=SESSION_EVENT, payload=payload,
                          trial_id=trial_id)
        return Where(where.plan, state)

    @staticmethod
    def _passed(where: Where, step_id: str) -> bool:
        """Whether the session is past ``step_id`` (a retried step that already happened)."""
        if where.state.status == "complete":
            return True
        if step_id not in where.plan.step_ids or where.state.step is None:
            return False
        return where.plan.index(step_id) < where.plan.index(where.state.step)

    def consent(self, db: Session, participant: Participant) -> Where:
        with one_step(db, participant):
            where = self.where(db, participant)
            if self._passed(where, "consent"):
                return where
            out = self.record(db, participant, where, "consent", "consent")
            storage.set_participant_status(db, participant_id=participant.id,
                                           status=storage.ParticipantStatus.active)
            return out

    @staticmethod
    def trial_step(where: Where, step_id: str) -> Step:
        """The trial step ``step_id`` if it may start now, or runs already (a retry); else the
        rules' TransitionError. Nothing is written: callers check before costly work."""
        if not (where.state.running and where.state.step == step_id):
            apply(where.plan, where.state, "start_trial", step_id)
        return where.plan.step(step_id)

    def start_trial(self, db: Session, participant: Participant, step_id: str) -> StartedTrial:
        """Start the current trial step: the new state and the stored trial's id. A retry
        while that trial runs starts nothing and returns it with ``new`` False."""
        with one_step(db, participant):
            where = self.where(db, participant)
            step = self.trial_step(where, step_id)  # refuse before writing anything
            assert step.condition_id is not None and step.trial_index is not None and step.trial_kind is not None
            if where.state.running:  # a retry of this very step
                running = storage.running_trial(db, participant_id=participant.id)
                if running is not None and running.step_id == step_id:
                    return StartedTrial(where, running.id, new=False)
                apply(where.plan, where.state, "start_trial", step_id)  # its trial is gone: the rules say why
            run = storage.condition_run(db, participant_id=participant.id, condition_id=step.condition_id)
            if run.started_at is None:
                storage.start_condition(db, condition_run_id=run.id)
            trial = storage.start_trial(db, condition_run_id=run.id, step_id=step_id,
                                        trial_index=step.trial_index, kind=step.trial_kind,
                                        server_id=self.server_id)
            out = self.record(db, participant, where, "start_trial", step_id, trial.id)
            return StartedTrial(out, trial.id, new=True)

    def end_trial(self, db: Session, participant: Participant, trial_id: int, *, completed: bool,
                  resets: int, gripper_toggles: int, subtasks: dict[str, float | None],
                  active_s: float | None = None, paused_s: float | None = None,
                  waited_s: float | None = None) -> Where:
        """Store a trial's end: ``completed`` moves on, otherwise (aborted) the trial repeats.
        active_s, paused_s, waited_s: the live clock's times [s] (None: not measured, as
        for a trial that never ran; the duration is then the wall time)."""
        with one_step(db, participant):
            where = self.where(db, participant)
            trial = storage.get_trial(db, trial_id=trial_id)
            if trial.status is not storage.TrialStatus.running:
                return where  # already ended (a withdrawal aborts the running trial itself)
            done: dict[str, float | None] = {k: subtasks.get(k) for k in SUBTASKS}
            outcome = classify_outcome(*(done[k] is not None for k in SUBTASKS))
            storage.finish_trial(db, trial_id=trial_id,
                                 status="completed" if completed else "aborted",
                                 resets=resets, gripper_toggles=gripper_toggles,
                                 grab_s=done["grab"], pour_s=done["pour"], dispose_s=done["dispose"],
                                 outcome=outcome, active_s=active_s, paused_s=paused_s, waited_s=waited_s)
            if where.state.running and where.state.step == trial.step_id:
                action = "finish_trial" if completed else "interrupt_trial"
                return self.record(db, participant, where, action, trial.step_id, trial_id)
            return where

    def submit(self, db: Session, participant: Participant, step_id: str, answers: dict) -> Where:
        """Validate and store the answers of the current questionnaire step. The same answers
        again (a retry) are a no-op; other answers to a step already passed are refused."""
        with one_step(db, participant):
            where = self.where(db, participant)
            if self._passed(where, step_id) and where.plan.step(step_id).kind == "questionnaire":
                step = where.plan.step(step_id)
                assert step.condition_id is not None and step.instrument is not None  # a questionnaire step
                stored = storage.submitted_answers(db, participant_id=participant.id,
                                                   condition_id=step.condition_id, instrument=step.instrument)
                if stored is not None and stored == validate_response(step.instrument, answers):
                    return where
            apply(where.plan, where.state, "submit_questionnaire", step_id)
            step = where.plan.step(step_id)
            assert step.condition_id is not None and step.instrument is not None  # submit_questionnaire's step
            checked = validate_response(step.instrument, answers)
            storage.save_questionnaire(db, participant_id=participant.id, condition_id=step.condition_id,
                                       instrument=step.instrument, answers=checked)
            out = self.record(db, participant, where, "submit_questionnaire", step_id)
            self.close_condition_if_left(db, participant, step, out)
            return out

    @staticmethod
    def close_condition_if_left(db: Session, participant: Participant, step: Step, where: Where) -> None:
        """Record the condition's end when the session has left it after ``step``."""
        following = where.step
        assert step.condition_id is not None  # a step of a condition
        if following is None or following.condition_id != step.condition_id:
            run = storage.condition_run(db, participant_id=participant.id, condition_id=step.condition_id)
            storage.finish_condition(db, condition_run_id=run.id)

    def finish(self, db: Session, participant: Participant) -> Where:
        with one_step(db, participant):
            where = self.where(db, participant)
            if where.state.status == "complete":
                return where
            out = self.record(db, participant, where, "finish", "final")
            storage.set_participant_status(db, participant_id=participant.id,
                                           status=storage.ParticipantStatus.completed)
            return out

    def withdraw(self, db: Session, participant: Participant, reason: str | None = None,
                 by: str | None = None) -> Where:
        with one_step(db, participant):
            where = self.where(db, participant)
            if where.state.status != "withdrawn":
                where = self.record(db, participant, where, "withdraw", None)
            if participant.status is not storage.ParticipantStatus.withdrawn:
                storage.withdraw(db, participant_id=participant.id, reason=reason, by=by)
            return where
