"""Live sessions end: a session whose page has gone is closed and its worker process ends
(outside a trial after the idle time; with a trial running, which its clock holds, after a
longer one), and the experimenter can close any live session, the recording one included.

Before, every participant who connected and closed their page kept a worker (about 630 MB)
until a restart, and the 17th got "16 live sessions are running".
"""

from __future__ import annotations

import time
from pathlib import Path

import httpx
import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from app import storage
from app.db import Database
from app.pilot.page_input import page_frame, ws_base
from app.pilot.server import LocalServer
from tests.app.faults.conftest import Page, protocol_file, wait_for
from tests.app.server.conftest import ADMIN_PASSWORD
from tests.app.server.test_study_e2e import enrol

pytestmark = pytest.mark.slow

IDLE_S, AWAY_S = 2.0, 8.0
TRIAL_S = 60.0


def worker_processes(server_pid: int) -> list[int]:
    """The live-session worker processes the server has spawned (not its resource tracker)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            ppid = int(stat.read_text().rsplit(")", 1)[1].split()[1])
            cmdline = (stat.parent / "cmdline").read_bytes()
        except (OSError, ValueError, IndexError):
            continue  # it ended meanwhile
        if ppid == server_pid and b"spawn_main" in cmdline and b"resource_tracker" not in cmdline:
            found.append(int(stat.parent.name))
    return found


def live_sessions(url: str) -> int:
    return httpx.get(url + "/api/health", timeout=10).json()["live_sessions"]


@pytest.fixture
def server(tmp_path):
    s = LocalServer(f"sqlite:///{tmp_path / 'study.db'}", tmp_path, admin_password=ADMIN_PASSWORD,
                    protocol=str(protocol_file(tmp_path, TRIAL_S, page_needs=("input",))),
                    env={"TELEOP_STUDY_LIVE_IDLE_CLOSE_S": str(IDLE_S),
                         "TELEOP_STUDY_LIVE_AWAY_CLOSE_S": str(AWAY_S)}).start()
    s.admin = lambda: _admin(s.url)
    yield s
    s.stop()


def _admin(url: str) -> httpx.Client:
    client = httpx.Client(base_url=url, timeout=30.0)
    client.post("/api/admin/login", json={"username": "admin", "password": ADMIN_PASSWORD}).raise_for_status()
    return client


def open_and_leave(server, token: str) -> None:
    """A page that connects, sees its session running, and is closed."""
    with connect(ws_base(server.url) + f"/ws/session/{token}", open_timeout=60) as ws:
        ws.send(page_frame())
        for _ in range(100):
            if '"status"' in ws.recv(timeout=60):
                return
    raise AssertionError("no status from the live session")


def test_twenty_abandoned_participants_leave_no_worker_and_the_next_one_runs_a_trial(server):
    for i in range(20):
        _, token = enrol(server)
        assert httpx.post(f"{server.url}/api/p/{token}/consent").status_code == 200
        open_and_leave(server, token)
        assert live_sessions(server.url) <= 4, f"participant {i + 1}: abandoned sessions pile up"
    wait_for(lambda: live_sessions(server.url) == 0 and not worker_processes(server.pid), IDLE_S + 30,
             "every abandoned session closed and its worker gone")

    _, token = enrol(server)
    base = f"{server.url}/api/p/{token}"
    assert httpx.post(base + "/consent").status_code == 200
    page = Page(server.url, token, axes=[0.4, 0.0])
    try:
        r = httpx.post(base + "/trials/c1.trial1/start", timeout=60)
        assert r.status_code == 200 and r.json()["running"], r.text
        assert len(worker_processes(server.pid)) == 1
        time.sleep(IDLE_S + 2.0)  # a page that is there keeps its session, however long
        assert httpx.get(base + "/state").json()["running"]
    finally:
        page.close()


def test_a_trial_whose_page_has_gone_is_held_then_closed_after_the_longer_time(server):
    enrolled, token = enrol(server)
    base = f"{server.url}/api/p/{token}"
    assert httpx.post(base + "/consent").status_code == 200
    page = Page(server.url, token, axes=[0.4, 0.0])
    assert httpx.post(base + "/trials/c1.trial1/start", timeout=60).json()["running"]
    wait_for(lambda: page.of("status") and page.of("status")[-1].get("clock") == "running", 20, "the clock")
    page.close()
    gone_at = time.monotonic()

    time.sleep(IDLE_S + 2.0)  # past the idle time: a running trial keeps its session, held
    status = httpx.get(base + "/state").json()
    assert status["running"] and live_sessions(server.url) == 1
    assert status["live"]["clock"] in ("paused", "page_away"), status["live"]

    wait_for(lambda: live_sessions(server.url) == 0, AWAY_S + 10, "the abandoned trial's session closed")
    assert time.monotonic() - gone_at >= AWAY_S - 0.5
    wait_for(lambda: not worker_processes(server.pid), 15, "its worker gone")
    state = httpx.get(base + "/state").json()
    assert (state["step"]["id"], state["running"], state["attempt"]) == ("c1.trial1", False, 1)  # offered again
    admin = server.admin()
    trials = admin.get(f"/api/admin/participants/{enrolled['id']}/trials").json()
    admin.close()
    assert [t["status"] for t in trials] == ["aborted"]
    db = Database(server.database_url)
    with db.session() as s:
        closed = wait_for(lambda: storage.list_events(s, participant_id=enrolled["id"], kind="session_closed"),
                          5, "the session_closed event")
        assert len(closed) == 1 and "gone for" in closed[0].payload["reason"], closed
        assert closed[0].payload["trial_id"] == trials[0]["id"]
    db.dispose()


def test_the_experimenter_closes_a_participants_session_and_the_recording_session(server):
    enrolled, token = enrol(server)
    assert httpx.post(f"{server.url}/api/p/{token}/consent").status_code == 200
    with connect(ws_base(server.url) + f"/ws/session/{token}", open_timeout=60) as ws:
        ws.recv(timeout=60)
        time.sleep(IDLE_S + 2.0)  # an open page keeps its session
        assert live_sessions(server.url) == 1
        admin = server.admin()
        assert admin.post(f"/api/admin/participants/{enrolled['id']}/live/close").status_code == 204
        assert live_sessions(server.url) == 0
        assert admin.post(f"/api/admin/participants/{enrolled['id']}/live/close").status_code == 404
        with pytest.raises(ConnectionClosed) as closed:  # the page is told, and would reconnect
            while True:
                ws.recv(timeout=10)
        assert closed.value.rcvd.code == 1012

    opened = admin.post("/api/admin/demos/session")
    assert opened.status_code == 200, opened.text
    assert live_sessions(server.url) == 1
    assert admin.post("/api/admin/demos/session/close").status_code == 204
    assert admin.get("/api/admin/demos").json()["session"] is None
    assert admin.post("/api/admin/demos/session/close").status_code == 404
    admin.close()
    wait_for(lambda: live_sessions(server.url) == 0 and not worker_processes(server.pid), 20,
             "both sessions closed, no worker left")
