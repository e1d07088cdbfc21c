"""Hardware mode end to end: a real server drives franky-sim as its Franka through a whole
condition over HTTP and WebSocket, the experimenter marks the subtasks, and everything is
stored as in simulation (without a cup)."""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from app import storage
from app.db import Database
from app.pilot.participant import ScriptedParticipant
from tests.app.server.conftest import ServerProcess

pytestmark = [pytest.mark.slow, pytest.mark.timeout(600)]


def hardware_server(tmp_path: Path, host: str) -> ServerProcess:
    return ServerProcess(f"sqlite:///{tmp_path / 'study.db'}", tmp_path, env={
        "TELEOP_STUDY_ROBOT": "franka", "TELEOP_STUDY_ROBOT_HOST": host,
        "TELEOP_STUDY_ROBOT_REALTIME": "false"})  # franky-sim: any kernel


def enrol_and_consent(server: ServerProcess, admin) -> tuple[int, str, ScriptedParticipant, str]:
    """A new participant through consent: (id, link token, their scripted page, first trial step)."""
    study = admin.get("/api/admin/studies").json()[0]
    enrolled = admin.post(f"/api/admin/studies/{study['id']}/participants", json={}).json()
    page = ScriptedParticipant(server.url, enrolled["token"])
    step = page._call("POST", "/consent")["step"]["id"]
    return enrolled["id"], enrolled["token"], page, step


def live_session(admin, pid: int) -> dict | None:
    """The participant's row of the dashboard's live sessions, or None."""
    return next((s for s in admin.get("/api/admin/live").json()["sessions"] if s["participant_id"] == pid), None)


def session_of(admin, pid: int) -> dict:
    """The participant's live session row, which must be there."""
    live = live_session(admin, pid)
    assert live is not None, f"participant {pid} has no live session"
    return live


def once_the_clock_runs(admin, pid: int, act: Callable[[], None]) -> threading.Thread:
    """A started thread that does ``act()`` once the participant's trial clock runs."""
    def watch() -> None:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            live = live_session(admin, pid)
            if live and live["clock"] == "running":
                act()
                return
            time.sleep(0.1)

    thread = threading.Thread(target=watch)
    thread.start()
    return thread


def mark_when_running(server: ServerProcess, pid: int, done: threading.Event, marked: list[str]) -> None:
    """The experimenter: once the test trial's clock runs (the first condition's second
    trial step), marks grab, pour and dispose."""
    admin = server.admin()
    try:
        while not done.is_set():
            live = admin.get("/api/admin/live").json()["sessions"]
            mine = [s for s in live if s["participant_id"] == pid]
            if mine and mine[0]["running"] and mine[0]["clock"] == "running" and mine[0]["step"] == "c1.trial2":
                for subtask in ("grab", "pour", "dispose"):
                    r = admin.post(f"/api/admin/participants/{pid}/trial/mark/{subtask}")
                    assert r.status_code == 204, r.text
                    marked.append(subtask)
                    time.sleep(0.5)
                return
            time.sleep(0.1)
    finally:
        admin.close()


