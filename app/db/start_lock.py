"""One server at a time through start-up work on a database: the migrations, and what a
server sets up once (the admin account, the first study, the repair of sessions).

Two ``serve`` processes started together on one database (a lab's load-balanced
pair, a container restarted beside a running one) would otherwise both create the
schema or the first study. PostgreSQL: a session-level advisory lock, released when
its connection closes, so a killed server never leaves it held. SQLite: an exclusive
``flock`` on a file beside the database (SQLite is one machine's file anyway).
"""

from __future__ import annotations

import fcntl
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from sqlalchemy import Engine, text
from sqlalchemy.exc import SQLAlchemyError

#: the advisory lock's key (any 64-bit number no other program on the server uses)
START_LOCK_KEY = 0x7E1E_0957_0D15_7A27


@contextmanager
def start_lock(engine: Engine) -> Iterator[None]:
    """Hold the database's start-up lock for the block (waits for another server's start)."""
    if engine.dialect.name == "postgresql":
        with engine.connect() as connection:
            connection.execute(text("SELECT pg_advisory_lock(:key)"), {"key": START_LOCK_KEY})
            connection.commit()  # the lock is the session's, not the transaction's
            try:
                yield
            finally:
                try:
                    connection.execute(text("SELECT pg_advisory_unlock(:key)"), {"key": START_LOCK_KEY})
                    connection.commit()
                except SQLAlchemyError:  # the connection is gone, and its session's lock with it
                    connection.invalidate()  # not back to the pool
        return
    database = engine.url.database
    if not database or database == ":memory:" or database.startswith("file:"):
        yield  # a database of this process alone
        return
    with open(Path(database).expanduser().resolve().with_name(Path(database).name + ".start-lock"), "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)
