"""The experimenter's dashboard: every page sends a visitor who is not logged in to the login
(and back after it); enrolment shows the link and its QR code once; the pages pass axe-core."""

from __future__ import annotations

import pytest

from tests.app.server.conftest import ADMIN_PASSWORD
from tests.frontend.conftest import admin_context, enrol, run_axe

pytestmark = pytest.mark.slow

PAGES = ["/admin/", "/admin/studies", "/admin/studies/1", "/admin/live", "/admin/participants/1",
         "/admin/demonstrations", "/admin/data"]


def test_every_dashboard_page_sends_a_stranger_to_the_login(server, browser):
    enrol(server)  # so that participant 1 exists
    ctx = browser.new_context()
    page = ctx.new_page()
    for path in PAGES:
        page.goto(server.url + path)
        page.wait_for_selector("h1:has-text('Experimenter login')")
        assert "/admin/login" in page.url, (path, page.url)
        assert "Live sessions" not in page.inner_text("body"), path  # nothing of the dashboard shown
    # a wrong password is refused with a message; the right one goes back to the page asked for
    page.goto(server.url + "/admin/live")
    page.fill("#password", "not the password")
    page.get_by_role("button", name="Log in").click()
    page.wait_for_selector("#login-error:has-text('Wrong user name or password')")
    page.fill("#password", ADMIN_PASSWORD)
    page.get_by_role("button", name="Log in").click()
    page.wait_for_url("**/admin/live")
    page.wait_for_selector("h1:has-text('Live sessions')")
    # logging out ends it: the pages send to the login again
    page.get_by_role("button", name="Log out").click()
    page.wait_for_url("**/admin/login")
    page.goto(server.url + "/admin/studies")
    page.wait_for_selector("h1:has-text('Experimenter login')")
    ctx.close()


def test_enrolment_shows_the_link_and_its_qr_code(server, browser, axe, artifacts):
    ctx = admin_context(browser, server)
    page = ctx.new_page()
    violations = []
    page.goto(server.url + "/admin/studies")
    page.wait_for_selector("#studies h2 a")
    page.screenshot(path=str(artifacts / "12-dashboard-studies.png"), full_page=True)
    page.click("#studies h2 a")
    page.wait_for_selector("#participants table")
    page.fill("#enrol-code", "KB-7")
    page.get_by_role("button", name="Enrol").click()
    page.wait_for_selector("#participant-qr")
    link = page.input_value("#participant-link")
    assert "/p/" in link and len(link.rsplit("/", 1)[1]) >= 40
    size = page.evaluate("(() => { const i = document.getElementById('participant-qr'); "
                         "return [i.naturalWidth, i.complete]; })()")
    assert size[0] > 100 and size[1], size  # the SVG decoded as an image
    assert page.locator("#participants td a:text-is('KB-7')").count() == 1
    page.screenshot(path=str(artifacts / "13-dashboard-enrolled.png"), full_page=True)
    # the link works, and is the participant's page
    other = browser.new_context().new_page()
    other.goto(link)
    other.wait_for_selector("h1:has-text('Welcome')")
    other.context.close()
    for path in ("/admin/studies", "/admin/studies/1", "/admin/live", "/admin/participants/1", "/admin/data",
                 "/admin/demonstrations"):
        page.goto(server.url + path)
        page.wait_for_load_state("networkidle")
        violations += run_axe(page, axe, path)
    page.goto(server.url + "/admin/login")
    violations += run_axe(page, axe, "/admin/login")
    ctx.close()
    assert not violations, violations
