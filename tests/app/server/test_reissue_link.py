"""A lost link is reissued: the experimenter gets a new link, the old one stops working at
once (its open socket is closed and is refused on reconnecting), the participant goes on
where they were with the new one, and an event records it."""

from __future__ import annotations

import httpx
import pytest
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import connect

from app import storage
from app.db import Database
from app.pilot.page_input import page_frame, ws_base
from tests.app.server.test_study_e2e import enrol

pytestmark = pytest.mark.slow


def test_a_reissued_link_replaces_the_old_one_at_once(server):
    enrolled, old = enrol(server)
    admin = server.admin()
    try:
        assert httpx.post(f"{server.url}/api/p/{old}/consent").status_code == 200
        socket = connect(ws_base(server.url) + f"/ws/session/{old}", open_timeout=60)
        socket.send(page_frame())
        socket.recv(timeout=60)  # the live session runs on the old link

        r = admin.post(f"/api/admin/participants/{enrolled['id']}/link")
        assert r.status_code == 200, r.text
        new = r.json()
        assert new["link"].endswith(f"/p/{new['token']}") and new["token"] != old and new["code"] == enrolled["code"]

        with pytest.raises(ConnectionClosed) as closed:  # the old link's socket is closed ...
            while True:
                socket.recv(timeout=10)
        assert closed.value.rcvd.code == 1012
        with pytest.raises(InvalidStatus) as refused:  # ... and refused from now on
            connect(ws_base(server.url) + f"/ws/session/{old}", open_timeout=30)
        assert refused.value.response.status_code == 403
        assert httpx.get(f"{server.url}/api/p/{old}/state").status_code == 404

        state = httpx.get(f"{server.url}/api/p/{new['token']}/state").json()
        assert state["step"]["id"] == "c1.trial1"  # where they were
        db = Database(server.database_url)
        with db.session() as s:
            [event] = storage.list_events(s, participant_id=enrolled["id"], kind="link_reissued")
        db.dispose()
        assert event.payload == {"by": "admin"}

        assert admin.post(f"/api/admin/participants/{enrolled['id']}/withdraw", json={}).status_code == 200
        r = admin.post(f"/api/admin/participants/{enrolled['id']}/link")
        assert r.status_code == 409 and "withdrawn" in r.json()["detail"]
    finally:
        admin.close()
