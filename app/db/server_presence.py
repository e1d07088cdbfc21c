"""Which servers on a database are alive: each holds a lock named by its id while it runs.

Several ``serve`` processes (or machines) may share one database. A trial records
the server that runs it (``trials.server_id``); when that server stops, its trials
cannot go on, and any server interrupts them (at start, and in its sweep), while
trials of servers still alive are left alone. A lock held by the process, not a
heartbeat, tells which is which, so a killed server is seen at once and a slow one
never taken for dead:

- PostgreSQL: a session-level advisory lock on a connection held open for the
  server's life. The database drops it when that connection ends (a killed process's
  socket is closed by its kernel). Another server asks with ``pg_try_advisory_lock``.
- SQLite (servers on one machine): an exclusive ``flock`` on a file named by the id
  in a folder beside the database, which the kernel drops when the process ends.
"""

from __future__ import annotations

import fcntl
import logging
import threading
import uuid
from pathlib import Path
from typing import IO

from sqlalchemy import Connection, Engine, text

log = logging.getLogger(__name__)

#: the first key of every server's advisory lock (the second is from its id)
LOCK_SPACE = 0x7E1E_0957


def _key(server_id: str) -> int:
    """A signed 32-bit number from the id (a uuid4's first 8 hex digits)."""
    return int(server_id[:8], 16) - 2**31


class ServerPresence:
    """This server's id, held as a lock from :meth:`hold` to :meth:`release`; and
    :meth:`alive`, whether the server of a given id still holds its lock."""

    def __init__(self, engine: Engine) -> None:
        self.engine = engine
        self.id = uuid.uuid4().hex
        self._postgres = engine.dialect.name == "postgresql"
        self._connection: Connection | None = None
        self._file: IO[str] | None = None
        self._guard = threading.Lock()
        database = engine.url.database
        self._folder: Path | None = None
        if not self._postgres and database and database != ":memory:" and not database.startswith("file:"):
            path = Path(database).expanduser().resolve()
            self._folder = path.with_name(path.name + ".servers")

    def hold(self) -> ServerPresence:
        """Take this server's lock (call once, at start)."""
        with self._guard:
            if self._postgres:
                self._lock_on_new_connection()
            elif self._folder is not None:
                self._folder.mkdir(parents=True, exist_ok=True)
                self._file = open(self._folder / f"{self.id}.lock", "w")  # noqa: SIM115 - held for the server's life
                fcntl.flock(self._file, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return self

    def _lock_on_new_connection(self) -> None:
        """Take the lock without waiting: a server holding it already has an id with the
        same first 32 bits (about one start in 4 billion per other server), and waiting
        would hang this start, or the sweep, for as long as that server runs."""
        connection = self.engine.connect()
        taken = connection.execute(text("SELECT pg_try_advisory_lock(:space, :key)"),
                                   {"space": LOCK_SPACE, "key": _key(self.id)}).scalar()
        connection.commit()  # a session lock: it outlives the transaction
        if not taken:
            connection.close()
            raise RuntimeError(f"another running server holds the presence lock of server id {self.id[:8]}... "
                               "(ids that share their first 8 hex digits); start this server again for a new id")
        self._connection = connection

    def keep(self) -> None:
        """Take the lock again if its connection was lost (the database restarted): until
        then other servers take this one for stopped. Called by the sweep."""
        if not self._postgres:
            return
        with self._guard:
            try:
                assert self._connection is not None
                self._connection.execute(text("SELECT 1"))
                self._connection.commit()
                return
            except Exception:  # noqa: BLE001 - any failure: the connection is gone
                log.warning("this server's presence lock was lost with its connection; taking it again")
            self._drop_connection()
            try:
                self._lock_on_new_connection()
            except RuntimeError as exc:  # taken meanwhile: this server's trials look stopped to the others
                log.error("%s", exc)

    def _drop_connection(self) -> None:
        """Close the lock's connection for good (invalidated: a pooled connection keeps its
        session locks)."""
        if self._connection is not None:
            try:
                self._connection.invalidate()
                self._connection.close()
            except Exception:  # noqa: BLE001 - closing is all that is left to do
                pass
            self._connection = None

    def alive(self, server_id: str | None) -> bool:
        """Whether the server ``server_id`` still runs (None, from before servers were
        recorded: no)."""
        if server_id is None:
            return False
        if server_id == self.id:
            return True
        if self._postgres:
            with self.engine.connect() as c:
                params = {"space": LOCK_SPACE, "key": _key(server_id)}
                free = c.execute(text("SELECT pg_try_advisory_lock(:space, :key)"), params).scalar()
                if free:
                    c.execute(text("SELECT pg_advisory_unlock(:space, :key)"), params)
                c.commit()
                return not free
        if self._folder is None:
            return False  # a database of this process alone
        path = self._folder / f"{server_id}.lock"
        try:
            with open(path, "a") as f:
                try:
                    fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    return True
                path.unlink(missing_ok=True)  # a stopped server's file
                return False
        except OSError:
            return False

    def release(self) -> None:
        """Let the lock go (at shutdown): this server's trials are then another's to interrupt."""
        with self._guard:
            self._drop_connection()
            if self._file is not None:
                assert self._folder is not None
                (self._folder / f"{self.id}.lock").unlink(missing_ok=True)
                self._file.close()
                self._file = None
