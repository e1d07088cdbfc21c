"""On the trial screen, as a participant sees it: a pad lost mid-trial stops the clock and asks
for a press while the keys keep working; the experimenter's pause is said; an abort tells the
participant that the trial was stopped and will be repeated."""

from __future__ import annotations

import httpx
import pytest

from app import storage
from app.db import Database
from tests.app.faults.conftest import protocol_file
from tests.app.server.conftest import ADMIN_PASSWORD, ServerProcess
from tests.frontend.conftest import clock_runs, enrol, open_first_trial, participant_context, wake_pad

pytestmark = pytest.mark.slow


def command(server, participant_id: int, what: str) -> None:
    with httpx.Client(base_url=server.url, timeout=30) as admin:
        admin.post("/api/admin/login", json={"username": "admin", "password": ADMIN_PASSWORD}).raise_for_status()
        r = admin.post(f"/api/admin/participants/{participant_id}/trial/{what}")
        assert r.status_code == 204, r.text


def test_a_lost_pad_a_pause_and_an_abort_are_told_on_the_trial_screen(browser, tmp_path, artifacts):
    protocol = str(protocol_file(tmp_path, 60.0, page_needs=("input",)))  # the view is left out
    server = ServerProcess(f"sqlite:///{tmp_path / 'study.db'}", tmp_path, protocol=protocol).start()
    ctx = participant_context(browser)
    try:
        enrolled = enrol(server)
        page = open_first_trial(ctx, enrolled["link"])
        assert page.locator("#pad-prompt").is_hidden()

        # the pad goes (unplugged, out of battery): the clock stops at once and the page says why
        page.evaluate("window.__pad.state.connected = false")
        page.wait_for_selector("#pad-prompt:has-text('press any button on your controller')")
        page.wait_for_selector("#clock-note:has-text('Paused')")
        assert "no controller works yet" in page.inner_text("#clock-note")
        page.screenshot(path=str(artifacts / "40-trial-pad-lost.png"))
        left = page.inner_text("#time-left")
        page.wait_for_timeout(1500)
        assert page.inner_text("#time-left") == left  # the clock waits
        # the keys work meanwhile: the clock goes on, the prompt for the pad stays
        page.keyboard.down("ArrowUp")
        clock_runs(page)
        page.keyboard.up("ArrowUp")
        assert page.locator("#pad-prompt").is_visible()
        wake_pad(page)  # the pad is back after a press
        page.wait_for_selector("#pad-prompt", state="hidden")

        # the experimenter pauses and goes on
        command(server, enrolled["id"], "pause")
        page.wait_for_selector(".paused-banner:has-text('Paused by the experimenter')")
        command(server, enrolled["id"], "resume")
        page.wait_for_selector(".paused-banner", state="hidden")

        # the experimenter aborts: the participant is told, and the trial is offered again
        command(server, enrolled["id"], "abort")
        page.wait_for_selector("#start-trial")
        assert "The experimenter stopped that trial. It will be repeated" in page.inner_text("main")
        assert "That trial is over" not in page.inner_text("main")
        page.screenshot(path=str(artifacts / "41-after-abort.png"))
    finally:
        ctx.close()
        server.stop()

    db = Database(server.database_url)
    try:
        with db.session() as s:
            (trial,) = storage.list_trials(s, participant_id=enrolled["id"])
            pauses = [(e.payload["reason"], e.payload.get("page", {}).get("input"))
                      for e in storage.list_events(s, participant_id=enrolled["id"], kind="pause")]
    finally:
        db.dispose()
    assert trial.status.value == "aborted" and trial.paused_s > 1.4
    assert pauses == [("page", "none"), ("experimenter", None)]
