"""Trials: started, finished with their measures, interrupted by a restart, outcome overrides."""

from __future__ import annotations

from collections.abc import Callable
from datetime import datetime

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.db.enums import Outcome, ParticipantStatus, TrialKind, TrialStatus
from app.db.models import ConditionRun, Participant, Trial
from app.storage._common import (
    aware,
    committing,
    get_or_raise,
    optional_seconds,
    require_count,
    require_enum,
    require_text,
)
from app.storage.errors import InvalidValueError, ParticipantWithdrawnError, TrialStateError
from app.storage.events import NewEvent, stage_event

#: the statuses a running trial can finish with
FINAL_STATUSES = (TrialStatus.completed, TrialStatus.interrupted, TrialStatus.aborted)


def get_trial(session: Session, *, trial_id: int) -> Trial:
    """The trial with this id; :class:`NotFoundError` if there is none."""
    return get_or_raise(session, Trial, trial_id, "trial")


def start_trial(session: Session, *, condition_run_id: int, step_id: str, trial_index: int,
                kind: TrialKind | str, started_at: datetime | None = None,
                server_id: str | None = None) -> Trial:
    """Start a trial of protocol step ``step_id`` (e.g. ``c2.trial1``) in a condition run.

    server_id: the server that runs it (``app.db.server_presence``; None: unknown, so any
    server's start-up takes it for left behind).

    trial_index: the trial's number within its condition (the export's trial_index).
    The attempt number counts earlier trials of the same step (a repeat after an
    interruption is attempt 2). Raises :class:`TrialStateError` while another
    trial of the participant is running, and :class:`ParticipantWithdrawnError`
    after withdrawal.
    """
    run = get_or_raise(session, ConditionRun, condition_run_id, "condition run")
    step_id = require_text(step_id, "step id", 64)
    require_count(trial_index, "trial_index")
    kind = require_enum(TrialKind, kind, "trial kind")
    participant = run.participant
    if participant.status is ParticipantStatus.withdrawn:
        raise ParticipantWithdrawnError(f"participant {participant.code} has withdrawn")
    running = running_trial(session, participant_id=participant.id)
    if running is not None:
        raise TrialStateError(f"participant {participant.code} has trial {running.id} "
                              f"({running.step_id}) running; finish it first")
    earlier = session.scalar(select(func.count()).select_from(Trial).where(
        Trial.condition_run_id == condition_run_id, Trial.step_id == step_id)) or 0
    trial = Trial(condition_run_id=condition_run_id, step_id=step_id, trial_index=trial_index,
                  kind=kind, attempt=earlier + 1, started_at=aware(started_at, "start time"),
                  status=TrialStatus.running, server_id=server_id)
    with committing(session, conflict=f"step {step_id!r} was started concurrently"):
        session.add(trial)
    return trial


def running_trial(session: Session, *, participant_id: int) -> Trial | None:
    """The participant's running trial, if any."""
    return session.scalars(select(Trial).join(ConditionRun).where(
        ConditionRun.participant_id == participant_id,
        Trial.status == TrialStatus.running)).first()


def finish_trial(
    session: Session, *, trial_id: int, status: TrialStatus | str = TrialStatus.completed,
    ended_at: datetime | None = None, resets: int = 0, gripper_toggles: int = 0,
    grab_s: float | None = None, pour_s: float | None = None, dispose_s: float | None = None,
    outcome: Outcome | str | None = None, active_s: float | None = None, paused_s: float | None = None,
    waited_s: float | None = None,
) -> Trial:
    """Finish a running trial with its measures.

    active_s: the trial clock's active time [s], stored as ``duration_s`` (None: the
    wall time from start to end); paused_s: time its clock was held after it started
    (pauses, the page away); waited_s: time it waited for the participant's page
    before its clock started.

    grab_s, pour_s, dispose_s: seconds from the trial's start at which each
    subtask was achieved (None: not achieved). outcome: the automatic outcome
    (``full``, ``no_pour``, ``partial``, ``none``). Raises :class:`TrialStateError`
    when the trial is not running.
    """
    trial = get_trial(session, trial_id=trial_id)
    status = require_enum(TrialStatus, status, "trial status")
    if status not in FINAL_STATUSES:
        raise InvalidValueError(f"a trial finishes as one of {[s.value for s in FINAL_STATUSES]}, "
                                f"not {status.value!r}")
    if trial.status is not TrialStatus.running:
        raise TrialStateError(f"trial {trial_id} ({trial.step_id}) is {trial.status.value}, "
                              "not running; it cannot be finished again")
    ended_at = aware(ended_at, "end time")
    duration = (ended_at - trial.started_at).total_seconds()
    if duration < 0:
        raise InvalidValueError(f"trial {trial_id} would end at {ended_at}, before its start "
                                f"{trial.started_at}")
    with committing(session):
        trial.status = status
        trial.ended_at = ended_at
        trial.duration_s = duration if active_s is None else optional_seconds(active_s, "active_s")
        trial.paused_s = optional_seconds(paused_s, "paused_s")
        trial.waited_s = optional_seconds(waited_s, "waited_s")
        trial.resets = require_count(resets, "resets")
        trial.gripper_toggles = require_count(gripper_toggles, "gripper_toggles")
        trial.grab_s = optional_seconds(grab_s, "grab_s")
        trial.pour_s = optional_seconds(pour_s, "pour_s")
        trial.dispose_s = optional_seconds(dispose_s, "dispose_s")
        trial.outcome = _outcome(outcome)
    return trial


