"""The closed vocabularies stored in the database (their values appear in the exports)."""

from __future__ import annotations

from enum import StrEnum
from typing import Any

from sqlalchemy import Enum


class ParticipantStatus(StrEnum):
    """Where a participant is in the study."""

    enrolled = "enrolled"
    active = "active"
    completed = "completed"
    withdrawn = "withdrawn"


class TrialKind(StrEnum):
    """A training trial (2 min in the paper) or a test trial (3 min)."""

    training = "training"
    test = "test"


class TrialStatus(StrEnum):
    """``running`` until finished; ``interrupted`` when the server stopped during it."""

    running = "running"
    completed = "completed"
    interrupted = "interrupted"
    aborted = "aborted"


class Outcome(StrEnum):
    """The outcome of a trial: full success, all but the pour, partial, none."""

    full = "full"
    no_pour = "no_pour"
    partial = "partial"
    none = "none"


def enum_column(enum: type[StrEnum], name: str) -> Enum:
    """A portable enum column: VARCHAR plus a CHECK constraint, storing the values."""
    return Enum(enum, name=name, native_enum=False, create_constraint=True,
                validate_strings=True, length=max(len(m.value) for m in enum),
                values_callable=_values)


def _values(enum: Any) -> list[str]:
    return [member.value for member in enum]
