"""The experimenter closes live sessions from the dashboard: a participant's in the live
table (their running trial ends and is offered again, and their page reconnects to a new
session), and the recording session on the Demonstrations page (its slot is freed)."""

from __future__ import annotations

from dataclasses import dataclass

import httpx
import pytest
from playwright.sync_api import BrowserContext, Page

from app import storage
from app.db import Database
from tests.app.faults.conftest import protocol_file, wait_for
from tests.app.server.conftest import ServerProcess
from tests.frontend.conftest import admin_context, confirm_action, enrol, open_first_trial, participant_context

pytestmark = pytest.mark.slow


@dataclass
class RunningTrial:
    """A server whose one participant runs their first trial (60 s, held only for the input),
    and a logged-in experimenter's browser context."""

    server: ServerProcess
    enrolled: dict
    page: Page
    lab: BrowserContext
    participant: BrowserContext

    def close(self) -> None:
        """The pages first, then the server (it then shuts down with no page connected)."""
        self.participant.close()
        self.lab.close()
        self.server.stop()


@pytest.fixture
def running_trial(browser, tmp_path):
    protocol = str(protocol_file(tmp_path, 60.0, page_needs=("input",)))
    server = ServerProcess(f"sqlite:///{tmp_path / 'study.db'}", tmp_path, protocol=protocol).start()
    participant, lab = participant_context(browser), admin_context(browser, server)
    trial = RunningTrial(server, {}, None, lab, participant)  # enrolled and page set below
    try:
        trial.enrolled = enrol(server)
        trial.page = open_first_trial(participant, trial.enrolled["link"])
        yield trial
    finally:
        trial.close()  # again if the test did: closing twice does nothing


def test_the_experimenter_closes_a_participants_session_and_the_recording_session(running_trial, artifacts):
    server, enrolled, page = running_trial.server, running_trial.enrolled, running_trial.page
    dashboard = running_trial.lab.new_page()
    dashboard.goto(server.url + "/admin/live")
    close = dashboard.get_by_role("button", name=f"Close session ({enrolled['code']})")
    close.wait_for()
    dashboard.screenshot(path=str(artifacts / "50-live-session-close-button.png"))
    close.click()
    question = confirm_action(dashboard, "Close the session")
    page.wait_for_selector("#start-trial", timeout=30_000)  # the trial ended; it is offered again
    wait_for(lambda: httpx.get(server.url + "/api/health").json()["live_sessions"] == 1, 30,
             "the page reconnected to a new session")
    assert "offered again" in question

    dashboard.route("**/viser/**", lambda route: route.abort())  # software WebGL is slow: no view
    dashboard.goto(server.url + "/admin/demonstrations")
    dashboard.click("#open-session")
    dashboard.wait_for_selector("#connection.open")
    dashboard.click("#close-session")
    confirm_action(dashboard, "Close the session")
    dashboard.wait_for_selector("#open-session", state="visible")  # the page starts afresh
    assert dashboard.locator("#session").is_hidden()
    assert server.admin().get("/api/admin/demos").json()["session"] is None
    running_trial.close()  # what the server stored is read once it stopped

    db = Database(server.database_url)
    try:
        with db.session() as s:
            trials = storage.list_trials(s, participant_id=enrolled["id"])
            closed = wait_for(lambda: storage.list_events(s, participant_id=enrolled["id"], kind="session_closed"),
                              5, "the session_closed event")
    finally:
        db.dispose()
    assert [t.status.value for t in trials] == ["aborted"]
    assert closed[0].payload == {"reason": "closed by the experimenter", "trial_id": trials[0].id}


def test_the_participants_page_says_when_their_page_is_gone(running_trial):
    """The live line of the experimenter's participant page: with the participant's page open
    the trial runs, with the latency; once that page is closed (the session lives on, the
    trial held), it says the page is not open and shows no latency, which would be the gone
    page's."""
    dashboard = running_trial.lab.new_page()
    dashboard.route("**/viser/**", lambda route: route.abort())
    dashboard.goto(f"{running_trial.server.url}/admin/participants/{running_trial.enrolled['id']}")
    status = dashboard.locator("#live-status")
    status.filter(has_text="Trial running. Time left").wait_for(timeout=20_000)
    wait_for(lambda: "latency" in status.inner_text(), 20, "the page's latency on the live line")
    running_trial.page.close()
    status.filter(has_text="Trial held: the participant's page is not open").wait_for(timeout=20_000)
    assert "latency" not in status.inner_text()
