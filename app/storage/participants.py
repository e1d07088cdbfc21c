"""Participants: enrolment (code, access token, condition order), lookup by token, withdrawal."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from datetime import datetime
from typing import Any, cast

from sqlalchemy import CursorResult, func, select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.db.enums import ParticipantStatus, TrialStatus
from app.db.models import Assignment, ConditionRun, Participant, Study, Trial
from app.storage._common import aware, committing, get_or_raise, in_transaction, require_enum, require_text
from app.storage.errors import (
    ConflictError,
    InvalidTokenError,
    InvalidValueError,
    NotFoundError,
    ParticipantWithdrawnError,
)
from app.storage.events import NewEvent, stage_event
from app.storage.tokens import hash_token, new_token, verify_token

#: how often enrolment retries when another enrolment took the same index meanwhile
_ENROL_ATTEMPTS = 5


@dataclass(frozen=True)
class ConditionPlan:
    """The conditions a participant meets, in order, and how that order was drawn.

    condition_order: condition ids, e.g. ("ms", "noah", "scl", "ae_loss").
    method: how the order was drawn, e.g. "latin_square" or "random".
    labels: what the participant is shown for each condition (single-blind);
        default "Mapping 1", "Mapping 2", ... by position.
    """

    condition_order: Sequence[str]
    method: str
    latin_square_row: int | None = None
    seed: int | None = None
    labels: Sequence[str] | None = None

    def checked(self) -> tuple[list[str], list[str]]:
        """The condition ids and labels, validated."""
        order = [require_text(c, "condition id", 64) for c in self.condition_order]
        if not order:
            raise InvalidValueError("a condition order needs at least one condition")
        if len(set(order)) != len(order):
            raise InvalidValueError(f"condition order {order} repeats a condition")
        labels = ([f"Mapping {i}" for i in range(1, len(order) + 1)] if self.labels is None
                  else [require_text(x, "condition label", 64) for x in self.labels])
        if len(labels) != len(order):
            raise InvalidValueError(f"{len(labels)} labels for {len(order)} conditions")
        require_text(self.method, "assignment method", 32)
        return order, labels


def participant_code(enrolment_index: int) -> str:
    """The default pseudonymous code: ``P001`` for enrolment index 0."""
    return f"P{enrolment_index + 1:03d}"


def enrol_participant(
    session: Session, *, study_id: int,
    plan: ConditionPlan | Callable[[int], ConditionPlan], code: str | None = None,
) -> tuple[Participant, str]:
    """Enrol the next participant of a study; returns it and its access token.

    The token is returned only here (it is stored hashed): put it in the
    participant's link now. ``plan`` is the condition plan, or a function of the
    enrolment index (0 for the first participant) that draws it, which is how
    counterbalancing is applied. ``code`` defaults to ``P001``, ``P002``...
    The participant, its assignment and its condition runs are written in one
    transaction; raises :class:`ConflictError` when ``code`` is taken.
    """
    get_or_raise(session, Study, study_id, "study")
    if code is not None:
        code = require_text(code, "participant code", 32)
    for _ in range(_ENROL_ATTEMPTS):
        index = _next_enrolment_index(session, study_id)
        chosen = plan(index) if callable(plan) else plan
        order, labels = chosen.checked()
        token = new_token()
        participant = Participant(study_id=study_id, code=code or participant_code(index),
                                  token_hash=hash_token(token), enrolment_index=index)
        participant.assignment = Assignment(
            condition_order=order, method=chosen.method.strip(),
            latin_square_row=chosen.latin_square_row, seed=chosen.seed)
        participant.condition_runs = [
            ConditionRun(condition_id=c, position=i, label=label)
            for i, (c, label) in enumerate(zip(order, labels, strict=True), start=1)]
        try:
            with committing(session):
                session.add(participant)
        except IntegrityError:
            if _taken(session, study_id, Participant.enrolment_index, index):
                continue  # a concurrent enrolment took this index: draw again with the next
            if _taken(session, study_id, Participant.code, participant.code):
                raise ConflictError(
                    f"participant code {participant.code!r} is taken in study {study_id}") from None
            raise
        return participant, token
    raise ConflictError(f"could not enrol in study {study_id}: the enrolment index kept being "
                        "taken by concurrent enrolments; try again")


def _taken(session: Session, study_id: int, column: Any, value: object) -> bool:
    return session.scalars(select(Participant.id).where(
        Participant.study_id == study_id, column == value)).first() is not None


def _next_enrolment_index(session: Session, study_id: int) -> int:
    top = session.scalar(select(func.max(Participant.enrolment_index))
                         .where(Participant.study_id == study_id))
    return 0 if top is None else top + 1


def get_participant(session: Session, *, participant_id: int) -> Participant:
    """The participant with this id; :class:`NotFoundError` if there is none."""
    return get_or_raise(session, Participant, participant_id, "participant")


def participant_by_code(session: Session, *, study_id: int, code: str) -> Participant:
    """The participant of ``study_id`` with pseudonymous ``code`` (``P001``)."""
    participant = session.scalars(select(Participant).where(
        Participant.study_id == study_id, Participant.code == code)).one_or_none()
    if participant is None:
        raise NotFoundError(f"no participant {code!r} in study {study_id}")
    return participant


def participant_by_token(session: Session, *, token: str,
                         allow_withdrawn: bool = False) -> Participant:
    """The participant whose access token is ``token``.

    The token is hashed and looked up by its hash, then compared in constant
    time. Raises :class:`InvalidTokenError` for an unknown token and
    :class:`ParticipantWithdrawnError` for a withdrawn participant (unless
    ``allow_withdrawn``).
    """
    if not isinstance(token, str) or not token:
        raise InvalidTokenError("no access token given")
    token_hash = hash_token(token)
    participant = session.scalars(
        select(Participant).where(Participant.token_hash == token_hash)).one_or_none()
    if participant is None or not verify_token(token, participant.token_hash):
        raise InvalidTokenError("this access link is not valid (unknown token)")
    if participant.status is ParticipantStatus.withdrawn and not allow_withdrawn:
        raise ParticipantWithdrawnError(f"participant {participant.code} has withdrawn")
    return participant


def list_participants(session: Session, *, study_id: int) -> list[Participant]:
    """The participants of a study in enrolment order."""
    return list(session.scalars(select(Participant).where(Participant.study_id == study_id)
                                .order_by(Participant.enrolment_index)))


def lock_participant(session: Session, *, participant: Participant) -> Participant:
    """Hold the participant's row until the caller's :func:`~app.storage.transaction` ends,
    so that one of their protocol steps at a time reads and changes their session, across
    threads, processes and machines on one database. Returns the participant as stored now.

    PostgreSQL locks the row (``SELECT ... FOR UPDATE``): another step of the same
    participant waits for this transaction's end, other participants do not wait.
    SQLite locks by database: a no-op write of the row (its status to itself; not its
    key, which would make SQLite check the rows that refer to it) takes the file's write lock
    (a ``SELECT`` would take none), which its other writers wait for (the busy timeout).
    """
    if not in_transaction(session):
        raise RuntimeError("lock_participant must run inside storage.transaction(session): the lock "
                           "ends with the transaction")
    mine = Participant.id == participant.id
    if session.get_bind().dialect.name == "postgresql":
        rows = len(session.scalars(select(Participant.id).where(mine).with_for_update()).all())
    else:
        written = session.execute(update(Participant).where(mine).values(status=Participant.status)
                                  .execution_options(synchronize_session=False))
        rows = cast(CursorResult, written).rowcount
    if rows != 1:
        raise NotFoundError(f"no participant with id {participant.id}")
    session.refresh(participant)  # what another step committed while this one waited
    return participant


def rotate_token(session: Session, *, participant_id: int) -> str:
    """A new access token for the participant (the old link stops working); returns it."""
    participant = get_participant(session, participant_id=participant_id)
    token = new_token()
    with committing(session):
        participant.token_hash = hash_token(token)
    return token


def set_participant_status(session: Session, *, participant_id: int,
                           status: ParticipantStatus) -> Participant:
    """Mark the participant ``enrolled``, ``active`` or ``completed`` (see also :func:`withdraw`)."""
    status = require_enum(ParticipantStatus, status, "participant status")
    if status is ParticipantStatus.withdrawn:
        raise InvalidValueError("use withdraw() to withdraw a participant")
    participant = get_participant(session, participant_id=participant_id)
    if participant.status is ParticipantStatus.withdrawn:
        raise ParticipantWithdrawnError(f"participant {participant.code} has withdrawn")
    with committing(session):
        participant.status = status
    return participant


def withdraw(session: Session, *, participant_id: int, at: datetime | None = None,
             reason: str | None = None, by: str | None = None) -> Participant:
    """Withdraw the participant: no new trials or answers; a running trial becomes ``aborted``.

    Their data stay (deleting them is a separate decision). reason: why (the export's
    ``withdrawal_reason``); by: the experimenter who did it (kept in the event, left out
    of the export). Raises :class:`ParticipantWithdrawnError` when already withdrawn.
    """
    participant = get_participant(session, participant_id=participant_id)
    if participant.status is ParticipantStatus.withdrawn:
        raise ParticipantWithdrawnError(
            f"participant {participant.code} withdrew already at {participant.withdrawn_at}")
    at = aware(at, "withdrawal time")
    running = session.scalars(select(Trial).join(ConditionRun).where(
        ConditionRun.participant_id == participant_id, Trial.status == TrialStatus.running)).all()
    with committing(session):
        for trial in running:
            trial.status = TrialStatus.aborted
            trial.ended_at = at
            trial.duration_s = max(0.0, (at - trial.started_at).total_seconds())
        participant.status = ParticipantStatus.withdrawn
        participant.withdrawn_at = at
        stage_event(session, participant_id=participant_id, event=NewEvent(
            kind="withdrawn", time=at,
            payload={"reason": reason, "aborted_trial_ids": [t.id for t in running],
                     **({"by": by} if by else {})}))
    return participant


def condition_runs(session: Session, *, participant_id: int) -> list[ConditionRun]:
    """The participant's condition runs by position (1..n)."""
    return list(session.scalars(select(ConditionRun).where(
        ConditionRun.participant_id == participant_id).order_by(ConditionRun.position)))


def condition_run(session: Session, *, participant_id: int, condition_id: str) -> ConditionRun:
    """The participant's run of ``condition_id``; :class:`NotFoundError` if not assigned."""
    run = session.scalars(select(ConditionRun).where(
        ConditionRun.participant_id == participant_id,
        ConditionRun.condition_id == condition_id)).one_or_none()
    if run is None:
        raise NotFoundError(
            f"condition {condition_id!r} is not assigned to participant {participant_id}")
    return run


def start_condition(session: Session, *, condition_run_id: int,
                    at: datetime | None = None) -> ConditionRun:
    """Record when the participant began this condition (kept if already set)."""
    run = get_or_raise(session, ConditionRun, condition_run_id, "condition run")
    if run.started_at is None:
        with committing(session):
            run.started_at = aware(at, "start time")
    return run


def finish_condition(session: Session, *, condition_run_id: int,
                     at: datetime | None = None) -> ConditionRun:
    """Record when the participant finished this condition."""
    run = get_or_raise(session, ConditionRun, condition_run_id, "condition run")
    at = aware(at, "finish time")
    with committing(session):
        if run.started_at is None:
            run.started_at = at
        run.finished_at = at
    return run
