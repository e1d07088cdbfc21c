"""The replay of a trial against a real server: a completed trial's samples drive a viser
scene of their own (seen through the relay as a browser sees it), played, paused and
sought over the replay's socket; refusals say why; leaving closes the replay."""

from __future__ import annotations

import json
import time

import httpx
import mujoco
import numpy as np
import pytest
from websockets import Subprotocol
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from app import storage
from app.api.deps import ADMIN_COOKIE
from app.db import Database
from app.pilot.page_input import ws_base
from app.sim.replay import ReplayTrack
from app.sim.viewer.wire import SUBPROTOCOL, PoseTable, decode_frame
from app.sim.world import World
from tests.app.faults.conftest import Page, wait_for
from tests.app.server.test_study_e2e import enrol

pytestmark = pytest.mark.slow

SEEK_S = 2.5  # a time inside the 4 s training trial


def complete_first_trial(server, token: str, axes: list[float], then: list[float] | None = None) -> None:
    """Consent, then the first (4 s) trial driven to its end with the stick at ``axes``, and at
    ``then`` from about its middle on (if given)."""
    base = f"{server.url}/api/p/{token}"
    assert httpx.post(base + "/consent").status_code == 200
    page = Page(server.url, token, axes=axes)
    try:
        assert httpx.post(base + "/trials/c1.trial1/start", timeout=60).status_code == 200
        if then is not None:
            wait_for(lambda: (s := page.of("status")) and s[-1]["running"] and s[-1]["t_left"] < 2.0, 30,
                     "the trial's second half")
            page.axes = list(then)
        wait_for(lambda: httpx.get(base + "/state").json()["step"]["id"] != "c1.trial1", 60, "the trial to end")
    finally:
        page.close()


def stored(server, participant_id: int) -> tuple[list, dict[int, ReplayTrack]]:
    db = Database(server.database_url)
    try:
        with db.session() as s:
            trials = storage.list_trials(s, participant_id=participant_id)
            tracks = {t.id: ReplayTrack.from_rows(storage.iter_samples(s, trial_ids=[t.id])) for t in trials
                      if storage.count_samples(s, trial_id=t.id)}
            return [(t.id, t.status.value) for t in trials], tracks
    finally:
        db.dispose()


def control_socket(server, admin: httpx.Client, path: str):
    cookie = admin.cookies.get(ADMIN_COOKIE)
    return connect(ws_base(server.url) + path, additional_headers={"Cookie": f"{ADMIN_COOKIE}={cookie}"},
                   open_timeout=30)


def state_where(ws, predicate, timeout_s: float = 10.0) -> dict:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        m = json.loads(ws.recv(timeout=end - time.monotonic()))
        assert m["type"] != "error", m
        if predicate(m):
            return m
    raise AssertionError("no such replay state in time")


def view_poses(server, view: str, seconds: float) -> PoseTable:
    """The scene poses a viser client receives through the relay within ``seconds``."""
    table = PoseTable()
    with connect(ws_base(server.url) + view.rstrip("/"), subprotocols=[Subprotocol(SUBPROTOCOL)], max_size=None,
                 compression=None, open_timeout=30) as ws:
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            try:
                raw = ws.recv(timeout=left)
            except TimeoutError:
                break
            if isinstance(raw, bytes):
                table.add(decode_frame(raw), time.monotonic())
    return table


def hand_position(q: np.ndarray) -> np.ndarray:
    """Where the Panda's hand is for joints ``q`` (7,) [rad] (forward kinematics of the task's model)."""
    world = World()
    world.data.qpos[world.arm_qpos_adr] = q
    mujoco.mj_kinematics(world.model, world.data)
    return world.data.xpos[world.model.body("hand").id].copy()


