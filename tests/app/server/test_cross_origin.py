"""Cross-site request forgery on a real server (issue 15, point 5): a page of another origin
(another port of the same host is the same site, so SameSite=Strict lets the cookie
through) cannot make the experimenter's browser change anything; the server's own pages,
an allowed public origin and scripts can."""

from __future__ import annotations

import httpx
import pytest
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import connect

from app.pilot.page_input import ws_base
from tests.app.server.conftest import ServerProcess

PUBLIC = "https://study.example.org"  # TELEOP_STUDY_ALLOWED_ORIGINS of the server below
EVIL = "http://127.0.0.1:9999"  # another port of the same host: the same site
FORM = {"Content-Type": "application/x-www-form-urlencoded"}


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cross-origin")
    s = ServerProcess(f"sqlite:///{tmp / 'study.db'}", tmp,
                      env={"TELEOP_STUDY_ALLOWED_ORIGINS": PUBLIC, "TELEOP_STUDY_LIVE_WORKERS": "false"})
    s.start()
    yield s
    s.stop()


@pytest.fixture
def admin(server):
    client = server.admin()  # logged in: the session cookie, as the experimenter's browser holds it
    yield client
    client.close()


def consented(server, admin) -> tuple[int, str]:
    study = admin.get("/api/admin/studies").json()[0]
    body = admin.post(f"/api/admin/studies/{study['id']}/participants", json={}).json()
    assert httpx.post(f"{server.url}/api/p/{body['token']}/consent").status_code == 200
    return body["id"], body["token"]


def refused(r: httpx.Response) -> bool:
    return r.status_code == 403 and "another origin" in r.json()["detail"]


def test_a_form_on_another_port_cannot_start_a_trial(server, admin):
    pid, token = consented(server, admin)
    state = f"{server.url}/api/p/{token}/state"
    # the form a page on port 9999 submits, as browsers send it (with and without Fetch metadata)
    for headers in ({"Origin": EVIL, "Sec-Fetch-Site": "same-site", **FORM},
                    {"Origin": EVIL, **FORM},
                    {"Origin": "null", **FORM},  # a sandboxed frame or a no-referrer page
                    {"Referer": EVIL + "/attack.html", **FORM}):  # an old browser without Origin
        r = admin.post(f"/api/admin/participants/{pid}/start-trial", headers=headers, content=b"")
        assert refused(r), (headers, r.status_code, r.text)
        assert "TELEOP_STUDY_ALLOWED_ORIGINS" in r.json()["detail"]
        assert httpx.get(state).json()["running"] is False  # nothing started
    # the dashboard's own page (fetch sends its origin), and a script with no browser headers
    r = admin.post(f"/api/admin/participants/{pid}/start-trial",
                   headers={"Origin": server.url, "Sec-Fetch-Site": "same-origin"})
    assert r.status_code == 200 and r.json()["running"], r.text
    assert httpx.get(state).json()["running"] is True
    assert admin.post(f"/api/admin/participants/{pid}/trial/abort").status_code == 204


def test_bodyless_admin_writes_are_checked_too(server, admin):
    pid, _ = consented(server, admin)
    for path in (f"/api/admin/participants/{pid}/trial/abort", f"/api/admin/participants/{pid}/trial/pause",
                 "/api/admin/demos/session", "/api/admin/demos/record/start", "/api/admin/logout"):
        assert refused(admin.post(path, headers={"Origin": EVIL})), path
    assert admin.get("/api/admin/me").status_code == 200  # the forged logout did not end the login
    # reads are not writes: a page elsewhere may not read them (no CORS), but they are not refused here
    assert admin.get("/api/admin/studies", headers={"Origin": EVIL}).status_code == 200


def test_allowed_origins_and_scripts_pass(server, admin):
    qr = {"text": "https://study.example.org/p/x"}
    for headers in ({"Origin": server.url}, {"Sec-Fetch-Site": "same-origin"},
                    {"Origin": PUBLIC, "Sec-Fetch-Site": "cross-site"},  # the public address behind a proxy
                    {"Referer": server.url + "/admin"}, {}):
        r = admin.post("/api/admin/qr", json=qr, headers=headers)
        assert r.status_code == 200, (headers, r.text)
    r = admin.post("/api/admin/qr", json=qr, headers={"Origin": "https://study.example.org.evil.net"})
    assert refused(r)


def test_the_recording_socket_refuses_another_origin(server, admin):
    key = admin.post("/api/admin/demos/session", headers={"Origin": server.url}).json()["key"]
    url = ws_base(server.url) + f"/ws/demo/{key}"
    cookie = {"Cookie": f"teleop_admin={admin.cookies['teleop_admin']}"}
    with pytest.raises(InvalidStatus) as denied:
        connect(url, additional_headers=cookie, origin=EVIL, open_timeout=30)
    assert denied.value.response.status_code == 403
    assert b"another origin" in denied.value.response.body
    with connect(url, additional_headers=cookie, origin=server.url, open_timeout=30) as ws:
        assert ws.recv(timeout=30)  # the dashboard's own page records as before


def test_the_replay_socket_refuses_another_origin(server, admin):
    url = ws_base(server.url) + "/ws/admin/replays/nosuchkey"
    cookie = {"Cookie": f"teleop_admin={admin.cookies['teleop_admin']}"}
    with pytest.raises(InvalidStatus) as denied:
        connect(url, additional_headers=cookie, origin=EVIL, open_timeout=30)
    assert denied.value.response.status_code == 403 and b"another origin" in denied.value.response.body
    with connect(url, additional_headers=cookie, origin=server.url, open_timeout=30) as ws:  # let through
        with pytest.raises(ConnectionClosed) as closed:
            ws.recv(timeout=30)
    assert closed.value.rcvd.code == 4404  # to say there is no such replay
