"""A participant link on the lab machine's own address over HTTPS (a self-signed certificate
made for that address): the link and its QR code use TELEOP_STUDY_PUBLIC_URL, the page is a
secure context there and sees the gamepad, and the dashboard warns of nothing. The same
server reached over plain http on that address is not a secure context, and the dashboard
says why a participant's gamepad would not work there."""

from __future__ import annotations

import socket
import subprocess
from pathlib import Path

import httpx
import pytest

from app.pilot.server import LocalServer, free_port
from tests.app.faults.conftest import protocol_file
from tests.app.server.conftest import ADMIN_PASSWORD
from tests.frontend.conftest import VIRTUAL_GAMEPAD, admin_context, wake_pad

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
