"""Helpers shared by the storage modules: fetching by id, committing, argument checks."""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import datetime
from enum import StrEnum
from typing import Any, TypeVar

from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.db.base import utcnow
from app.storage.errors import ConflictError, InvalidValueError, NotFoundError, first_line

M = TypeVar("M")


def get_or_raise(session: Session, model: type[M], row_id: int, what: str) -> M:
    """The row of ``model`` with primary key ``row_id``, or :class:`NotFoundError`."""
    row = session.get(model, row_id)
    if row is None:
        raise NotFoundError(f"no {what} with id {row_id}")
    return row


#: ``session.info`` key: how many :func:`transaction` blocks the session is in
_TRANSACTION_DEPTH = "teleop_study.transaction_depth"


@contextmanager
def transaction(session: Session) -> Iterator[None]:
    """Make every storage write inside the block one transaction: all of it or none.

    The storage functions called inside only stage (flush) their writes; the
    outermost block commits once at its end and rolls everything back on any
    error. This is how one protocol step (its data rows and the session event its
    state is replayed from) is stored atomically. Blocks nest: an inner one joins
    the outer transaction.
    """
    depth = session.info.get(_TRANSACTION_DEPTH, 0)
    session.info[_TRANSACTION_DEPTH] = depth + 1
    try:
        yield
        if depth == 0:
            session.commit()
    except BaseException:
        if depth == 0:
            session.rollback()
        raise
    finally:
        session.info[_TRANSACTION_DEPTH] = depth


def in_transaction(session: Session) -> bool:
    """Whether a :func:`transaction` block holds the session (writes stage, not commit)."""
    return session.info.get(_TRANSACTION_DEPTH, 0) > 0


@contextmanager
def committing(session: Session, conflict: str | None = None) -> Iterator[None]:
    """Commit what the block adds; roll back on any error. Inside a :func:`transaction`,
    only flush (constraints are checked now) and leave commit and rollback to it.

    An :class:`IntegrityError` (a unique or foreign-key constraint) becomes a
    :class:`ConflictError` with the message ``conflict`` when one is given.
    """
    staged = in_transaction(session)
    try:
        yield
        if staged:
            session.flush()
        else:
            session.commit()
    except IntegrityError as exc:
        if not staged:
            session.rollback()
        if conflict is None:
            raise
        raise ConflictError(f"{conflict} ({first_line(exc.orig or exc)})") from exc
    except BaseException:
        if not staged:
            session.rollback()
        raise


def require_text(value: str, what: str, max_length: int) -> str:
    """``value`` stripped; refused when empty, not a string or longer than ``max_length``."""
    if not isinstance(value, str) or not value.strip():
        raise InvalidValueError(f"{what} must be a non-empty string, got {value!r}")
    value = value.strip()
    if len(value) > max_length:
        raise InvalidValueError(f"{what} is {len(value)} characters long; at most {max_length}")
    return value


def require_count(value: int, what: str) -> int:
    """A non-negative integer."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise InvalidValueError(f"{what} must be a non-negative integer, got {value!r}")
    return value


def optional_seconds(value: float | None, what: str) -> float | None:
    """None, or a finite non-negative number of seconds."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) \
            or value < 0:
        raise InvalidValueError(f"{what} must be a finite number of seconds >= 0 or None, "
                                f"got {value!r}")
    return float(value)


def require_json(value: Any, what: str) -> Any:
    """``value`` if it survives a JSON round trip unchanged in kind (no NaN, no objects)."""
    try:
        json.dumps(value, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(f"{what} must be JSON (numbers, strings, lists, objects): {exc}") \
            from exc
    return value


def aware(at: datetime | None, what: str = "time") -> datetime:
    """``at`` (timezone-aware) or now, in UTC."""
    if at is None:
        return utcnow()
    if at.tzinfo is None or at.utcoffset() is None:
        raise InvalidValueError(f"{what} {at!r} is naive; pass a timezone-aware datetime")
    return at


E = TypeVar("E", bound=StrEnum)


def require_enum(enum: type[E], value: E | str, what: str) -> E:
    """``value`` as a member of ``enum``; the error lists the allowed values."""
    try:
        return enum(value)
    except ValueError:
        raise InvalidValueError(
            f"{what} {value!r} is not one of {[m.value for m in enum]}") from None
