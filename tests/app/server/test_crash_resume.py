"""SIGKILL mid-trial: nothing completed is lost, and the link resumes at that trial as a new attempt."""

from __future__ import annotations

import json
import time

import pytest
from websockets.sync.client import connect

from app import storage
from app.db import Database
from app.pilot.page_input import page_frame
from app.pilot.participant import ScriptedParticipant
from tests.app.server.conftest import ServerProcess
from tests.app.server.test_study_e2e import enrol

pytestmark = pytest.mark.slow


def push_stick_then_kill(server, token: str, seconds: float) -> None:
    """Stick input for ``seconds``, then SIGKILL of the server with the socket still open."""
    ws = connect(server.url.replace("http", "ws") + f"/ws/session/{token}", open_timeout=30)
    ws.send(page_frame())  # a page that shows the view and has a pad: the trial's clock runs
    t0, seq = time.monotonic(), 0
    while time.monotonic() - t0 < seconds:
        ws.send(json.dumps({"type": "input", "seq": seq, "t": seq * 16.7, "axes": [0.7, 0.2],
                            "buttons": {"gripper": 0, "reset": 0, "mode": 0}}))
        seq += 1
        time.sleep(1 / 60)
    server.kill()
    ws.close_timeout = 0.1
    try:
        ws.close()
    except Exception:  # the server is gone
        pass


def test_sigkill_mid_trial_keeps_samples_and_resumes_as_a_new_attempt(empty_database_url, tmp_path):
    server = ServerProcess(empty_database_url, tmp_path).start()
    enrolled, token = enrol(server)
    p = ScriptedParticipant(server.url, token)
    p.state()
    p._call("POST", "/consent")
    step = p.state()["step"]
    assert step["kind"] == "trial"
    # a first trial done completely, then the second killed in the middle
    state = p.run_trial(step["id"])
    second = state["step"]["id"]
    p._call("POST", f"/trials/{second}/start")
    push_stick_then_kill(server, token, 2.5)
    p.close()

    db = Database(empty_database_url)
    with db.session() as s:
        trials = storage.list_trials(s, participant_id=enrolled["id"])
        done, killed = trials
        assert done.status.value == "completed" and killed.status.value == "running"
        kept = storage.count_samples(s, trial_id=killed.id)
        assert kept >= 60 * 1.4  # everything up to the last second before the kill
        assert storage.count_samples(s, trial_id=done.id) >= 0.9 * 60 * done.duration_s

    restarted = ServerProcess(empty_database_url, tmp_path).start()
    try:
        with db.session() as s:
            killed = storage.get_trial(s, trial_id=killed.id)
            assert killed.status.value == "interrupted"
            assert storage.count_samples(s, trial_id=killed.id) == kept
        p = ScriptedParticipant(restarted.url, token)
        state = p.state()
        assert state["step"]["id"] == second and not state["running"] and state["attempt"] == 1
        assert "interrupted" in state["next"]
        state = p.run_trial(second)
        assert state["step"]["id"] != second
        p.close()
        with db.session() as s:
            again = [t for t in storage.list_trials(s, participant_id=enrolled["id"]) if t.step_id == second]
            assert [(t.attempt, t.status.value) for t in again] == [(1, "interrupted"), (2, "completed")]
    finally:
        restarted.stop()
        db.dispose()
