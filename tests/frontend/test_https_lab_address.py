"""A participant link on the lab machine's own address over HTTPS (a self-signed certificate
made for that address): the link and its QR code use TELEOP_STUDY_PUBLIC_URL, the page is a
secure context there and sees the gamepad, and the dashboard warns of nothing. The same
server reached over plain http on that address is not a secure context, and the dashboard
says why a participant's gamepad would not work there. With a second name for the 3-D view
(TELEOP_STUDY_VIEW_URL), a page on the lab address loads the view from it."""

from __future__ import annotations

import socket
import subprocess
from pathlib import Path

import httpx
import pytest

from app.pilot.server import LocalServer, free_port
from tests.app.faults.conftest import protocol_file
from tests.app.server.conftest import ADMIN_PASSWORD
from tests.frontend.conftest import VIRTUAL_GAMEPAD, admin_context, clock_runs, participant_context, wake_pad

pytestmark = pytest.mark.slow


def lab_address() -> str:
    """This machine's address on its network (the one a route to elsewhere leaves from)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(("198.51.100.1", 9))  # a documentation address; no packet is sent, this picks the route
        except OSError:
            pytest.skip("this machine has no network address besides loopback")
        address = s.getsockname()[0]
    if address.startswith("127."):
        pytest.skip("this machine has no network address besides loopback")
    return address


def self_signed(folder: Path, address: str) -> tuple[Path, Path]:
    cert, key = folder / "cert.pem", folder / "key.pem"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "2", "-keyout", str(key),
                    "-out", str(cert), "-subj", f"/CN={address}", "-addext", f"subjectAltName=IP:{address}"],
                   check=True, capture_output=True)
    return cert, key


def enrol(server: LocalServer) -> dict:
    with httpx.Client(base_url=server.url, verify=server.verify, timeout=30) as admin:
        admin.post("/api/admin/login", json={"username": "admin", "password": ADMIN_PASSWORD}).raise_for_status()
        study = admin.get("/api/admin/studies").json()[0]
        r = admin.post(f"/api/admin/studies/{study['id']}/participants", json={})
        assert r.status_code == 201, r.text
        return {**r.json(), "study_id": study["id"], "links": admin.get("/api/admin/dashboard/links").json()}


def test_a_link_over_https_on_the_lab_address_sees_the_pad(browser, tmp_path, artifacts):
    address = lab_address()
    cert, key = self_signed(tmp_path, address)
    protocol = str(protocol_file(tmp_path, None, page_needs=("input",)))
    port = free_port()
    server = LocalServer(f"sqlite:///{tmp_path / 'study.db'}", tmp_path, protocol=protocol,
                         admin_password=ADMIN_PASSWORD, host=address, port=port, tls=(cert, key),
                         env={"TELEOP_STUDY_PUBLIC_URL": f"https://{address}:{port}"}).start()
    try:
        enrolled = enrol(server)
        assert enrolled["link"].startswith(f"https://{address}:{server.port}/p/")
        assert enrolled["links"] == {"base": server.url, "public_url_set": True, "warnings": []}
        # a participant's browser; the certificate is accepted as a lab's own CA would be
        people = browser.new_context(ignore_https_errors=True, viewport={"width": 1280, "height": 900})
        people.add_init_script(VIRTUAL_GAMEPAD)
        try:
            page = people.new_page()
            page.goto(enrolled["link"])
            assert page.evaluate("window.isSecureContext") is True
            page.check("#consent-box")
            page.get_by_role("button", name="I agree — begin").click()
            page.wait_for_selector("#pad-status")
            wake_pad(page)
            page.wait_for_selector("#pad-status:has-text('Gamepad found')")
            page.screenshot(path=str(artifacts / "54-https-lab-address.png"))
        finally:
            people.close()
    finally:
        server.stop()


def test_plain_http_on_the_lab_address_is_warned_of(browser, tmp_path, artifacts):
    address = lab_address()
    server = LocalServer(f"sqlite:///{tmp_path / 'study.db'}", tmp_path, admin_password=ADMIN_PASSWORD,
                         host=address).start()
    try:
        enrolled = enrol(server)
        assert [w["kind"] for w in enrolled["links"]["warnings"]] == ["insecure"]
        people = browser.new_context()
        try:
            page = people.new_page()
            page.goto(enrolled["link"])
            assert page.evaluate("window.isSecureContext") is False  # the reason for the warning
        finally:
            people.close()
        lab = admin_context(browser, server)
        try:
            page = lab.new_page()
            page.goto(f"{server.url}/admin/studies/{enrolled['study_id']}")
            warning = page.locator(".link-warning[data-kind='insecure']")
            warning.wait_for()
            assert "gamepads only to secure contexts" in warning.inner_text()
            page.screenshot(path=str(artifacts / "55-plain-http-warning.png"))
        finally:
            lab.close()
    finally:
        server.stop()


def test_the_view_comes_from_the_view_url_and_renders_in_a_process_of_its_own(browser, tmp_path, artifacts):
    """TELEOP_STUDY_VIEW_URL names the server on a second address (here the lab address, for
    a page on localhost: without the setting the view would come from 127.0.0.1): the page
    loads the 3-D view from it, chromium renders that frame out of the page's process, and
    the view shows the scene, so the trial's clock, which waits for the view and a
    controller, starts. (A frame on a loopback address inside a page on the lab address
    would be refused by chromium's local network access rules: the view's name must be at
    least as public as the page's.)"""
    address = lab_address()
    port = free_port()
    protocol = str(protocol_file(tmp_path, 30.0))  # page_needs: the view and a controller
    view_origin = f"http://{address}:{port}"
    server = LocalServer(f"sqlite:///{tmp_path / 'study.db'}", tmp_path, protocol=protocol,
                         admin_password=ADMIN_PASSWORD, host="0.0.0.0", port=port,
                         env={"TELEOP_STUDY_PUBLIC_URL": f"http://localhost:{port}",
                              "TELEOP_STUDY_VIEW_URL": view_origin}).start()
    try:
        enrolled = enrol(server)
        assert enrolled["link"].startswith(f"http://localhost:{port}/p/")
        people = participant_context(browser)
        try:
            page = people.new_page()
            page.set_default_timeout(60_000)
            page.goto(enrolled["link"])
            page.check("#consent-box")
            page.get_by_role("button", name="I agree — begin").click()
            page.get_by_role("button", name="The controls work — continue").click()
            page.click("#start-trial")
            frame = page.locator(".view-frame iframe")
            frame.wait_for()
            assert frame.get_attribute("src").startswith(f"{view_origin}/viser/")
            page.wait_for_selector("#connection.open")
            wake_pad(page)
            try:
                clock_runs(page, 90_000)  # the view drew the scene
            except Exception as exc:
                page.screenshot(path=str(artifacts / "56-view-from-the-view-url-failed.png"))
                said = page.inner_text("body")[:600]
                raise AssertionError(f"the clock did not start; the page says: {said!r}") from exc
            # viser's notice of the software renderer is closed at once in a participant's view
            view = page.frame_locator(".view-frame iframe")
            view.get_by_text("Connected").first.wait_for(state="attached")
            assert view.get_by_text("Software WebGL rendering detected").count() == 0
            targets = people.new_cdp_session(page).send("Target.getTargets")["targetInfos"]
            assert [t for t in targets if t["type"] == "iframe" and t["url"].startswith(f"{view_origin}/viser/")], \
                targets  # an out-of-process frame: its own renderer
            page.screenshot(path=str(artifacts / "56-view-from-the-view-url.png"))
        finally:
            people.close()
    finally:
        server.stop()