def test_a_whole_condition_on_the_robot_through_http_and_websocket(franky_sim, tmp_path):
    server = hardware_server(tmp_path, franky_sim.host).start()
    try:
        admin = server.admin()
        study = admin.get("/api/admin/studies").json()[0]
        enrolled = admin.post(f"/api/admin/studies/{study['id']}/participants", json={}).json()
        assert enrolled["condition_order"][0] == "ms"  # mode switching first
        p = ScriptedParticipant(server.url, enrolled["token"])
        state = p._call("POST", "/consent")
        done, marked = threading.Event(), []
        experimenter = threading.Thread(target=mark_when_running, args=(server, enrolled["id"], done, marked))
        experimenter.start()
        try:
            while state["step"]["kind"] == "trial":  # the first condition's training and test trials
                state = p.run_trial(state["step"]["id"])
        finally:
            done.set()
            experimenter.join(30)
        assert state["step"]["kind"] == "questionnaire"
        assert marked == ["grab", "pour", "dispose"]
        statuses = [m for m in p.received if isinstance(m, dict) and m.get("type") == "status"]
        # the clock waited while the arm went to its start pose (the participant holding the button)
        assert any(s["clock"] == "waiting" and "arm" in s["waiting_for"] for s in statuses)
        assert all(s["arm"]["needs_enable"] for s in statuses if s.get("arm"))
        p.close()
        admin.close()
    finally:
        server.stop()

    db = Database(server.database_url)
    try:
        with db.session() as s:
            trials = storage.list_trials(s, participant_id=enrolled["id"])
            assert [(t.kind.value, t.status.value) for t in trials] == [("training", "completed"),
                                                                       ("test", "completed")]
            training, test = trials
            assert test.outcome.value == "full"  # from the experimenter's marks
            assert all(getattr(test, f"{k}_s") is not None for k in ("grab", "pour", "dispose"))
            for t in trials:
                rows = list(storage.iter_samples(s, trial_ids=[t.id]))
                assert 0.8 * 60 * t.duration_s <= len(rows) <= 60 * t.duration_s + 5, len(rows)
                assert all(r["cup_x"] is None and r["cup_qw"] is None for r in rows)  # no cup on a robot
                first, last = rows[0], rows[-1]
                moved = sum((last[f"ee_{a}"] - first[f"ee_{a}"]) ** 2 for a in "xyz") ** 0.5
                assert moved > 0.01, (t.step_id, moved)  # the stick moved the real arm
            events = storage.list_events(s, participant_id=enrolled["id"])
            marks = [e.payload for e in events if e.kind == "subtask"]
            assert [m["name"] for m in marks] == ["grab", "pour", "dispose"]
            assert all(m["by"] == "experimenter" for m in marks)
            assert not [e for e in events if e.kind == "robot_fault"]
    finally:
        db.dispose()


def test_a_reflex_ends_the_trial_the_dashboard_shows_it_and_the_experimenter_recovers(reflex_franky_sim, tmp_path):
    server = hardware_server(tmp_path, reflex_franky_sim.host).start()
    admin = server.admin()
    try:
        pid, token, p, step = enrol_and_consent(server, admin)
        robot = once_the_clock_runs(admin, pid, reflex_franky_sim.reflex)
        state = p.run_trial(step)
        robot.join(10)
        assert state["step"]["id"] == step and not state["running"]  # the same trial, offered again
        fault = session_of(admin, pid)["arm"]["fault"]
        assert fault and "cartesian_reflex" in fault  # the robot's message, on the dashboard
        ended = [m for m in p.received if isinstance(m, dict) and m.get("type") == "status" and m.get("last_end")]
        assert ended[-1]["last_end"]["robot_stopped"]
        r = p.http.post(f"/api/p/{token}/trials/{step}/start")
        assert r.status_code == 409 and "must recover it first" in r.text  # not before the experimenter's recovery
        assert admin.post(f"/api/admin/participants/{pid}/robot/recover").status_code == 204
        assert session_of(admin, pid)["arm"]["fault"] is None
        r = admin.post(f"/api/admin/participants/{pid}/robot/recover")
        assert r.status_code == 409 and "no error" in r.text
        state = p.run_trial(step)  # the repeated trial runs to its end
        assert state["step"]["id"] != step
        p.close()
    finally:
        admin.close()
        server.stop()
    db = Database(server.database_url)
    try:
        with db.session() as s:
            trials = storage.list_trials(s, participant_id=pid)
            assert [(t.attempt, t.status.value) for t in trials] == [(1, "aborted"), (2, "completed")]
            kinds = [e.kind for e in storage.list_events(s, participant_id=pid)]
            assert kinds.count("robot_fault") == 1 and kinds.count("robot_recovered") == 1
    finally:
        db.dispose()


