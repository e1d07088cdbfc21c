"""The experimenter records demonstrations with mode switching, saves them, and trains a map."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.config import load_settings
from app.main import create_app
from app.sim.demo_file import read_demo_file
from models import load_map
from tests.app.server.test_access import ADMIN_PASSWORD, login

REPO_MAPS = Path(__file__).resolve().parents[3] / "maps"

pytestmark = pytest.mark.slow


@pytest.fixture
def lab(tmp_path):
    settings = load_settings(database_url=f"sqlite:///{tmp_path / 'study.db'}", admin_password=ADMIN_PASSWORD,
                             protocol="short", data_dir=tmp_path / "data", map_root=tmp_path / "lab")
    (tmp_path / "lab" / "maps").mkdir(parents=True)
    for name in ("noah", "ae_loss", "scl"):  # the study's maps, for the start-up check
        (tmp_path / "lab" / "maps" / name).symlink_to(REPO_MAPS / name)
    with TestClient(create_app(settings)) as client:
        login(client)
        yield client, tmp_path


def drive(ws, seconds: float, axes=(0.8, 0.0)) -> None:
    t0, seq = time.monotonic(), 0
    while time.monotonic() - t0 < seconds:
        ws.send_text(json.dumps({"type": "input", "seq": seq, "t": seq * 16.7, "axes": list(axes),
                                 "buttons": {"gripper": 0, "reset": 0, "mode": 0}}))
        seq += 1
        time.sleep(1 / 60)


def test_record_save_and_train(lab):
    client, tmp_path = lab
    session = client.post("/api/admin/demos/session").json()
    assert session["view"].startswith("/viser/demo")
    with client.websocket_connect(session["socket"]) as ws:
        for _ in range(2):
            assert client.post("/api/admin/demos/record/start").status_code == 200
            drive(ws, 1.5)
            stopped = client.post("/api/admin/demos/record/stop").json()
            rec = stopped["recording"]
            assert rec is not None and 1.2 <= rec["duration_s"] <= 2.5 and rec["samples"] >= 18
    assert stopped["pending"] == 2
    assert [r["samples"] for r in stopped["recordings"]][-1] == rec["samples"]  # each pending one, listed
    assert len(stopped["recordings"]) == 2 and set(stopped["recordings"][0]["events"]) == {"grab", "pour", "dispose"}
    r = client.post("/api/admin/demos/save", json={"name": "by-hand"})
    assert r.status_code == 200, r.text
    trajs, period = read_demo_file(tmp_path / "data" / "demos" / "by-hand.npz")
    assert len(trajs) == 2 and period == pytest.approx(1 / 15)
    moved = abs(trajs[0].joint_positions[-1] - trajs[0].joint_positions[0]).max()
    assert moved > 0.02  # the stick drove the arm during the recording

    job = client.post("/api/admin/maps/train", json={"demos": "by-hand", "variant": "scl", "name": "scl-by-hand",
                                                     "epochs": 3})
    assert job.status_code == 202, job.text
    job_id = job.json()["id"]
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline:
        state = client.get(f"/api/admin/maps/jobs/{job_id}").json()
        if state["state"] in ("done", "failed"):
            break
        time.sleep(0.5)
    assert state["state"] == "done", state
    assert state["audit"] and "variant" in state["audit"]
    assert state["progress"] == 1.0 and state["loss"] > 0  # the trainer's last epoch line
    m = load_map(tmp_path / "lab" / "maps" / "scl-by-hand")
    assert m.variant == "scl" and m.state_dim == 7
    listed = client.get("/api/admin/maps").json()["maps"]
    mine = {x["reference"]: x for x in listed}["maps/scl-by-hand"]
    assert mine["variant"] == "scl" and mine["epochs"] == 3 and mine["validation_mse"] > 0


def test_bad_names_and_missing_files_are_explained(lab):
    client, _ = lab
    r = client.post("/api/admin/demos/save", json={"name": "../../etc"})
    assert r.status_code == 422 and "letters, digits" in r.json()["detail"]
    r = client.post("/api/admin/maps/train", json={"demos": "nothing", "variant": "noah", "name": "x"})
    assert r.status_code == 404 and "no demonstration file" in r.json()["detail"]
