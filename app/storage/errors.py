"""Exceptions of the storage layer: one hierarchy, each with a message a person can act on."""

from __future__ import annotations


def first_line(exc: BaseException) -> str:
    """The first line of an exception's message (a driver's error can span many), or its type."""
    lines = str(exc).strip().splitlines()
    return lines[0] if lines else type(exc).__name__


class StorageError(Exception):
    """Base of every error raised by :mod:`app.storage` and :mod:`app.db`."""


class DatabaseURLError(StorageError, ValueError):
    """A database URL that is malformed or names a backend other than SQLite or PostgreSQL."""


class MigrationError(StorageError, RuntimeError):
    """The database schema cannot be brought to the version this code expects."""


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
