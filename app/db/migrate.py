"""Alembic migrations, run from code: :func:`upgrade` brings a database to the current schema.

The migration scripts live in ``app/migrations`` (a folder without
``__init__.py``, shipped with the package); no ``alembic.ini`` is needed: the
configuration is built here. The ``alembic`` command line still works with
``alembic -c <an ini whose script_location is app/migrations>``.
"""

from __future__ import annotations

from pathlib import Path

from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy import URL
from sqlalchemy.exc import OperationalError

from app.db.engine import make_engine, normalise_url
from app.db.errors import MigrationError, first_line
from app.db.start_lock import start_lock

#: the folder of env.py and versions/
MIGRATIONS_DIR = Path(__file__).resolve().parent.parent / "migrations"


def alembic_config(url: str | URL) -> Config:
    """An Alembic configuration for ``url`` that needs no ini file.

    The URL travels in ``config.attributes`` (not the ini options, where ``%``
    in a password would be read as interpolation).
    """
    config = Config()
    config.set_main_option("script_location", str(MIGRATIONS_DIR))
    config.attributes["url"] = normalise_url(url)
    return config


def head_revision() -> str:
    """The newest revision of the migration scripts."""
    head = ScriptDirectory.from_config(alembic_config("sqlite://")).get_current_head()
    if head is None:
        raise MigrationError(f"no migration scripts found in {MIGRATIONS_DIR}")
    return head


def current_revision(url: str | URL) -> str | None:
    """The revision the database at ``url`` is at (None when it has no schema yet)."""
    engine = make_engine(url)
    try:
        with engine.connect() as connection:
            return MigrationContext.configure(connection).get_current_revision()
    finally:
        engine.dispose()


def upgrade(url: str | URL, revision: str = "head") -> None:
    """Apply every migration the database at ``url`` lacks (creating the schema when empty).

    Safe to call at every start. Raises :class:`MigrationError` when the
    database cannot be reached or a migration fails.
    """
    config = alembic_config(url)
    engine = make_engine(config.attributes["url"])
    try:
        with start_lock(engine), engine.begin() as connection:  # one server migrates at a time
            config.attributes["connection"] = connection
            command.upgrade(config, revision)
    except OperationalError as exc:
        raise MigrationError(
            f"cannot migrate {engine.url.render_as_string(hide_password=True)}: "
            f"{first_line(exc.orig or exc)}") from exc
    finally:
        engine.dispose()
