"""Malformed WebSocket traffic through the server: refused with a clear error, the loop keeps
running, and the robot does not move on invalid input."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from app.pilot.page_input import page_frame
from tests.app.server.test_access import app_client, enrol, login  # noqa: F401 (fixture)

pytestmark = pytest.mark.slow

VALID = {"type": "input", "seq": 0, "t": 0.0, "axes": [0.0, 0.0], "buttons": {"gripper": 0, "reset": 0, "mode": 0}}


def frame(**changes) -> str:
    return json.dumps({**VALID, **changes})


HOSTILE = {
    "not_json": "this is not json",
    "nan": frame(axes=["NaN", 0]).replace('"NaN"', "NaN"),
    "infinity": frame(axes=[0, "Inf"]).replace('"Inf"', "Infinity"),
    "wrong_type": frame(axes="up"),
    "bool_axis": frame(axes=[True, 0]),
    "missing": json.dumps({"type": "input", "seq": 1}),
    "unknown_type": json.dumps({"type": "teleport", "to": [0, 0, 0]}),
    "oversized": frame(pad="x" * 10_000),
    "array": "[1, 2, 3]",
    "huge_integer": frame(axes=[0, 0]).replace("[0, 0]", "[1" + "0" * 400 + ", 0]"),
    "huge_counter": frame().replace('"mode": 0', '"mode": 1' + "0" * 400),
}


def test_hostile_frames_are_refused_and_the_robot_stays_still(app_client):  # noqa: F811
    app, client = app_client
    login(client)
    participant = enrol(client)
    token = participant["token"]
    client.post(f"/api/p/{token}/consent")
    with client.websocket_connect(f"/ws/session/{token}") as ws:
        ws.send_text(page_frame())  # the page shows the view and has a pad: the clock runs
        state = client.post(f"/api/p/{token}/trials/c1.trial1/start").json()
        assert state["running"]
        runtime = app.state.ctx.live.existing(participant["id"])
        q0 = runtime.joint_positions().copy()
        errors = {}
        for name, raw in HOSTILE.items():
            ws.send_text(raw)
            for _ in range(30):  # status arrives ~10/s: the reply must come within 3 s
                msg = json.loads(ws.receive_text())
                if msg["type"] == "error":
                    errors[name] = msg
                    break
        assert set(errors) == set(HOSTILE), errors
        for name, msg in errors.items():
            assert msg["message"] and msg["code"], name
        time.sleep(0.3)
        np.testing.assert_allclose(runtime.joint_positions(), q0, atol=1e-3)
        # a flood: far more than the limit in a moment; excess dropped with one warning
        for i in range(600):
            ws.send_text(frame(seq=100 + i, axes=[0.0, 0.0]))
        # the loop still runs: input now moves the arm (a huge number is clamped to full
        # deflection), and status keeps coming
        for i in range(40):
            ws.send_text(frame(seq=10_000 + i, t=float(i), axes=[1e300, 0.0]))
            time.sleep(1 / 60)
        statuses = []
        while len(statuses) < 3:
            msg = json.loads(ws.receive_text())
            if msg["type"] == "status":
                statuses.append(msg)
        assert statuses[-1]["running"] or statuses[-1]["t_left"] is None
        assert np.linalg.norm(runtime.joint_positions() - q0) > 1e-3
        assert runtime.stats()["loop_errors"] == {}
