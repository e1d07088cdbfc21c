"""Studies: created with the protocol they run, looked up by id or name."""

from __future__ import annotations

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.db.models import Study
from app.storage._common import committing, get_or_raise, require_text
from app.storage.errors import InvalidValueError, NotFoundError


def create_study(session: Session, *, name: str, protocol_name: str, protocol_yaml: str) -> Study:
    """A new study running the protocol ``protocol_name``, whose YAML text is kept as loaded.

    Raises :class:`ConflictError` when a study of that name exists.
    """
    name = require_text(name, "study name", 200)
    protocol_name = require_text(protocol_name, "protocol name", 200)
    if not isinstance(protocol_yaml, str) or not protocol_yaml.strip():
        raise InvalidValueError("protocol_yaml must be the protocol file's text, got nothing")
    study = Study(name=name, protocol_name=protocol_name, protocol_yaml=protocol_yaml)
    with committing(session, conflict=f"a study named {name!r} exists already"):
        session.add(study)
    return study


def get_study(session: Session, *, study_id: int) -> Study:
    """The study with this id; :class:`NotFoundError` if there is none."""
    return get_or_raise(session, Study, study_id, "study")


def study_by_name(session: Session, *, name: str) -> Study:
    """The study called ``name``; :class:`NotFoundError` if there is none."""
    study = session.scalars(select(Study).where(Study.name == name)).one_or_none()
    if study is None:
        raise NotFoundError(f"no study named {name!r}")
    return study


def list_studies(session: Session) -> list[Study]:
    """Every study, oldest first."""
    return list(session.scalars(select(Study).order_by(Study.id)))
