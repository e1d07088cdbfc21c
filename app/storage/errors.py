"""Exceptions of the storage layer: one hierarchy, each with a message a person can act on.

Its base and the database layer's own errors come from :mod:`app.db.errors`."""

from __future__ import annotations

from app.db.errors import DatabaseURLError, MigrationError, StorageError, first_line

__all__ = ["ConflictError", "DatabaseURLError", "DuplicateSubmissionError", "InvalidTokenError",
           "InvalidValueError", "MigrationError", "NotFoundError", "ParticipantWithdrawnError",
           "SamplesNotWrittenError", "StorageError", "TrialStateError", "first_line"]


class InvalidValueError(StorageError, ValueError):
    """An argument the storage layer refuses (empty name, negative count, payload not JSON)."""


class NotFoundError(StorageError, LookupError):
    """No row has the identifier asked for."""


class InvalidTokenError(NotFoundError):
    """An access or login token that matches nobody (or has expired)."""


class ConflictError(StorageError):
    """A write that contradicts rows already stored (a duplicate name, a taken code)."""


class DuplicateSubmissionError(ConflictError):
    """A questionnaire already submitted for this participant, condition and instrument."""


class ParticipantWithdrawnError(ConflictError):
    """The participant has withdrawn: their record accepts no new trials or answers."""


class TrialStateError(ConflictError):
    """A trial operation not allowed in the trial's current status (finishing it twice)."""


class SamplesNotWrittenError(StorageError, RuntimeError):
    """A :class:`~app.storage.samples.SampleWriter` closed with samples still unwritten."""
