"""A database lock held for 8 s does not freeze the server: another participant's running
trial keeps its status at the normal rate, and ``/api/health`` answers at once, while a
participant reconnects (a handshake that reads the locked table) the whole time.

On PostgreSQL the lock is on the participants table (ACCESS EXCLUSIVE: even reads wait);
on SQLite an exclusive write transaction. Before, the WebSocket handshake read the
database on the event loop: one reconnecting participant froze every other for 7.6 s.
"""

from __future__ import annotations

import sqlite3
import threading
import time

import httpx
import pytest
from sqlalchemy import create_engine, text
from websockets.sync.client import connect

from app.db import Database
from app.pilot.page_input import ws_base
from tests.app.faults.conftest import Page, protocol_file, wait_for
from tests.app.server.conftest import ServerProcess
from tests.app.server.test_study_e2e import enrol

pytestmark = pytest.mark.slow

LOCK_S = 8.0
STATUS_HZ = 10.0  # app.api.live_socket.STATUS_PERIOD_S


def hold_lock(url: str, backend: str, locked: threading.Event) -> None:
    """Lock the participants' table for LOCK_S."""
    if backend == "sqlite":
        path = Database(url).url.database
        assert path is not None  # a file database
        c = sqlite3.connect(path, isolation_level=None, timeout=10)
        c.execute("BEGIN EXCLUSIVE")
        locked.set()
        time.sleep(LOCK_S)
        c.execute("COMMIT")
        c.close()
        return
    engine = create_engine(Database(url).url)
    with engine.connect() as connection:
        connection.execute(text("LOCK TABLE participants IN ACCESS EXCLUSIVE MODE"))
        locked.set()
        time.sleep(LOCK_S)
        connection.commit()
    engine.dispose()


def keep_reconnecting(url: str, token: str, until: threading.Event, attempts: list[float]) -> None:
    """A participant whose page reconnects again and again (each handshake reads the database)."""
    while not until.is_set():
        start = time.monotonic()
        try:
            with connect(ws_base(url) + f"/ws/session/{token}", open_timeout=30) as ws:
                ws.recv(timeout=30)
        except Exception:  # noqa: BLE001 - refused while the database is busy: try again
            pass
        attempts.append(time.monotonic() - start)


def test_a_held_lock_freezes_neither_a_running_trial_nor_the_health_route(empty_database_url, backend, tmp_path):
    server = ServerProcess(empty_database_url, tmp_path,
                           protocol=str(protocol_file(tmp_path, 60.0, page_needs=("input",)))).start()
    page = None
    try:
        _, token_a = enrol(server)
        _, token_b = enrol(server)
        for token in (token_a, token_b):
            assert httpx.post(f"{server.url}/api/p/{token}/consent").status_code == 200
        page = Page(server.url, token_a, axes=[0.3, 0.0])
        assert httpx.post(f"{server.url}/api/p/{token_a}/trials/c1.trial1/start", timeout=60).json()["running"]
        wait_for(lambda: len(page.of("status")) > 20, 20, "the trial's status")

        locked, done = threading.Event(), threading.Event()
        attempts: list[float] = []
        locker = threading.Thread(target=hold_lock, args=(empty_database_url, backend, locked))
        locker.start()
        assert locked.wait(20)
        locked_at = time.monotonic()
        reconnecting = threading.Thread(target=keep_reconnecting, args=(server.url, token_b, done, attempts))
        reconnecting.start()
        health_s = []
        with httpx.Client(timeout=10) as client:
            while time.monotonic() - locked_at < LOCK_S - 0.5:
                start = time.monotonic()
                assert client.get(server.url + "/api/health").status_code == 200
                health_s.append(time.monotonic() - start)
                time.sleep(0.1)
        window = (locked_at + 0.5, locked_at + LOCK_S - 0.5)
        arrivals = [t for t, m in list(page.messages) if m.get("type") == "status" and window[0] <= t <= window[1]]
        done.set()
        locker.join(30)
        reconnecting.join(60)

        span = window[1] - window[0]
        assert len(arrivals) >= 0.8 * STATUS_HZ * span, f"{len(arrivals)} status messages in {span:.1f} s"
        gaps = [b - a for a, b in zip(arrivals, arrivals[1:])]
        assert max(gaps) < 0.5, f"the running trial's status stalled for {max(gaps):.2f} s"
        assert max(health_s) < 0.5, f"/api/health took up to {max(health_s):.2f} s"
        assert attempts, "the reconnecting participant never finished a handshake"
    finally:
        if page is not None:
            page.close()
        server.stop()