def mark_interrupted_trials(session: Session, *, at: datetime | None = None, reason: str = "server restart",
                            server_alive: Callable[[str | None], bool] | None = None) -> list[Trial]:
    """Mark the ``running`` trials whose server has stopped ``interrupted``; returns them.

    A trial left running by a process that stopped cannot continue: its end is
    set to ``at`` (default now) and an ``trial_interrupted`` event is logged for
    each, so the experimenter can repeat it (the repeat is a new attempt).
    server_alive: whether a trial's ``server_id`` still runs (None: every running
    trial is taken for left behind, as by the only server of a database).
    """
    at = aware(at, "interruption time")
    trials = [t for t in session.scalars(select(Trial).where(Trial.status == TrialStatus.running)
                                         .order_by(Trial.id))
              if server_alive is None or not server_alive(t.server_id)]
    with committing(session):
        for trial in trials:
            trial.status = TrialStatus.interrupted
            trial.ended_at = at
            trial.duration_s = max(0.0, (at - trial.started_at).total_seconds())
            stage_event(session, participant_id=trial.condition_run.participant_id, event=NewEvent(
                kind="trial_interrupted", trial_id=trial.id, time=at, payload={"reason": reason}))
    return trials


def override_outcome(session: Session, *, trial_id: int, outcome: Outcome | str, by: str,
                     note: str | None = None, at: datetime | None = None) -> Trial:
    """Record an experimenter's correction of a finished trial's outcome.

    The automatic outcome stays; the override (who, when, why) is stored beside
    it and logged as an ``outcome_override`` event with the previous values.
    """
    trial = get_trial(session, trial_id=trial_id)
    if trial.status is TrialStatus.running:
        raise TrialStateError(f"trial {trial_id} is still running; override its outcome after "
                              "it has finished")
    new = _outcome(outcome)
    if new is None:
        raise InvalidValueError("an override needs an outcome")
    by = require_text(by, "override_by", 100)
    at = aware(at, "override time")
    previous = trial.override_outcome
    with committing(session):
        trial.override_outcome = new
        trial.override_by = by
        trial.override_at = at
        trial.override_note = note
        stage_event(session, participant_id=trial.condition_run.participant_id, event=NewEvent(
            kind="outcome_override", trial_id=trial.id, time=at, payload={
                "automatic": None if trial.outcome is None else trial.outcome.value,
                "previous_override": None if previous is None else previous.value,
                "override": new.value, "by": by, "note": note}))
    return trial


def list_trials(session: Session, *, participant_id: int) -> list[Trial]:
    """The participant's trials in the order they were started."""
    return list(session.scalars(select(Trial).join(ConditionRun).where(
        ConditionRun.participant_id == participant_id).order_by(Trial.started_at, Trial.id)))


def study_trials(session: Session, *, study_id: int) -> list[Trial]:
    """Every trial of a study, by participant then start."""
    return list(session.scalars(
        select(Trial).join(ConditionRun).join(Participant)
        .where(Participant.study_id == study_id)
        .order_by(Participant.enrolment_index, Trial.started_at, Trial.id)))


def _outcome(value: Outcome | str | None) -> Outcome | None:
    return None if value is None else require_enum(Outcome, value, "outcome")
