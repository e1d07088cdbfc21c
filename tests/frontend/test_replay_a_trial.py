"""The experimenter replays a participant's completed trial on the participant's page: the
3-D view shows the arm where the stored samples put it at the scrubbed time, play moves it
at the chosen speed, pause holds it, and the timeline draws the stored stick input and a
mark at each stored subtask time; leaving the page closes the replay."""

from __future__ import annotations

import re
import time

import httpx
import numpy as np
import pytest

from app import storage
from app.db import Database
from app.sim.replay import ReplayTrack
from app.sim.viewer.wire import PoseTable, decode_frame
from tests.app.faults.conftest import wait_for
from tests.app.server.test_replay import complete_first_trial, hand_position
from tests.frontend.conftest import admin_context, enrol, run_axe

pytestmark = pytest.mark.slow

STICK = ([0.9, -0.5], [-0.6, 0.3])  # the participant's stick: right and up, then left and down
SEEK_S = 2.5  # a time inside the 4 s training trial
#: subtask times [s] written onto the completed trial: in a 4 s trial nobody grabs the cup,
#: and the timeline must put a mark at whatever the trial row holds
SUBTASKS = {"grab_s": 1.25, "pour_s": 3.0}
W, H, PAD = 1000.0, 120.0, 8.0  # replay-timeline.js: the SVG's user units


def the_trial(server, participant_id: int) -> tuple[int, ReplayTrack]:
    """The participant's completed trial, given the subtask times above; its stored samples."""
    db = Database(server.database_url)
    try:
        with db.session() as s:
            [trial] = storage.list_trials(s, participant_id=participant_id)
            assert trial.status.value == "completed"
            for name, value in SUBTASKS.items():
                setattr(trial, name, value)
            s.commit()
            return trial.id, ReplayTrack.from_rows(storage.iter_samples(s, trial_ids=[trial.id]))
    finally:
        db.dispose()


class ViewWire:
    """The scene poses the page's replay view receives (its viser socket, through the relay)."""

    def __init__(self, page) -> None:
        self.poses = PoseTable()
        page.on("websocket", self.websocket)

    def wait(self, page, predicate, what: str, timeout_s: float = 20.0) -> None:
        """Until ``predicate(poses)`` holds (the page's events are delivered only while Playwright
        has the control, so this waits in the page, not in ``time.sleep``)."""
        end = time.monotonic() + timeout_s
        while not predicate(self.poses):
            assert time.monotonic() < end, f"{what}: not within {timeout_s} s"
            page.wait_for_timeout(100)

    def websocket(self, ws) -> None:
        if "/viser/" in ws.url:
            ws.on("framereceived", lambda p: self.poses.add(decode_frame(p), time.monotonic())
                  if isinstance(p, bytes) else None)


def shown(page) -> dict:
    """The replay's time [s] and the sample on screen, with the page's clock [ms]."""
    return page.evaluate("""() => ({
        t: Number(document.querySelector('#replay-time').dataset.t),
        i: Number(document.querySelector('#replay-sample').dataset.i),
        q: JSON.parse(document.querySelector('#replay-q').dataset.q),
        now: performance.now()})""")


def rate(page, seconds: float = 1.0) -> float:
    """Trial seconds the replay advanced per second of the page's clock."""
    a = shown(page)
    page.wait_for_timeout(seconds * 1000)
    b = shown(page)
    return (b["t"] - a["t"]) / ((b["now"] - a["now"]) / 1000)


def trace_points(page, cls: str) -> np.ndarray:
    text = page.get_attribute(f"#replay-timeline polyline.{cls}", "points")
    return np.array([[float(v) for v in p.split(",")] for p in text.split()])