def test_a_completed_trial_replays_from_its_samples(server):
    enrolled, token = enrol(server)
    complete_first_trial(server, token, axes=[0.9, -0.5])
    [(trial_id, status)], tracks = stored(server, enrolled["id"])
    assert status == "completed"
    track = tracks[trial_id]
    admin = server.admin()
    try:
        assert httpx.post(f"{server.url}/api/admin/trials/{trial_id}/replay").status_code == 401
        r = admin.post(f"/api/admin/trials/{trial_id}/replay")
        assert r.status_code == 201, r.text
        body = r.json()
        assert body["samples"] == len(track) and body["duration_s"] == pytest.approx(track.duration_s)
        assert body["timeline"]["stick_x"] == pytest.approx(track.stick[:, 0].tolist(), abs=1e-3)
        assert set(body["subtasks"]) == {"grab", "pour", "dispose"}

        ws = control_socket(server, admin, body["socket"])
        first = state_where(ws, lambda m: True)
        assert first["playing"] is False and first["t"] == 0.0 and first["i"] == 0
        ws.send(json.dumps({"type": "seek", "t": SEEK_S}))
        at = state_where(ws, lambda m: m["t"] == pytest.approx(SEEK_S))
        i = track.index_at(SEEK_S)
        assert at["i"] == i and at["q"] == pytest.approx(track.q[i].tolist(), abs=1e-9)
        # the view shows the arm where the stored joints put it at that time
        poses = view_poses(server, body["view"], 2.0)
        assert poses.pose("/world/hand")[0] == pytest.approx(hand_position(track.q[i]), abs=2e-4)
        assert poses.positions["/world/cup"] == pytest.approx(track.cup_pos[i], abs=2e-4)
        assert not np.allclose(track.q[i], track.q[0], atol=1e-3)  # the stick moved the arm

        ws.send(json.dumps({"type": "play"}))
        playing = state_where(ws, lambda m: m["playing"] and m["t"] > SEEK_S + 0.2)
        ws.send(json.dumps({"type": "pause"}))
        paused = state_where(ws, lambda m: not m["playing"])
        time.sleep(0.5)
        assert paused["t"] > playing["t"] and all(m["t"] == paused["t"] for m in received(ws))

        ws.send(json.dumps({"type": "speed", "speed": 3}))
        assert "not one of" in state_where_error(ws)
        ws.send("{not json")
        assert "JSON object" in state_where_error(ws)

        ws.close()  # the page left: the replay closes, its view with it
        wait_for(lambda: httpx.get(f"{server.url}{body['view']}").status_code == 404, 10, "the replay to close")
        assert admin.delete(f"/api/admin/replays/{body['key']}").status_code == 404
    finally:
        admin.close()


def received(ws, quiet_s: float = 0.3) -> list[dict]:
    """The messages the socket sends until it is quiet for ``quiet_s`` (it sends a state
    only when the state changed)."""
    out = []
    try:
        while True:
            out.append(json.loads(ws.recv(timeout=quiet_s)))
    except TimeoutError:
        return out


def state_where_error(ws, timeout_s: float = 10.0) -> str:
    """The message of the next error the socket sends."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        m = json.loads(ws.recv(timeout=end - time.monotonic()))
        if m["type"] == "error":
            return m["message"]
    raise AssertionError("no error in time")


def test_only_a_completed_trial_with_samples_replays(server):
    enrolled, token = enrol(server)
    admin = server.admin()
    base = f"{server.url}/api/p/{token}"
    try:
        assert admin.post("/api/admin/trials/999999/replay").status_code == 404
        assert httpx.post(base + "/consent").status_code == 200
        page = Page(server.url, token, axes=[0.0, 0.0])
        try:
            assert httpx.post(base + "/trials/c1.trial1/start", timeout=60).status_code == 200
            wait_for(lambda: httpx.get(base + "/state").json()["running"], 30, "the trial to run")
            assert admin.post(f"/api/admin/participants/{enrolled['id']}/trial/abort").status_code == 204
        finally:
            page.close()
        wait_for(lambda: stored(server, enrolled["id"])[0][0][1] == "aborted", 30, "the trial to be aborted")
        trial_id = stored(server, enrolled["id"])[0][0][0]
        r = admin.post(f"/api/admin/trials/{trial_id}/replay")
        assert r.status_code == 409 and r.json()["detail"] == (
            f"trial {trial_id} is aborted: only a completed trial can be replayed")
        with pytest.raises(ConnectionClosed) as closed:
            control_socket(server, admin, "/ws/admin/replays/nosuchkey").recv(timeout=10)
        assert closed.value.rcvd.code == 4404 and "no open replay" in closed.value.rcvd.reason
        with pytest.raises(ConnectionClosed) as closed:  # no login
            connect(ws_base(server.url) + "/ws/admin/replays/nosuchkey", open_timeout=30).recv(timeout=10)
        assert closed.value.rcvd.code == 4401
    finally:
        admin.close()
