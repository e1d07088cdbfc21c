"""A participant leaves the study from their page: the question puts the focus on "No, go
back" (a slip of Enter or Space keeps them in), Escape keeps them in too, and "Yes" ends their
session with the withdrawal recorded."""

from __future__ import annotations

import pytest

from tests.frontend.conftest import enrol, participant_context

pytestmark = pytest.mark.slow


def test_leaving_asks_with_the_focus_on_staying(server, browser):
    enrolled = enrol(server)
    people = participant_context(browser)
    try:
        page = people.new_page()
        page.goto(enrolled["link"])
        page.wait_for_selector("#consent-box")
        page.get_by_role("button", name="Leave the study").click()
        dialog = page.locator("#leave-dialog[open]")
        dialog.wait_for()
        assert page.evaluate("document.activeElement.id") == "leave-no"
        page.keyboard.press("Enter")  # the focused, safe choice
        dialog.wait_for(state="hidden")
        page.get_by_role("button", name="Leave the study").click()
        page.keyboard.press("Escape")
        dialog.wait_for(state="hidden")
        assert page.locator("#consent-box").is_visible()

        page.get_by_role("button", name="Leave the study").click()
        page.get_by_role("button", name="Yes, leave the study").click()
        page.wait_for_selector("text=You have left the study")
    finally:
        people.close()
    admin = server.admin()
    try:
        assert admin.get(f"/api/admin/participants/{enrolled['id']}").json()["status"] == "withdrawn"
    finally:
        admin.close()
