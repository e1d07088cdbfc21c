"""What the server puts right at start: trials a stopped server left running, and sessions
that an older version left half-written.

Trials left running cannot go on: they become interrupted, and their sessions
offer the same trial again as the next attempt. Before every protocol step became one
transaction (:mod:`app.services.flow`), a step was two commits: its data row, then the ``session`` event the state is
replayed from. A server killed (or a database lost) between them left a
participant stuck: their answers stored but the state still at the
questionnaire, or their trial ended while the state said it ran. At each start,
every such session is brought forward by recording the transition its stored
data prove, and the participant's status is made to agree with the session.
"""

from __future__ import annotations

import logging
from collections.abc import Callable

from sqlalchemy.orm import Session

from app import storage
from app.db.models import Participant
from app.services.flow import Flow, Where, one_step

log = logging.getLogger(__name__)


def recover(db: Session, flow: Flow, server_alive: Callable[[str | None], bool] | None = None) -> list[int]:
    """Interrupt the trials left running, then repair every session (:func:`repair_sessions`).
    Returns the interrupted trials' ids. server_alive: as for :func:`interrupt_left_behind`."""
    interrupted = interrupt_left_behind(db, flow, server_alive)
    repair_sessions(db, flow)
    return interrupted


def interrupt_left_behind(db: Session, flow: Flow, server_alive: Callable[[str | None], bool] | None = None,
                          reason: str = "server restart") -> list[int]:
    """Interrupt the running trials whose server has stopped, each recorded as its session's
    ``interrupt_trial`` (offered again as the next attempt); returns their ids.
    server_alive: whether a trial's server still runs (``ServerPresence.alive``; None: every
    running trial is left behind, as for the only server of a database)."""
    with storage.transaction(db):
        trials = storage.mark_interrupted_trials(db, reason=reason, server_alive=server_alive)
        for trial in trials:
            participant = trial.condition_run.participant
            with one_step(db, participant):
                where = flow.where(db, participant)
                if where.state.running and where.state.step == trial.step_id:
                    flow.record(db, participant, where, "interrupt_trial", trial.step_id, trial.id)
    return [t.id for t in trials]


def repair_sessions(db: Session, flow: Flow) -> list[str]:
    """Repair every participant's session; returns what was repaired, one line each.

    Each participant is repaired in a transaction of its own; one that cannot be
    (a study whose protocol no longer parses) is logged and left as it is.
    """
    repaired: list[str] = []
    for study in storage.list_studies(db):
        for participant in storage.list_participants(db, study_id=study.id):
            try:
                with one_step(db, participant):
                    notes = repair_participant(db, flow, participant)
            except Exception:  # noqa: BLE001 - the others are repaired anyway
                log.exception("could not check the session of participant %s", participant.code)
                continue
            for note in notes:
                log.warning("repaired the session of participant %s: %s", participant.code, note)
                repaired.append(f"{participant.code}: {note}")
    return repaired


def repair_participant(db: Session, flow: Flow, participant: Participant) -> list[str]:
    """Stage the repairs of one participant's session (inside the caller's transaction)."""
    where = flow.where(db, participant)
    withdrawn = participant.status is storage.ParticipantStatus.withdrawn
    if withdrawn or where.state.status == "withdrawn":
        if withdrawn == (where.state.status == "withdrawn"):
            return []
        flow.withdraw(db, participant, reason="recorded at start: the withdrawal was half-written")
        return ["the withdrawal was half-written; it is complete now"]
    notes: list[str] = []
    while True:
        moved = _forward(db, flow, participant, where)
        if moved is None:
            break
        where, note = moved
        notes.append(note)
    notes += _agree_status(db, participant, where)
    return notes


def _forward(db: Session, flow: Flow, participant: Participant, where: Where) -> tuple[Where, str] | None:
    """The transition the stored data prove happened at the current step, recorded; None if none."""
    step = where.step
    if step is None or where.state.status != "active":
        return None
    if step.kind == "questionnaire":
        assert step.condition_id is not None and step.instrument is not None  # a questionnaire step
        if storage.submitted_answers(db, participant_id=participant.id, condition_id=step.condition_id,
                                     instrument=step.instrument) is None:
            return None
        after = flow.record(db, participant, where, "submit_questionnaire", step.id)
        flow.close_condition_if_left(db, participant, step, after)
        return after, f"the answers of {step.id} were stored without their step; it is recorded"
    if step.kind == "trial" and where.state.running:
        attempts = [t for t in storage.list_trials(db, participant_id=participant.id) if t.step_id == step.id]
        latest = attempts[-1] if attempts else None
        if latest is None or latest.status is storage.TrialStatus.running:
            return None
        done = latest.status is storage.TrialStatus.completed
        after = flow.record(db, participant, where, "finish_trial" if done else "interrupt_trial", step.id,
                            latest.id)
        return after, (f"trial {latest.id} ({step.id}) ended {latest.status.value} but its session still "
                       "ran it; its end is recorded")
    return None


def _agree_status(db: Session, participant: Participant, where: Where) -> list[str]:
    """Make the participant's status say what the session says (active after consent, completed
    at the end)."""
    status = participant.status
    if where.state.status == "complete" and status is not storage.ParticipantStatus.completed:
        wanted = storage.ParticipantStatus.completed
    elif where.state.status == "active" and where.state.step != "consent" \
            and status is storage.ParticipantStatus.enrolled:
        wanted = storage.ParticipantStatus.active
    else:
        return []
    storage.set_participant_status(db, participant_id=participant.id, status=wanted)
    return [f"the status was {status.value}, the session says {wanted.value}; it is {wanted.value} now"]