def test_an_experimenter_replays_a_completed_trial(server, viewless_study, browser, axe, artifacts):
    enrolled = enrol(server, study_id=viewless_study)
    complete_first_trial(server, enrolled["token"], *STICK)
    trial_id, track = the_trial(server, enrolled["id"])
    lab = admin_context(browser, server)
    try:
        page = lab.new_page()
        wire = ViewWire(page)
        page.goto(f"{server.url}/admin/participants/{enrolled['id']}")
        page.get_by_role("button", name=f"Replay trial {trial_id}").click()
        page.wait_for_selector("#replay-sample")
        assert shown(page)["t"] == 0.0 and page.inner_text("#replay-play") == "Play"

        # the timeline: the stored stick trace and a mark at each stored subtask time
        duration = track.duration_s
        for cls, column in (("stick-x", 0), ("stick-y", 1)):
            points = trace_points(page, cls)
            assert len(points) == len(track)  # a 4 s trial is drawn sample by sample
            assert points[:, 0] == pytest.approx(W * track.t / duration, abs=0.1)  # drawn to 0.1 unit
            assert points[:, 1] == pytest.approx(H / 2 - track.stick[:, column] * (H / 2 - PAD), abs=0.1)
        assert np.ptp(track.stick[:, 0]) > 1.0  # the trace has both of the participant's pushes
        marks = page.locator("#replay-timeline line.mark")
        assert marks.count() == 2
        for k, name in enumerate(("grab", "pour")):
            assert marks.nth(k).get_attribute("data-subtask") == name
            assert float(marks.nth(k).get_attribute("x1")) == pytest.approx(W * SUBTASKS[f"{name}_s"] / duration)
        assert "dispose: not done" in page.inner_text("#replay-subtasks")

        # scrub: the view jumps to the stored pose at that time
        page.fill("#replay-scrub", str(SEEK_S))
        page.wait_for_function(f"() => Number(document.querySelector('#replay-time').dataset.t) === {SEEK_S}")
        i = track.index_at(SEEK_S)
        at = shown(page)
        assert at["i"] == i and at["q"] == pytest.approx(track.q[i].tolist(), abs=1e-9)
        expected = hand_position(track.q[i])
        assert np.linalg.norm(expected - hand_position(track.q[0])) > 0.02  # the arm moved by then
        wire.wait(page, lambda p: (hand := p.pose("/world/hand")) is not None
                  and np.allclose(hand[0], expected, atol=2e-4), "the view to show the arm at the scrubbed time")
        assert wire.poses.positions["/world/cup"] == pytest.approx(track.cup_pos[i], abs=2e-4)
        page.screenshot(path=str(artifacts / "60-replay-of-a-trial.png"), full_page=True)
        assert not run_axe(page, axe, "participant page with a replay")

        # play at 1x, then 2x: the replay's clock runs at the chosen rate
        page.fill("#replay-scrub", "0")
        page.click("#replay-play")
        page.wait_for_function("() => document.querySelector('#replay-play').textContent === 'Pause'")
        at_1x = rate(page, 0.8)
        page.select_option("#replay-speed", "2")
        page.wait_for_timeout(200)
        at_2x = rate(page, 0.6)
        assert 0.7 < at_1x < 1.3 and 1.6 < at_2x / at_1x < 2.5, (at_1x, at_2x)

        # pause: the time and the view hold still
        page.click("#replay-play")
        page.wait_for_function("() => document.querySelector('#replay-play').textContent === 'Play'")
        page.wait_for_timeout(300)
        held, since = shown(page), time.monotonic()
        page.wait_for_timeout(800)
        assert shown(page)["t"] == held["t"] and (wire.poses.updated or 0) < since
        assert 1.5 < held["t"] < duration  # it had played on, and paused before the end

        # leaving the page closes the replay: its view is gone
        view = re.sub(r"^https?://[^/]+", "", page.get_attribute("#replay-view", "src"))
        assert httpx.get(server.url + view).status_code == 200
        page.goto(f"{server.url}/admin/studies")
        wait_for(lambda: httpx.get(server.url + view).status_code == 404, 10, "the replay to close")
    finally:
        lab.close()
