"""The experimenter issues a new link for a participant who lost theirs, on the participant's
page: the new link and its QR code are shown once, the old link's page says it does not work,
and the new one goes on where the participant was."""

from __future__ import annotations

import pytest

from tests.frontend.conftest import admin_context, confirm_action, enrol, participant_context, run_axe

pytestmark = pytest.mark.slow


def test_a_new_link_from_the_participants_page(server, browser, axe, artifacts):
    enrolled = enrol(server)
    lab = admin_context(browser, server)
    people = participant_context(browser)
    try:
        old = people.new_page()
        old.goto(enrolled["link"])
        old.wait_for_selector("#consent-box")

        page = lab.new_page()
        page.goto(f"{server.url}/admin/participants/{enrolled['id']}")
        page.get_by_role("button", name="Issue a new link").click()
        page.keyboard.press("Escape")  # the safe choice: nothing happens
        assert page.locator("#reissued").count() == 0
        page.get_by_role("button", name="Issue a new link").click()
        question = confirm_action(page, "Issue a new link")
        page.wait_for_selector("#reissued #participant-qr")
        link = page.input_value("#participant-link")
        assert link.startswith(server.url + "/p/") and link != enrolled["link"]
        assert "stops working at once" in question
        page.screenshot(path=str(artifacts / "51-new-link.png"), full_page=True)
        assert not run_axe(page, axe, "participant page with a new link")

        old.reload()
        old.wait_for_selector("text=This link does not work")
        new = people.new_page()
        new.goto(link)
        new.wait_for_selector("#consent-box")
    finally:
        lab.close()
        people.close()


@pytest.mark.parametrize("token", ["short", "x" * 43, "y" * 300])
def test_every_bad_link_says_it_does_not_work(server, browser, token):
    people = participant_context(browser)
    try:
        page = people.new_page()
        page.goto(f"{server.url}/p/{token}")
        page.wait_for_selector("text=This link does not work")
        assert "connection" not in page.inner_text("main").lower()
    finally:
        people.close()
