"""Hostile input to a real ``teleop-study serve`` (issue 15 point 7): integers past a double's
range on the WebSocket and in a questionnaire get a clear error, a participant who finishes
with the socket open has it closed with 4409 and no traceback in the server's log, and a
changed admin password ends the login sessions made with the old one."""

from __future__ import annotations

import json
import time
from pathlib import Path

import httpx
import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from app.pilot.server import LocalServer
from tests.app.server.conftest import ADMIN_PASSWORD, ServerProcess

pytestmark = pytest.mark.slow

HUGE = "1" + "0" * 400  # an integer JSON holds and a double does not
TINY = """\
name: tiny
conditions:
  - {id: ms, kind: mode_switching, label: Method A}
first: ms
trials:
  - {kind: training, duration_s: 0.5}
questionnaires: [likert]
clock: {wait_for_page: false, pause_when_page_away: false}
"""


def bearer(token: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"}


def wait_for(predicate, timeout_s: float = 20.0, what: str = "condition"):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"{what} did not hold within {timeout_s} s")


def next_of_type(ws, kind: str, tries: int = 50) -> dict:
    for _ in range(tries):  # status comes about ten times a second in between
        message = json.loads(ws.recv(timeout=5))
        if message["type"] == kind:
            return message
    raise AssertionError(f"no {kind} message")


@pytest.fixture
def tiny_server(tmp_path: Path):
    (tmp_path / "tiny.yaml").write_text(TINY)
    server = ServerProcess(f"sqlite:///{tmp_path / 'study.db'}", tmp_path, protocol=str(tmp_path / "tiny.yaml"))
    server.start()
    yield server
    server.stop()


def test_huge_integers_and_finishing_with_the_socket_open(tiny_server):
    server = tiny_server
    admin = server.admin()
    study = admin.get("/api/admin/studies").json()[0]
    token = admin.post(f"/api/admin/studies/{study['id']}/participants", json={}).json()["token"]
    p = httpx.Client(base_url=server.url, timeout=30)
    assert p.post(f"/api/p/{token}/consent").status_code == 200
    ws = connect(server.url.replace("http", "ws") + f"/ws/session/{token}")

    # integers past a double's range: an error reply each, and the socket stays open
    for raw in ('{"type": "ping", "t": %s}' % HUGE,
                '{"type": "input", "seq": 1, "t": 1, "axes": [%s, 0], '
                '"buttons": {"gripper": 0, "reset": 0, "mode": 0}}' % HUGE):
        ws.send(raw)
        error = next_of_type(ws, "error")
        assert error["code"] == "bad_json" and "too large" in error["message"]
    ws.send(json.dumps({"type": "ping", "t": 7}))
    assert next_of_type(ws, "pong")["t"] == 7

    # the trial, then the questionnaire: a huge answer is a 422 naming the item
    assert p.post(f"/api/p/{token}/trials/c1.trial1/start").json()["running"]
    wait_for(lambda: p.get(f"/api/p/{token}/state").json()["step"]["kind"] == "questionnaire",
             what="the trial's end")
    answers = '{"answers": {"intuitive": 4, "precise": 4, "smoothness": 4, "undo": 4, "control": %s}}' % HUGE
    r = p.post(f"/api/p/{token}/questionnaires/c1.likert", content=answers,
               headers={"Content-Type": "application/json"})
    assert r.status_code == 422, r.text
    assert r.json()["problems"] == [{"item": "control",
                                     "message": "an integer of 401 digits is out of range (1 to 7)"}]
    r = p.post(f"/api/p/{token}/questionnaires/c1.likert", json={"answers": dict.fromkeys(
        ["intuitive", "precise", "smoothness", "undo", "control"], 4)})
    assert r.status_code == 200 and r.json()["step"]["kind"] == "final", r.text

    # finishing with the socket open: the server closes it, saying why, and logs no traceback
    assert p.post(f"/api/p/{token}/finish").json()["status"] == "complete"
    deadline = time.monotonic() + 10
    with pytest.raises(ConnectionClosed):
        while time.monotonic() < deadline:  # status, until the server closes
            ws.recv(timeout=10)
    assert (ws.close_code, ws.close_reason) == (4409, "this session is over")
    time.sleep(0.5)
    log = server.log.read_text(errors="replace")
    assert "Traceback" not in log and "Exception in ASGI application" not in log, server.log_tail(60)
    p.close()
    admin.close()


def test_a_changed_admin_password_ends_the_login_sessions(tmp_path: Path):
    url = f"sqlite:///{tmp_path / 'study.db'}"
    old = LocalServer(url, tmp_path, admin_password=ADMIN_PASSWORD).start()
    try:
        login = httpx.post(old.url + "/api/admin/login", json={"username": "admin", "password": ADMIN_PASSWORD})
        token = login.headers["X-Session-Token"]
        assert httpx.get(old.url + "/api/admin/studies", headers=bearer(token)).status_code == 200
    finally:
        old.stop()
    new_password = ADMIN_PASSWORD + "-changed"
    new = LocalServer(url, tmp_path, admin_password=new_password).start()
    try:
        r = httpx.get(new.url + "/api/admin/studies", headers={"Authorization": f"Bearer {token}"})
        assert r.status_code == 401 and "ended" in r.json()["detail"]
        assert httpx.post(new.url + "/api/admin/login", json={"username": "admin", "password": ADMIN_PASSWORD}
                          ).status_code == 401
        again = httpx.post(new.url + "/api/admin/login", json={"username": "admin", "password": new_password})
        assert again.status_code == 200
        fresh = again.headers["X-Session-Token"]
        assert httpx.get(new.url + "/api/admin/studies", headers=bearer(fresh)).status_code == 200
    finally:
        new.stop()
    same = LocalServer(url, tmp_path, admin_password=new_password).start()  # the same password: kept
    try:
        assert httpx.get(same.url + "/api/admin/studies", headers=bearer(fresh)).status_code == 200
    finally:
        same.stop()
