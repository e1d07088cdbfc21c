"""Hardware mode in a real browser, at a person's pace: the participant holds Shift to move
franky-sim's arm (the page says so), lets go mid-push and the arm stops, holds it again;
the experimenter marks a subtask with its hotkey on the dashboard."""

from __future__ import annotations

import numpy as np
import pytest

from app import storage
from app.db import Database
from tests.app.faults.conftest import protocol_file
from tests.app.robot.conftest import start_franky_sim
from tests.app.server.conftest import ServerProcess
from tests.frontend.conftest import admin_context, enrol, no_view, participant_context

pytestmark = [pytest.mark.slow, pytest.mark.timeout(600)]

TRIAL_S = 14.0


@pytest.fixture
def hardware_server(tmp_path):
    sim = start_franky_sim()
    protocol = protocol_file(tmp_path, TRIAL_S, "robot", page_needs=("input",))
    server = ServerProcess(f"sqlite:///{tmp_path / 'study.db'}", tmp_path, protocol=str(protocol), env={
        "TELEOP_STUDY_ROBOT": "franka", "TELEOP_STUDY_ROBOT_HOST": sim.host, "TELEOP_STUDY_ROBOT_REALTIME": "false"})
    try:
        yield server.start()
    finally:
        server.stop()
        sim.kill()


def still_spans(rows: list, speed_m_s: float = 0.005, min_s: float = 0.8) -> list[tuple[float, float]]:
    """(start, end) trial times [s] of the stretches of at least ``min_s`` where the stick
    was pushed and the hand moved slower than ``speed_m_s``."""
    t = np.array([r["t"] for r in rows])
    ee = np.array([[r["ee_x"], r["ee_y"], r["ee_z"]] for r in rows])
    pushed = np.array([abs(r["stick_y"]) > 0.5 for r in rows])
    speed = np.r_[0.0, np.linalg.norm(np.diff(ee, axis=0), axis=1) / np.maximum(np.diff(t), 1e-6)]
    # a speed over a 0.25 s window: a single sample's finite difference is noisy
    window = 15
    smooth = np.convolve(speed, np.ones(window) / window, mode="same")
    still = pushed & (smooth < speed_m_s)
    spans, start = [], None
    for i, s in enumerate(still):
        if s and start is None:
            start = i
        if (not s or i == len(still) - 1) and start is not None:
            if t[i] - t[start] >= min_s:
                spans.append((float(t[start]), float(t[i])))
            start = None
    return spans


def test_the_arm_moves_only_while_shift_is_held_and_the_experimenter_marks_by_key(hardware_server, browser,
                                                                                  artifacts):
    server = hardware_server
    enrolled = enrol(server)
    ctx = participant_context(browser)
    page = ctx.new_page()
    no_view(page)
    page.goto(enrolled["link"])
    page.check("#consent-box")
    page.get_by_role("button", name="I agree — begin").click()
    # the controller check tells of the enabling button and shows it held
    page.wait_for_selector(".keys-table th:has-text('Let the robot move')")
    page.wait_for_selector("#stick-readout:has-text('enabling button not held')")
    page.keyboard.down("Shift")
    page.wait_for_selector("#stick-readout:has-text('enabling button held')")
    page.keyboard.up("Shift")
    page.get_by_role("button", name="The controls work — continue").click()
    page.click("#start-trial")
    page.wait_for_selector("#connection.open")
    page.wait_for_selector("#enable-note:not([hidden])")
    assert "real robot" in page.inner_text("#enable-note") and "Shift" in page.inner_text("#enable-note")
    page.wait_for_selector("#clock-note:has-text('start position')")  # the clock waits for the arm
    page.screenshot(path=str(artifacts / "60-robot-waits-for-the-button.png"))

    admin = admin_context(browser, server).new_page()
    admin.goto(f"{server.url}/admin/participants/{enrolled['id']}")
    admin.wait_for_selector("#live-status:has-text('enabling button not held')")

    page.keyboard.down("Shift")  # the arm goes to its start pose, then the clock starts
    page.wait_for_selector("#enable-state:has-text('Held')")
    page.wait_for_function("() => document.querySelector('#clock-note').hidden", timeout=90_000)
    admin.wait_for_selector("text=Mark grab (1)")
    page.keyboard.down("ArrowUp")
    page.wait_for_timeout(1500)  # a push of the hand along +y (0.15 m/s at most: within the box)
    page.keyboard.up("Shift")  # let go mid-push: the arm stops though the stick is still up
    page.wait_for_selector("#enable-state:has-text('Not held')")
    page.wait_for_timeout(2000)
    page.keyboard.down("Shift")
    admin.keyboard.press("1")  # the experimenter sees the grab
    admin.wait_for_selector("#live-status:has-text('grab ✓')")
    page.wait_for_timeout(1500)
    page.keyboard.up("ArrowUp")
    page.keyboard.up("Shift")
    page.wait_for_selector("#time-left", state="detached", timeout=60_000)  # the trial is over
    page.screenshot(path=str(artifacts / "61-robot-trial-over.png"))
    ctx.close()

    db = Database(server.database_url)
    try:
        with db.session() as s:
            trial = storage.list_trials(s, participant_id=enrolled["id"])[0]
            rows = list(storage.iter_samples(s, trial_ids=[trial.id]))
            marks = [e.payload for e in storage.list_events(s, participant_id=enrolled["id"], kind="subtask")]
    finally:
        db.dispose()
    assert trial.status.value == "completed" and trial.grab_s is not None
    assert [(m["name"], m["by"]) for m in marks] == [("grab", "experimenter")]
    spans = still_spans(rows)
    # the released button: one still stretch with the stick pushed, about 2 s long, moving before and after
    assert len(spans) == 1, spans
    start, end = spans[0]
    assert 1.2 <= end - start <= 3.0, spans
    t = np.array([r["t"] for r in rows])
    ee = np.array([[r["ee_x"], r["ee_y"], r["ee_z"]] for r in rows])
    before, after = ee[(t > start - 1.5) & (t < start - 0.3)], ee[(t > end + 0.3) & (t < end + 1.5)]
    assert np.linalg.norm(before[-1] - before[0]) > 0.01 and np.linalg.norm(after[-1] - after[0]) > 0.01
