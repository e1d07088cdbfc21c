"""A participant's connection dropping and coming back mid-trial (the robot and the trial's
clock stop while it is away, the events say so, it moves again after), and one link open in
two tabs (only the newest controls; the other is told, and is ignored until the newest
closes)."""

from __future__ import annotations

import time

import httpx
import numpy as np
import pytest

from app import storage
from app.db import Database
from app.live.sinks import FLAG_STALE_INPUT
from tests.app.faults.conftest import Page, protocol_file, wait_for
from tests.app.server.conftest import ServerProcess
from tests.app.server.test_study_e2e import enrol

pytestmark = pytest.mark.slow

TRIAL_S = 11.0


@pytest.fixture
def running(tmp_path):
    """A server whose first trial lasts TRIAL_S, a consenting participant; yields (server,
    enrolled, base URL of their API)."""
    url = f"sqlite:///{tmp_path / 'study.db'}"
    server = ServerProcess(url, tmp_path, protocol=str(protocol_file(tmp_path, TRIAL_S))).start()
    try:
        enrolled, token = enrol(server)
        base = f"{server.url}/api/p/{token}"
        assert httpx.post(base + "/consent").status_code == 200
        yield server, enrolled, token, base
    finally:
        server.stop()


def samples_of(server, participant_id: int) -> dict[str, np.ndarray]:
    db = Database(server.database_url)
    with db.session() as s:
        trial = storage.list_trials(s, participant_id=participant_id)[0]
        assert trial.status.value == "completed"
        rows = list(storage.iter_samples(s, trial_ids=[trial.id]))
    db.dispose()
    cols = {k: np.array([r[k] for r in rows]) for k in ("t", "stick_x", "stick_y", "flags", "ee_x", "ee_y", "ee_z")}
    cols["qd"] = np.array([[r[f"qd_cmd{i}"] for i in range(1, 8)] for r in rows])
    cols["ee"] = np.stack([cols["ee_x"], cols["ee_y"], cols["ee_z"]], 1)
    return cols


def trial_of(server, participant_id: int):
    db = Database(server.database_url)
    with db.session() as s:
        trial = storage.list_trials(s, participant_id=participant_id)[0]
    db.dispose()
    return trial


def events_of(server, participant_id: int, kind: str) -> list[dict]:
    db = Database(server.database_url)
    with db.session() as s:
        payloads = [e.payload for e in storage.list_events(s, participant_id=participant_id, kind=kind)]
    db.dispose()
    return payloads


def start_trial(base: str) -> None:
    assert httpx.post(base + "/trials/c1.trial1/start", timeout=30).json()["running"]


def end_of_trial(base: str) -> None:
    wait_for(lambda: not httpx.get(base + "/state").json()["running"], TRIAL_S + 20, "the trial's end")


def test_a_dropped_connection_stops_the_robot_until_it_returns(running):
    server, enrolled, token, base = running
    page = Page(server.url, token, axes=[0.7, 0.3])
    start_trial(base)
    time.sleep(3.0)
    page.close()  # the network goes away
    time.sleep(3.0)
    back = Page(server.url, token, axes=[0.7, 0.3])  # the page reconnects
    end_of_trial(base)
    back.close()

    s = samples_of(server, enrolled["id"])
    stale = (s["flags"] & FLAG_STALE_INPUT) != 0
    assert stale.sum() <= 2, stale.sum()  # the page away holds the clock: no trial time passes stale
    (pause,) = events_of(server, enrolled["id"], "pause")
    (resume,) = events_of(server, enrolled["id"], "resume")
    assert pause["reason"] == resume["reason"] == "page" and not pause["page"]["connected"]
    assert 2.4 < resume["paused_s"] < 3.8, resume
    # the samples go on where the clock stopped: the trial time has no gap, the arm did not
    # move while the clock was held, and it moved again with the returned page's stick
    at = int(np.searchsorted(s["t"], pause["t"]))
    assert np.all(np.diff(s["t"]) < 0.05)
    assert np.linalg.norm(s["ee"][at] - s["ee"][at - 1]) < 0.005
    assert np.all(np.isclose(s["stick_x"][at + 30:], 0.7))
    assert np.linalg.norm(s["ee"][-1] - s["ee"][at]) > 0.05
    trial = trial_of(server, enrolled["id"])
    assert trial.duration_s == pytest.approx(TRIAL_S, abs=0.1)  # active time, not wall time
    assert trial.paused_s == pytest.approx(resume["paused_s"], abs=0.05)


def test_two_tabs_on_one_link_only_the_newest_controls(running):
    server, enrolled, token, base = running
    first = Page(server.url, token, axes=[0.6, 0.3])
    start_trial(base)
    time.sleep(2.0)
    second = Page(server.url, token)  # the same link in another tab
    told = wait_for(lambda: first.of("control"), 5, "the first tab being told")[0]
    assert told["active"] is False and "another tab" in told["message"]
    first.axes = [0.9, 0.9]  # the first tab keeps sending: it must not move the robot
    second.axes = [-0.6, 0.0]
    second.sending.set()
    time.sleep(3.0)
    assert not second.of("control")  # the newest one was not told anything
    second.close()  # the newer tab closes: control comes back to the first
    back = wait_for(lambda: [m for m in first.of("control") if m["active"]], 5, "control coming back")[0]
    assert "again" in back["message"]
    end_of_trial(base)
    first.close()

    s = samples_of(server, enrolled["id"])
    stick = np.stack([s["stick_x"], s["stick_y"]], 1)
    kinds = []
    for x, y in stick:
        kind = {(0.6, 0.3): "first", (-0.6, 0.0): "second", (0.9, 0.9): "first again", (0.0, 0.0): "none"}.get(
            (round(x, 3), round(y, 3)), "other")
        if not kinds or kinds[-1] != kind:
            kinds.append(kind)
    assert "other" not in kinds
    assert [k for k in kinds if k != "none"] == ["first", "second", "first again"], kinds
    second_at = [i for i, (x, _) in enumerate(stick) if round(x, 3) == -0.6]
    assert (s["t"][second_at[-1]] - s["t"][second_at[0]]) > 2.5  # the second tab had control for its 3 s
