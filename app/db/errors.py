"""Exceptions of the database layer, and the base of the storage layer's above it.

They live here, at the bottom, so :mod:`app.db` imports nothing above itself;
:mod:`app.storage.errors` re-exports them beside its own."""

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
