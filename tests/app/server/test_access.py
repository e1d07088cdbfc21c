"""Access: every admin route needs a login; a participant's token reaches only their own session."""

from __future__ import annotations

import re

import pytest
from fastapi.testclient import TestClient

from app.config import load_settings
from app.main import create_app
from tests.app.server.conftest import ADMIN_PASSWORD


@pytest.fixture
def app_client(tmp_path):
    settings = load_settings(database_url=f"sqlite:///{tmp_path / 'study.db'}", admin_password=ADMIN_PASSWORD,
                             protocol="short")
    app = create_app(settings)
    with TestClient(app) as client:
        yield app, client


def login(client: TestClient) -> None:
    r = client.post("/api/admin/login", json={"username": "admin", "password": ADMIN_PASSWORD})
    assert r.status_code == 200, r.text


def enrol(client: TestClient) -> dict:
    study = client.get("/api/admin/studies").json()[0]
    r = client.post(f"/api/admin/studies/{study['id']}/participants", json={})
    assert r.status_code == 201
    return r.json()


def fill(path: str) -> str:
    return re.sub(r"\{[^}]+\}", "1", path)


ADMIN_OPEN = {"/api/admin/login"}


def test_every_admin_route_refuses_anonymous_and_participant_tokens(app_client):
    app, client = app_client
    login(client)
    token = enrol(client)["token"]
    client.cookies.clear()
    # every route of the app, from its own OpenAPI schema
    routes = [(path, method) for path, ops in app.openapi()["paths"].items() for method in ops
              if path.startswith("/api/admin") and path not in ADMIN_OPEN]
    assert len(routes) >= 12
    for path, method in routes:
        for headers in ({}, {"Authorization": f"Bearer {token}"}, {"Cookie": f"teleop_admin={token}"}):
            r = client.request(method.upper(), fill(path), headers=headers, json={})
            assert r.status_code == 401, (method, path, headers, r.status_code, r.text)


def test_a_participant_token_reaches_only_its_own_session(app_client):
    _, client = app_client
    login(client)
    a, b = enrol(client), enrol(client)
    client.cookies.clear()
    assert client.post(f"/api/p/{a['token']}/consent").status_code == 200
    state_a = client.get(f"/api/p/{a['token']}/state").json()
    state_b = client.get(f"/api/p/{b['token']}/state").json()
    assert state_a["step"]["kind"] == "trial" and state_b["step"]["kind"] == "consent"
    wrong = a["token"][:-4] + ("AAAA" if not a["token"].endswith("AAAA") else "BBBB")
    r = client.get(f"/api/p/{wrong}/state")
    assert r.status_code == 404 and "not valid" in r.json()["detail"]


def test_login_is_rate_limited(app_client):
    _, client = app_client
    for _ in range(5):
        assert client.post("/api/admin/login", json={"username": "admin", "password": "nope-nope"}).status_code == 401
    r = client.post("/api/admin/login", json={"username": "admin", "password": ADMIN_PASSWORD})
    assert r.status_code == 429 and "too many failed logins" in r.json()["detail"]


def test_tokens_are_long_random_and_stored_hashed(app_client, tmp_path):
    import sqlite3

    _, client = app_client
    login(client)
    tokens = {enrol(client)["token"] for _ in range(5)}
    assert len(tokens) == 5 and all(len(t) >= 40 for t in tokens)
    stored = sqlite3.connect(tmp_path / "study.db").execute("SELECT token_hash FROM participants").fetchall()
    assert all(t not in str(stored) for t in tokens)


def test_protocol_transitions_are_checked_over_http(app_client):
    _, client = app_client
    login(client)
    token = enrol(client)["token"]
    r = client.post(f"/api/p/{token}/trials/c1.trial1/start")
    assert r.status_code == 409 and "consent" in r.json()["detail"]
    first = client.post(f"/api/p/{token}/consent")
    assert first.status_code == 200
    r = client.post(f"/api/p/{token}/consent")
    assert r.status_code == 200 and r.json() == first.json()  # a retried step changes nothing
    r = client.post(f"/api/p/{token}/questionnaires/c1.nasa_tlx", json={"answers": {}})
    assert r.status_code == 409  # no skipping the trials


def test_a_malformed_link_is_a_plain_404(app_client):
    _, client = app_client
    for token in ("short", "x" * 300, "%20" * 30):
        r = client.get(f"/api/p/{token}/state")
        assert r.status_code == 404 and r.json()["detail"] == "this study link is not valid"