def test_a_robot_lost_mid_trial_stops_it_and_the_dashboard_says_so(franky_sim, tmp_path):
    server = hardware_server(tmp_path, franky_sim.host).start()
    admin = server.admin()
    try:
        pid, _token, p, step = enrol_and_consent(server, admin)
        robot = once_the_clock_runs(admin, pid, franky_sim.kill)  # the cable pulled, the controller gone
        state = p.run_trial(step)
        robot.join(10)
        assert state["step"]["id"] == step and not state["running"]  # ended, offered again
        live = session_of(admin, pid)
        assert live["arm"]["fault"], live["arm"]  # the dashboard says why the robot stopped
        r = admin.post(f"/api/admin/participants/{pid}/robot/recover")
        assert r.status_code == 409 and "did not recover" in r.text  # a robot that is gone stays stopped
        p.close()
    finally:
        admin.close()
        server.stop()
    db = Database(server.database_url)
    try:
        with db.session() as s:
            faults = storage.list_events(s, participant_id=pid, kind="robot_fault")
            assert len(faults) == 1 and faults[0].payload["message"]
            assert [t.status.value for t in storage.list_trials(s, participant_id=pid)] == ["aborted"]
    finally:
        db.dispose()


def test_hardware_mode_without_a_robot_says_so_at_start(tmp_path):
    server = hardware_server(tmp_path, "127.0.0.97")
    with pytest.raises(RuntimeError) as caught:
        server.start()
    assert "no Franka answers at '127.0.0.97'" in str(caught.value)


def test_demonstrations_are_recorded_on_the_robot_into_the_same_file(franky_sim, tmp_path):
    from fastapi.testclient import TestClient

    from app.config import load_settings
    from app.main import create_app
    from app.services.demos import MAX_RECORDING_S
    from app.sim.demo_file import read_demo_file
    from tests.app.server.test_access import ADMIN_PASSWORD, login
    from tests.app.server.test_demos import REPO_MAPS

    settings = load_settings(database_url=f"sqlite:///{tmp_path / 'study.db'}", admin_password=ADMIN_PASSWORD,
                             protocol="short", data_dir=tmp_path / "data", map_root=REPO_MAPS.parent,
                             robot="franka", robot_host=franky_sim.host, robot_realtime=False, live_workers=False)
    with TestClient(create_app(settings)) as client:
        login(client)
        session = client.post("/api/admin/demos/session").json()
        with client.websocket_connect(session["socket"]) as ws:
            assert client.post("/api/admin/demos/record/start").status_code == 200
            t0, seq, recorded_s = time.monotonic(), 0, 0.0
            while time.monotonic() - t0 < 60 and recorded_s < 1.5:  # after the reset to the start pose
                ws.send_text(json.dumps({"type": "input", "seq": seq, "t": seq * 16.7, "axes": [0.8, 0.0],
                                         "buttons": {"gripper": 0, "reset": 0, "mode": 0}, "enable": True}))
                seq += 1
                time.sleep(1 / 60)
                if seq % 30 == 0:
                    live = client.get("/api/admin/demos").json()["session"]["live"]
                    if live["clock"] == "running":
                        recorded_s = MAX_RECORDING_S - live["t_left"]
            stopped = client.post("/api/admin/demos/record/stop").json()
        assert stopped["recording"] is not None and stopped["recording"]["duration_s"] > 0.9
        assert stopped["live"]["arm"]["needs_enable"]
        assert client.post("/api/admin/demos/save", json={"name": "on-the-arm"}).status_code == 200
    trajs, _period = read_demo_file(tmp_path / "data" / "demos" / "on-the-arm.npz")
    assert len(trajs) == 1
    moved = abs(trajs[0].joint_positions[-1] - trajs[0].joint_positions[0]).max()
    assert moved > 0.02  # the experimenter's stick drove the real arm during the recording
