"""A server restart (here a SIGKILL mid-trial, then a start on the same port) brings the
participant's open page back to where they were, by itself: the interrupted trial is
offered again, and the page carries on."""

from __future__ import annotations

import pytest

from app import storage
from app.db import Database
from tests.app.faults.conftest import protocol_file
from tests.app.server.conftest import ServerProcess
from tests.frontend.conftest import enrol, open_first_trial, participant_context

pytestmark = pytest.mark.slow


def test_the_page_comes_back_after_a_server_restart(browser, tmp_path, artifacts):
    protocol = str(protocol_file(tmp_path, None, page_needs=("input",)))  # the view is left out
    server = ServerProcess(f"sqlite:///{tmp_path / 'study.db'}", tmp_path, protocol=protocol).start()
    enrolled = enrol(server)
    ctx = participant_context(browser)
    page = open_first_trial(ctx, enrolled["link"])
    page.keyboard.down("ArrowUp")
    page.wait_for_timeout(1500)

    server.kill()
    page.wait_for_selector("#connection:not(.open)", timeout=15_000)  # the page shows the loss
    page.keyboard.up("ArrowUp")
    restarted = ServerProcess(server.database_url, tmp_path, protocol=protocol)
    restarted.port, restarted.url = server.port, server.url  # the same link
    restarted.start()
    try:
        # no reload: the page finds the server again and offers the interrupted trial anew
        page.wait_for_selector("#start-trial", timeout=45_000)
        assert "interrupted" in page.inner_text("body")
        page.screenshot(path=str(artifacts / "22-after-server-restart.png"), full_page=True)
        page.click("#start-trial")
        page.wait_for_selector("#connection.open", timeout=20_000)
        page.wait_for_selector("#time-left")
        db = Database(server.database_url)
        with db.session() as s:
            trials = storage.list_trials(s, participant_id=enrolled["id"])
            assert [(t.step_id, t.attempt, t.status.value) for t in trials][:2] == [
                ("c1.trial1", 1, "interrupted"), ("c1.trial1", 2, "running")]
        db.dispose()
    finally:
        ctx.close()
        restarted.stop()
