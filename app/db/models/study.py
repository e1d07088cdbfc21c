"""Studies, their participants, each participant's condition assignment and condition runs."""

from __future__ import annotations

from datetime import datetime
from typing import TYPE_CHECKING, Any

from sqlalchemy import (
    JSON,
    BigInteger,
    CheckConstraint,
    ForeignKey,
    Integer,
    String,
    Text,
    UniqueConstraint,
)
from sqlalchemy.orm import Mapped, mapped_column, relationship

from app.db.base import Base, utcnow
from app.db.enums import ParticipantStatus, enum_column

if TYPE_CHECKING:
    from app.db.models.trials import Trial


class Study(Base):
    """One study: its protocol, kept as the YAML text it was loaded from."""

    __tablename__ = "studies"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(200), unique=True)
    protocol_name: Mapped[str] = mapped_column(String(200))
    protocol_yaml: Mapped[str] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)

    participants: Mapped[list[Participant]] = relationship(
        back_populates="study", order_by="Participant.enrolment_index")


class Participant(Base):
    """A pseudonymous participant (code ``P001``); the access token is stored only as a hash."""

    __tablename__ = "participants"
    __table_args__ = (
        UniqueConstraint("study_id", "code"),
        UniqueConstraint("study_id", "enrolment_index"),
        CheckConstraint("enrolment_index >= 0", name="enrolment_index_non_negative"),
    )

    id: Mapped[int] = mapped_column(primary_key=True)
    study_id: Mapped[int] = mapped_column(ForeignKey("studies.id"), index=True)
    code: Mapped[str] = mapped_column(String(32))
    #: sha256 hex digest of the access token; the token itself is never stored
    token_hash: Mapped[str] = mapped_column(String(64), unique=True)
    #: 0 for the first participant enrolled in the study (code P001)
    enrolment_index: Mapped[int] = mapped_column(Integer)
    status: Mapped[ParticipantStatus] = mapped_column(
        enum_column(ParticipantStatus, "participant_status"), default=ParticipantStatus.enrolled)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    withdrawn_at: Mapped[datetime | None]

    study: Mapped[Study] = relationship(back_populates="participants")
    assignment: Mapped[Assignment | None] = relationship(back_populates="participant")
    condition_runs: Mapped[list[ConditionRun]] = relationship(
        back_populates="participant", order_by="ConditionRun.position")


class Assignment(Base):
    """The order of conditions a participant meets and how it was drawn."""

    __tablename__ = "assignments"

    id: Mapped[int] = mapped_column(primary_key=True)
    participant_id: Mapped[int] = mapped_column(ForeignKey("participants.id"), unique=True)
    #: condition ids in the order the participant meets them, e.g. ["ms", "noah", "scl", "ae_loss"]
    condition_order: Mapped[list[Any]] = mapped_column(JSON)
    #: how the order was drawn, e.g. "latin_square" or "random"
    method: Mapped[str] = mapped_column(String(32))
    latin_square_row: Mapped[int | None]
    seed: Mapped[int | None] = mapped_column(BigInteger)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)

    participant: Mapped[Participant] = relationship(back_populates="assignment")


class ConditionRun(Base):
    """One condition (mapping) as a participant meets it, at ``position`` 1..n."""

    __tablename__ = "condition_runs"
    __table_args__ = (
        UniqueConstraint("participant_id", "position"),
        UniqueConstraint("participant_id", "condition_id"),
        CheckConstraint("position >= 1", name="position_positive"),
    )

    id: Mapped[int] = mapped_column(primary_key=True)
    participant_id: Mapped[int] = mapped_column(ForeignKey("participants.id"), index=True)
    condition_id: Mapped[str] = mapped_column(String(64))
    position: Mapped[int]
    #: what the participant is shown (single-blind), e.g. "Mapping B"
    label: Mapped[str] = mapped_column(String(64))
    started_at: Mapped[datetime | None]
    finished_at: Mapped[datetime | None]

    participant: Mapped[Participant] = relationship(back_populates="condition_runs")
    trials: Mapped[list[Trial]] = relationship(
        back_populates="condition_run", order_by="Trial.id")
