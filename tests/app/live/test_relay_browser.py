"""The real viser client in a headless browser (Debian's chromium) through the relay, under a
router prefix: the page loads offline and its WebSocket reaches the session's server."""

from __future__ import annotations

import shutil
import time

import pytest
from fastapi import FastAPI

from app.api.routes.viser_relay import viser_relay_router
from app.live import LiveSessions
from tests.app.live.conftest import serve

CHROMIUM = "/usr/bin/chromium"


@pytest.mark.slow
@pytest.mark.skipif(shutil.which(CHROMIUM) is None, reason="Debian's chromium is not installed")
def test_the_viser_client_connects_through_the_relay():
    playwright = pytest.importorskip("playwright.sync_api")
    sessions = LiveSessions()
    runtime = sessions.get_or_create("k3y-for-a-browser")
    app = FastAPI()
    app.include_router(viser_relay_router(sessions.port), prefix="/study")
    try:
        with serve(app) as port, playwright.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, headless=True,
                                        args=["--no-sandbox", "--use-gl=swiftshader", "--enable-unsafe-swiftshader"])
            page = browser.new_page()
            sockets: list[str] = []
            page.on("websocket", lambda ws: sockets.append(ws.url))
            page.route("**/*", lambda route: route.continue_() if "127.0.0.1" in route.request.url
                       else route.abort())  # offline: nothing but this server
            page.goto(f"http://127.0.0.1:{port}/study/viser/k3y-for-a-browser/")
            end = time.monotonic() + 20
            while runtime.stats()["viewers"] < 1 and time.monotonic() < end:
                page.wait_for_timeout(100)
            viewers = runtime.stats()["viewers"]
            connected = page.get_by_text("Connected").count()
            browser.close()
    finally:
        sessions.close_all()
    assert viewers == 1 and connected  # the session's viser server has the page as a client
    assert sockets == [f"ws://127.0.0.1:{port}/study/viser/k3y-for-a-browser"]
    assert str(runtime.port) not in sockets[0]
