"""The event log of a participant: what happened when (input lost, reset, override...)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from datetime import datetime
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.db.models import Event, Participant, Trial
from app.storage._common import aware, committing, get_or_raise, require_json, require_text
from app.storage.errors import InvalidValueError, NotFoundError


@dataclass(frozen=True)
class NewEvent:
    """An event to record: ``kind`` (e.g. ``"reset"``), a JSON payload, and optionally its trial.

    time: when it happened (timezone-aware); None means when it is stored.
    """

    kind: str
    payload: Mapping[str, Any] = field(default_factory=dict)
    trial_id: int | None = None
    time: datetime | None = None


def stage_event(session: Session, *, participant_id: int, event: NewEvent) -> Event:
    """Add one event to the session without committing (for writes that log what they do)."""
    payload = dict(event.payload)
    require_json(payload, f"payload of event {event.kind!r}")
    row = Event(participant_id=participant_id, trial_id=event.trial_id,
                kind=require_text(event.kind, "event kind", 64),
                time=aware(event.time, "event time"), payload=payload)
    session.add(row)
    return row


def add_events(session: Session, *, participant_id: int, events: Iterable[NewEvent]) -> list[Event]:
    """Record ``events`` of one participant in one transaction (all or none).

    Raises :class:`NotFoundError` for an unknown participant or trial, and
    :class:`InvalidValueError` for a payload that is not JSON or a trial of
    another participant.
    """
    get_or_raise(session, Participant, participant_id, "participant")
    events = list(events)
    trial_ids = {e.trial_id for e in events if e.trial_id is not None}
    _check_trials_belong(session, participant_id, trial_ids)
    with committing(session):
        rows = [stage_event(session, participant_id=participant_id, event=e) for e in events]
    return rows


def add_event(session: Session, *, participant_id: int, kind: str,
              payload: Mapping[str, Any] | None = None, trial_id: int | None = None,
              time: datetime | None = None) -> Event:
    """Record one event (see :func:`add_events`)."""
    event = NewEvent(kind=kind, payload=payload or {}, trial_id=trial_id, time=time)
    return add_events(session, participant_id=participant_id, events=[event])[0]


def list_events(session: Session, *, participant_id: int, kind: str | None = None) -> list[Event]:
    """The participant's events in time order, optionally only those of one ``kind``."""
    query = select(Event).where(Event.participant_id == participant_id)
    if kind is not None:
        query = query.where(Event.kind == kind)
    return list(session.scalars(query.order_by(Event.time, Event.id)))


def _check_trials_belong(session: Session, participant_id: int, trial_ids: set[int]) -> None:
    for trial_id in sorted(trial_ids):
        trial = session.get(Trial, trial_id)
        if trial is None:
            raise NotFoundError(f"no trial with id {trial_id}")
        if trial.condition_run.participant_id != participant_id:
            raise InvalidValueError(
                f"trial {trial_id} belongs to another participant than {participant_id}")
