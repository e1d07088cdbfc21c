"""The :class:`Database`: one engine and its session factory, created by the app.

SQLite connections run in WAL mode (readers never wait for the writer) with
foreign keys enforced and a busy timeout; PostgreSQL is reached through
psycopg 3. Nothing here is a module-level connection: whoever needs the
database builds a :class:`Database` from a URL and disposes of it.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from sqlalchemy import URL, Engine, create_engine, event
from sqlalchemy.engine import make_url
from sqlalchemy.exc import ArgumentError
from sqlalchemy.orm import Session, sessionmaker

from app.db.errors import DatabaseURLError

#: drivers accepted as given, and the spellings rewritten to them
_POSTGRES_ALIASES = {"postgres", "postgresql", "postgresql+psycopg"}
_SQLITE_ALIASES = {"sqlite", "sqlite+pysqlite"}


def normalise_url(url: str | URL) -> URL:
    """The URL with its driver made explicit: ``postgresql://`` becomes ``postgresql+psycopg://``.

    Raises :class:`DatabaseURLError` for a malformed URL or a backend other than
    SQLite (``sqlite:///file.db``) and PostgreSQL (``postgresql://user@host/db``).
    """
    try:
        parsed = make_url(url) if isinstance(url, str) else url
    except ArgumentError as exc:
        raise DatabaseURLError(
            f"database URL {_redact(url)!r} is malformed; expected sqlite:///FILE or "
            "postgresql://USER:PASSWORD@HOST:PORT/DATABASE") from exc
    driver = parsed.drivername
    if driver in _POSTGRES_ALIASES:
        return parsed.set(drivername="postgresql+psycopg")
    if driver in _SQLITE_ALIASES:
        return parsed.set(drivername="sqlite")
    raise DatabaseURLError(
        f"database URL {_redact(parsed)!r} uses {driver!r}; teleop-study supports "
        "sqlite:///FILE and postgresql://... (driver psycopg)")


def _redact(url: str | URL) -> str:
    """The URL without its password, for error messages."""
    try:
        parsed = make_url(url) if isinstance(url, str) else url
    except ArgumentError:
        return "<unparseable URL>"
    return parsed.render_as_string(hide_password=True)


def make_engine(url: str | URL, *, busy_timeout_s: float = 5.0, statement_timeout_s: float | None = None,
                echo: bool = False) -> Engine:
    """An engine for ``url`` with the connection settings of this project.

    busy_timeout_s: how long an SQLite write waits for another writer's lock
    before it fails with "database is locked" [s]; PostgreSQL uses it as its
    connection timeout. statement_timeout_s: PostgreSQL cancels a statement
    (waiting for a lock included) that runs longer [s] (None: never), so that a
    lock held elsewhere makes a request fail with a 503 instead of hanging.
    """
    parsed = normalise_url(url)
    kwargs: dict[str, Any] = {"echo": echo, "pool_pre_ping": True}
    if parsed.get_backend_name() == "sqlite":
        _create_parent_folder(parsed)
        kwargs["connect_args"] = {"timeout": busy_timeout_s}
        engine = create_engine(parsed, **kwargs)
        _configure_sqlite(engine, busy_timeout_s)
        return engine
    # a server that vanished (no TCP reset) is noticed in seconds, not after minutes
    kwargs["connect_args"] = {"connect_timeout": max(1, round(busy_timeout_s)),
                              "keepalives": 1, "keepalives_idle": 10, "keepalives_interval": 5,
                              "keepalives_count": 3, "tcp_user_timeout": 30_000}
    if statement_timeout_s is not None:
        kwargs["connect_args"]["options"] = f"-c statement_timeout={max(1, round(statement_timeout_s * 1000))}"
    kwargs["pool_size"] = 10
    return create_engine(parsed, **kwargs)


def _create_parent_folder(url: URL) -> None:
    database = url.database
    if database and database != ":memory:" and not database.startswith("file:"):
        folder = Path(database).expanduser().resolve().parent
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise DatabaseURLError(
                f"cannot create the folder {folder} of SQLite database {database!r}: "
                f"{exc.strerror or exc}") from exc


def _configure_sqlite(engine: Engine, busy_timeout_s: float) -> None:
    """WAL journal, enforced foreign keys and a busy timeout on every new connection."""

    @event.listens_for(engine, "connect")
    def _on_connect(dbapi_connection: Any, _record: Any) -> None:
        cursor = dbapi_connection.cursor()
        try:
            cursor.execute("PRAGMA journal_mode=WAL")
            cursor.execute("PRAGMA foreign_keys=ON")
            cursor.execute(f"PRAGMA busy_timeout={int(busy_timeout_s * 1000)}")
            cursor.execute("PRAGMA synchronous=NORMAL")
        finally:
            cursor.close()


class Database:
    """An engine and its session factory; create one per process, then :meth:`dispose`.

    >>> db = Database("sqlite:///teleop-study.db")
    >>> with db.session() as session:
    ...     ...
    """

    def __init__(self, url: str | URL, *, busy_timeout_s: float = 5.0, statement_timeout_s: float | None = None,
                 echo: bool = False):
        self.url: URL = normalise_url(url)
        self.engine: Engine = make_engine(self.url, busy_timeout_s=busy_timeout_s,
                                          statement_timeout_s=statement_timeout_s, echo=echo)
        self.sessionmaker: sessionmaker[Session] = sessionmaker(
            self.engine, expire_on_commit=False)
        self._check_lock = threading.Lock()
        self._last_check: tuple[float, bool] | None = None  # (time.monotonic(), reachable)

    @property
    def backend(self) -> str:
        """``"sqlite"`` or ``"postgresql"``."""
        return self.url.get_backend_name()

    @contextmanager
    def session(self) -> Iterator[Session]:
        """A session, closed on exit (storage functions commit their own writes)."""
        with self.sessionmaker() as session:
            yield session

    def reachable(self, max_age_s: float = 0.0) -> bool:
        """Does the database answer a trivial query now? (Within the connection timeout.)

        max_age_s: an answer found at most this long ago [s] will do. The health route
        polled by every open dashboard uses it, so that they share one query a second,
        and while a check is under way (a database away can take its connection timeout)
        the others get the last answer instead of queueing more checks."""
        last = self._last_check
        if last is not None and time.monotonic() - last[0] <= max_age_s:
            return last[1]
        if not self._check_lock.acquire(blocking=last is None):
            return last[1]  # type: ignore[index]  # last is not None here
        try:
            try:
                with self.engine.connect() as connection:
                    connection.exec_driver_sql("SELECT 1")
                ok = True
            except Exception:  # noqa: BLE001 - any failure means "not now"
                ok = False
            self._last_check = (time.monotonic(), ok)
            return ok
        finally:
            self._check_lock.release()

    def dispose(self) -> None:
        """Close every pooled connection."""
        self.engine.dispose()

    def __enter__(self) -> Database:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.dispose()

    def __repr__(self) -> str:
        return f"Database({_redact(self.url)!r})"
