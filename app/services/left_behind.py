"""The sweep of a server sharing its database: trials whose server stopped are interrupted.

A participant whose server was killed mid-trial comes back through another server
(the load balancer sends their link there): that trial is interrupted within two
sweeps (``SWEEP_S`` apart) and offered again as the next attempt, as after a restart.
The sweep also takes this server's presence lock again if the database dropped it.

A server must be seen stopped by two sweeps in a row: a database restart drops every
server's lock at once, and each takes its own again at its next sweep, so one sweep
would have taken the live servers for stopped and interrupted their trials.
"""

from __future__ import annotations

import logging
import threading

from app.db import Database
from app.db.server_presence import ServerPresence
from app.services import repair
from app.services.flow import Flow

log = logging.getLogger(__name__)

SWEEP_S = 5.0  # between sweeps [s]


class LeftBehindSweep:
    """A thread that sweeps every ``every_s`` until :meth:`close`."""

    def __init__(self, db: Database, flow: Flow, presence: ServerPresence, every_s: float = SWEEP_S) -> None:
        self.db, self.flow, self.presence, self.every_s = db, flow, presence, every_s
        self._closing = threading.Event()
        self._thread = threading.Thread(target=self._run, name="left-behind-sweep", daemon=True)
        self._seen_stopped: set[str] = set()  # servers the last sweep found without their lock

    def start(self) -> LeftBehindSweep:
        self._thread.start()
        return self

    def sweep(self) -> list[int]:
        """One sweep: the ids of the trials it interrupted (those of servers that the last
        sweep also found stopped)."""
        self.presence.keep()
        stopped_now: set[str] = set()

        def alive(server_id: str | None) -> bool:
            if server_id is None or self.presence.alive(server_id):
                return server_id is not None
            stopped_now.add(server_id)
            return server_id not in self._seen_stopped

        with self.db.session() as s:
            ids = repair.interrupt_left_behind(s, self.flow, alive, reason="its server stopped")
        self._seen_stopped = stopped_now
        if ids:
            log.warning("interrupted trials %s: the server that ran them has stopped", ids)
        return ids

    def _run(self) -> None:
        while not self._closing.wait(self.every_s):
            try:
                self.sweep()
            except Exception:  # noqa: BLE001 - the database may be away; the next sweep tries again
                log.exception("the sweep for trials of stopped servers failed")

    def close(self) -> None:
        self._closing.set()
        if self._thread.is_alive():
            self._thread.join(timeout=10.0)
