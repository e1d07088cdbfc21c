"""What people see when something goes wrong, in a real browser: the dashboard's banner while
PostgreSQL is away (and a trial that ends during the outage is stored once it is back), and
the participant's older tab told that a newer one controls the robot."""

from __future__ import annotations

import time

import httpx
import pytest

from app import storage
from app.db import Database
from tests.app.conftest import admin_execute, database_url, private_postgres  # noqa: F401 (fixture)
from tests.app.faults.conftest import Page, protocol_file, wait_for
from tests.app.server.conftest import ServerProcess
from tests.frontend.conftest import admin_context, enrol, no_view, open_first_trial, participant_context

pytestmark = pytest.mark.slow

TRIAL_S = 8.0


def test_the_dashboard_warns_of_a_database_outage_and_a_trial_ending_in_it_is_kept(
        browser, private_postgres, tmp_path, artifacts):  # noqa: F811
    admin_execute(private_postgres.admin_url, "CREATE DATABASE banner")
    url = database_url(private_postgres.admin_url, "banner")
    server = ServerProcess(url, tmp_path, protocol=str(protocol_file(tmp_path, TRIAL_S))).start()
    ctx = admin_context(browser, server)
    participant = None
    try:
        enrolled = enrol(server)
        base = f"{server.url}/api/p/{enrolled['token']}"
        assert httpx.post(base + "/consent").status_code == 200
        participant = Page(server.url, enrolled["token"], axes=[0.5, 0.2])
        dashboard = ctx.new_page()
        dashboard.goto(server.url + "/admin/live")
        dashboard.wait_for_selector("#writer")
        started = time.monotonic()  # before the request: the server's clock starts inside it
        assert httpx.post(base + "/trials/c1.trial1/start", timeout=30).json()["running"]
        time.sleep(2.0)
        assert dashboard.locator("#health").count() == 0  # all well: no banner

        private_postgres.stop()
        banner = dashboard.locator("#health")
        banner.wait_for(state="visible", timeout=10_000)
        assert "database cannot be reached" in banner.inner_text()
        assert httpx.get(server.url + "/api/health", timeout=10).json()["database_reachable"] is False
        away = httpx.get(server.url + "/api/admin/live", timeout=30,
                         cookies={c["name"]: c["value"] for c in ctx.cookies()})
        assert away.status_code == 503 and "database cannot be reached" in away.json()["detail"]  # not a 500
        dashboard.screenshot(path=str(artifacts / "30-dashboard-database-outage.png"))
        # the trial's time runs out while the database is away
        wait_for(lambda: not participant.of("status")[-1]["running"], TRIAL_S + 10, "the trial's end")
        assert time.monotonic() - started >= TRIAL_S  # it ran out: the outage did not end it early
        private_postgres.start()
        banner.wait_for(state="detached", timeout=30_000)  # the banner goes once it is back

        db = Database(url)
        try:
            def stored() -> bool:
                with db.session() as s:
                    trials = storage.list_trials(s, participant_id=enrolled["id"])
                    return bool(trials) and trials[0].status.value == "completed"

            wait_for(stored, 150, "the trial's end, stored after the outage")
            with db.session() as s:
                trial = storage.list_trials(s, participant_id=enrolled["id"])[0]
                n = storage.count_samples(s, trial_id=trial.id)
            assert 0.9 * 60 * TRIAL_S <= n <= 60 * TRIAL_S + 5  # no sample lost
        finally:
            db.dispose()
    finally:
        if participant is not None:
            participant.close()
        ctx.close()
        server.stop()


def test_an_older_tab_is_told_that_a_newer_one_controls_the_robot(browser, tmp_path, artifacts):
    server = ServerProcess(f"sqlite:///{tmp_path / 'tabs.db'}", tmp_path,
                           protocol=str(protocol_file(tmp_path, 60.0, page_needs=("input",)))).start()
    ctx = participant_context(browser)
    try:
        enrolled = enrol(server)
        first = open_first_trial(ctx, enrolled["link"])
        assert first.locator("#other-tab").count() == 0

        second = ctx.new_page()
        no_view(second)
        second.goto(enrolled["link"])  # the same link in another tab: it takes control
        second.wait_for_selector("#connection.open")
        notice = first.locator("#other-tab")
        notice.wait_for(state="visible", timeout=10_000)
        assert "another tab" in notice.inner_text()
        assert second.locator("#other-tab").count() == 0
        first.screenshot(path=str(artifacts / "31-participant-other-tab.png"))

        second.close()  # the newer tab gone: the older one has control again
        notice.wait_for(state="detached", timeout=10_000)
    finally:
        ctx.close()
        server.stop()
