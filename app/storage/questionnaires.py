"""Questionnaire responses: one submission per participant, condition and instrument."""

from __future__ import annotations

import math
from collections.abc import Mapping
from datetime import datetime

from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.db.enums import ParticipantStatus
from app.db.models import ConditionRun, QuestionnaireResponse
from app.storage._common import aware, committing, require_text
from app.storage.errors import (
    DuplicateSubmissionError,
    InvalidValueError,
    ParticipantWithdrawnError,
)
from app.storage.participants import condition_run, get_participant


def save_questionnaire(
    session: Session, *, participant_id: int, condition_id: str, instrument: str,
    answers: Mapping[str, int | float], submitted_at: datetime | None = None,
) -> QuestionnaireResponse:
    """Store the answers of ``instrument`` (``nasa_tlx``, ``likert``) after ``condition_id``.

    answers: item id -> numeric value (NASA-TLX 0-100, Likert 1-7); which items
    an instrument has and their ranges are checked by the protocol
    (``study_protocol``), not here. Raises :class:`DuplicateSubmissionError` when
    this participant already answered this instrument for this condition,
    :class:`NotFoundError` when the condition is not one of theirs and
    :class:`ParticipantWithdrawnError` after withdrawal.
    """
    participant = get_participant(session, participant_id=participant_id)
    if participant.status is ParticipantStatus.withdrawn:
        raise ParticipantWithdrawnError(f"participant {participant.code} has withdrawn")
    instrument = require_text(instrument, "instrument", 32)
    run = condition_run(session, participant_id=participant_id, condition_id=condition_id)
    checked = _checked_answers(answers, instrument)
    response = QuestionnaireResponse(
        participant_id=participant_id, condition_id=run.condition_id, instrument=instrument,
        answers=checked, submitted_at=aware(submitted_at, "submission time"))
    # read now: after a failed write inside a transaction the rows cannot be loaded again
    duplicate = (f"participant {participant.code} has already submitted {instrument} for condition "
                 f"{run.condition_id!r} (position {run.position}); a second submission is refused")
    try:
        with committing(session):
            session.add(response)
    except IntegrityError as exc:
        raise DuplicateSubmissionError(duplicate) from exc
    return response


def _checked_answers(answers: Mapping[str, int | float], instrument: str) -> dict[str, float | int]:
    if not isinstance(answers, Mapping) or not answers:
        raise InvalidValueError(f"{instrument} answers must be a non-empty mapping item -> value")
    checked: dict[str, float | int] = {}
    for item, value in answers.items():
        require_text(item, f"{instrument} item id", 64)
        if isinstance(value, bool) or not isinstance(value, int | float) \
                or not math.isfinite(value):
            raise InvalidValueError(
                f"{instrument} item {item!r} must have a finite number, got {value!r}")
        checked[item] = value
    return checked


def list_questionnaires(session: Session, *, participant_id: int) -> list[QuestionnaireResponse]:
    """The participant's responses in condition position order, then instrument."""
    return list(session.scalars(
        select(QuestionnaireResponse)
        .join(ConditionRun, (ConditionRun.participant_id == QuestionnaireResponse.participant_id)
              & (ConditionRun.condition_id == QuestionnaireResponse.condition_id))
        .where(QuestionnaireResponse.participant_id == participant_id)
        .order_by(ConditionRun.position, QuestionnaireResponse.instrument)))


def has_submitted(session: Session, *, participant_id: int, condition_id: str,
                  instrument: str) -> bool:
    """Whether this instrument was answered for this condition already."""
    return submitted_answers(session, participant_id=participant_id, condition_id=condition_id,
                             instrument=instrument) is not None


def submitted_answers(session: Session, *, participant_id: int, condition_id: str,
                      instrument: str) -> dict[str, float | int] | None:
    """The stored answers of this instrument for this condition, or None if not answered."""
    return session.scalars(select(QuestionnaireResponse.answers).where(
        QuestionnaireResponse.participant_id == participant_id,
        QuestionnaireResponse.condition_id == condition_id,
        QuestionnaireResponse.instrument == instrument)).first()
