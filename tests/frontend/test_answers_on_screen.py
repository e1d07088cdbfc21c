"""The questionnaire answers on the dashboard: the participant's page lists each questionnaire
with its answers and raw TLX, and the study page the medians per condition so far."""

from __future__ import annotations

from collections.abc import Callable

import httpx
import pytest

from tests.app.faults.conftest import Page, protocol_file, wait_for
from tests.app.services.conftest import answers_of
from tests.frontend.conftest import admin_context, enrol, run_axe

pytestmark = pytest.mark.slow

TLX = {"mental": 40, "physical": 10, "temporal": 35, "performance": 20, "effort": 50, "frustration": 25}


def _left(base: str, step: str) -> Callable[[], bool]:
    """Whether the session at ``base`` has left ``step``."""
    return lambda: httpx.get(base + "/state").json()["step"]["id"] != step


def answer_the_first_condition(server, token: str) -> None:
    """Through the first condition's trials (a page that sends its pad) to both questionnaires."""
    base = f"{server.url}/api/p/{token}"
    assert httpx.post(base + "/consent").status_code == 200
    page = Page(server.url, token, axes=[0.0, 0.0])
    try:
        for step in ("c1.trial1", "c1.trial2"):
            assert httpx.post(base + f"/trials/{step}/start", timeout=60).status_code == 200
            wait_for(_left(base, step), 60, f"{step} to end")
    finally:
        page.close()
    assert httpx.post(base + "/questionnaires/c1.nasa_tlx", json={"answers": TLX}).status_code == 200
    likert = {item: 5 for item in answers_of("likert")}
    assert httpx.post(base + "/questionnaires/c1.likert", json={"answers": likert}).status_code == 200


@pytest.fixture
def answers_study(server, tmp_path) -> int:
    """A study of its own (so that its medians are this test's answers alone), needing no view."""
    text = protocol_file(tmp_path, None, "answers", page_needs=("input",)).read_text()
    admin = server.admin()
    try:
        r = admin.post("/api/admin/studies", json={"name": "answers on screen", "protocol_yaml": text})
    finally:
        admin.close()
    assert r.status_code == 201, r.text
    return r.json()["id"]


def test_answers_on_the_participants_and_the_study_page(server, answers_study, browser, axe, artifacts):
    enrolled = enrol(server, study_id=answers_study)
    answer_the_first_condition(server, enrolled["token"])
    admin = server.admin()
    try:
        first = admin.get(f"/api/admin/participants/{enrolled['id']}/trials").json()[0]
        r = admin.post(f"/api/admin/trials/{first['id']}/override", json={"outcome": "no_pour", "note": None})
        assert r.status_code == 200, r.text
    finally:
        admin.close()
    lab = admin_context(browser, server)
    try:
        page = lab.new_page()
        page.goto(f"{server.url}/admin/participants/{enrolled['id']}")
        page.locator("#trials-table").wait_for()
        # the status, the step and an overridden outcome in words, not as stored
        assert page.inner_text("#p-status") == "taking part"
        step = page.inner_text("#p-step")  # its trial as the participant reads it
        assert step.startswith("condition 2 of ") and step.endswith(": training trial 1 of 2"), step
        assert "all but the pour (set by admin" in page.inner_text("#trials-table tbody tr:first-child")
        row = page.locator("#questionnaires-table tr[data-instrument='nasa_tlx']")
        row.wait_for()
        assert "mental 40, physical 10" in row.inner_text() and row.locator("td").nth(4).inner_text() == "30.0"
        assert "intuitive 5" in page.inner_text("#questionnaires-table tr[data-instrument='likert']")
        page.screenshot(path=str(artifacts / "52-answers-of-a-participant.png"), full_page=True)
        assert not run_axe(page, axe, "participant page with answers")

        page.goto(f"{server.url}/admin/studies/{answers_study}")
        page.get_by_role("cell", name="taking part").wait_for()
        ms = page.locator("#answers-table tr[data-condition='ms'][data-instrument='nasa_tlx']")
        ms.wait_for()
        cells = ms.locator("td")
        assert cells.nth(2).inner_text() == "1" and cells.nth(3).inner_text() == "30"
        none_yet = page.locator("#answers-table tr[data-condition='scl'][data-instrument='likert'] td")
        assert none_yet.nth(2).inner_text() == "0" and none_yet.nth(4).inner_text() == "–"
        page.screenshot(path=str(artifacts / "53-answers-of-a-study.png"), full_page=True)
        assert not run_axe(page, axe, "study page with answers")
    finally:
        lab.close()
