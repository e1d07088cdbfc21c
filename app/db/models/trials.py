"""Trials, the event log and questionnaire responses."""

from __future__ import annotations

from datetime import datetime
from typing import TYPE_CHECKING, Any

from sqlalchemy import (
    JSON,
    CheckConstraint,
    ForeignKey,
    ForeignKeyConstraint,
    Index,
    String,
    Text,
    UniqueConstraint,
)
from sqlalchemy.orm import Mapped, mapped_column, relationship

from app.db.base import Base, utcnow
from app.db.enums import Outcome, TrialKind, TrialStatus, enum_column

if TYPE_CHECKING:
    from app.db.models.study import ConditionRun


class Trial(Base):
    """One attempt at one protocol step (``c2.trial1``) of a condition run.

    Times are wall-clock UTC; ``duration_s`` (the clock's active time), ``paused_s``
    (held after it started: pauses, the page away), ``waited_s`` (waiting for the
    participant's page before it started) and the subtask times are seconds of the
    trial's clock (a subtask time is None when it was not achieved).
    ``outcome`` is the automatic one; an experimenter's correction goes to the
    ``override_*`` columns and never replaces it.
    """

    __tablename__ = "trials"
    __table_args__ = (
        UniqueConstraint("condition_run_id", "step_id", "attempt"),
        CheckConstraint("attempt >= 1", name="attempt_positive"),
        CheckConstraint("resets >= 0 AND gripper_toggles >= 0", name="counts_non_negative"),
    )

    id: Mapped[int] = mapped_column(primary_key=True)
    condition_run_id: Mapped[int] = mapped_column(ForeignKey("condition_runs.id"), index=True)
    step_id: Mapped[str] = mapped_column(String(64))
    trial_index: Mapped[int]
    kind: Mapped[TrialKind] = mapped_column(enum_column(TrialKind, "trial_kind"))
    attempt: Mapped[int] = mapped_column(default=1)
    started_at: Mapped[datetime] = mapped_column(default=utcnow)
    ended_at: Mapped[datetime | None]
    duration_s: Mapped[float | None]
    paused_s: Mapped[float | None]
    waited_s: Mapped[float | None]
    server_id: Mapped[str | None] = mapped_column(String(32))  # the server running it (server_presence)
    status: Mapped[TrialStatus] = mapped_column(
        enum_column(TrialStatus, "trial_status"), default=TrialStatus.running, index=True)
    resets: Mapped[int] = mapped_column(default=0)
    gripper_toggles: Mapped[int] = mapped_column(default=0)
    grab_s: Mapped[float | None]
    pour_s: Mapped[float | None]
    dispose_s: Mapped[float | None]
    outcome: Mapped[Outcome | None] = mapped_column(enum_column(Outcome, "outcome"))
    override_outcome: Mapped[Outcome | None] = mapped_column(
        enum_column(Outcome, "override_outcome"))
    override_by: Mapped[str | None] = mapped_column(String(100))
    override_at: Mapped[datetime | None]
    override_note: Mapped[str | None] = mapped_column(Text)

    condition_run: Mapped[ConditionRun] = relationship(back_populates="trials")

    @property
    def final_outcome(self) -> Outcome | None:
        """The experimenter's override when there is one, else the automatic outcome."""
        return self.override_outcome if self.override_outcome is not None else self.outcome


class Event(Base):
    """One entry of a participant's log (input connected, reset, page hidden, override...)."""

    __tablename__ = "events"
    __table_args__ = (Index(None, "participant_id", "time"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    participant_id: Mapped[int] = mapped_column(ForeignKey("participants.id"))
    trial_id: Mapped[int | None] = mapped_column(ForeignKey("trials.id"), index=True)
    time: Mapped[datetime] = mapped_column(default=utcnow)
    kind: Mapped[str] = mapped_column(String(64))
    payload: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)


class QuestionnaireResponse(Base):
    """The answers of one instrument (``nasa_tlx``, ``likert``) after one condition.

    Unique per participant, condition and instrument: a second submission is refused.
    """

    __tablename__ = "questionnaire_responses"
    __table_args__ = (
        UniqueConstraint("participant_id", "condition_id", "instrument",
                         name="uq_questionnaire_responses_once"),
        ForeignKeyConstraint(["participant_id", "condition_id"],
                             ["condition_runs.participant_id", "condition_runs.condition_id"],
                             name="fk_questionnaire_responses_condition_run"),
    )

    id: Mapped[int] = mapped_column(primary_key=True)
    participant_id: Mapped[int] = mapped_column(ForeignKey("participants.id"))
    condition_id: Mapped[str] = mapped_column(String(64))
    instrument: Mapped[str] = mapped_column(String(32))
    #: item id -> value, e.g. {"mental": 40, ...} (NASA-TLX 0-100) or {"intuitive": 6, ...} (1-7)
    answers: Mapped[dict[str, Any]] = mapped_column(JSON)
    submitted_at: Mapped[datetime] = mapped_column(default=utcnow)
