"""The viser relay on a real uvicorn server: the client page, the WebSocket relayed both ways
with viser's subprotocol, closing from either side, unknown sessions, and the frame rate a
client gets through it while a live session pushes at 60 Hz."""

from __future__ import annotations

import asyncio
import json
import subprocess
import sys
import time

import httpx
import msgspec
import pytest
import websockets
from fastapi import FastAPI

from app.api.routes.viser_relay import CLIENT_BUILD, close_code, viser_relay_router, with_head_script
from app.live import Condition, LiveSessions
from app.sim.viewer.wire import SUBPROTOCOL, FrameLog, decode_frame
from tests.app.live.conftest import StickFeeder, serve, wait_until
from tests.conftest import REPO

KEY = "k3y-0f-a-live-session"


@pytest.fixture(scope="module")
def sessions():
    registry = LiveSessions()
    registry.get_or_create(KEY)
    yield registry
    registry.close_all()


@pytest.fixture(scope="module")
def base(sessions):
    app = FastAPI()
    app.include_router(viser_relay_router(sessions.port))
    with serve(app) as port:
        yield f"127.0.0.1:{port}"


def connect(url: str, **kwargs):
    return websockets.connect(url, subprotocols=[websockets.Subprotocol(SUBPROTOCOL)], max_size=None,
                              open_timeout=10, **kwargs)


def test_the_client_page_is_served_for_live_sessions_only(base, sessions):
    page = httpx.get(f"http://{base}/viser/{KEY}/")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    assert page.content == (CLIENT_BUILD / "index.html").read_bytes()  # the self-contained build
    assert str(sessions.port(KEY)) not in page.text and str(sessions.port(KEY)) not in str(page.headers)
    slashless = httpx.get(f"http://{base}/viser/{KEY}?dark=1")
    assert slashless.status_code == 307 and slashless.headers["location"] == f"{KEY}/?dark=1"  # relative
    assert httpx.get(f"http://{base}/viser/{KEY}", follow_redirects=True).status_code == 200
    for path in ("/viser/no-such-session/", "/viser/no-such-session", f"/viser/{KEY}/missing.js",
                 f"/viser/{KEY}/%2e%2e/%2e%2e/__init__.py"):
        response = httpx.get(f"http://{base}{path}")
        assert response.status_code == 404, path


def test_the_websocket_is_relayed_with_the_viser_subprotocol(base, sessions):
    async def run():
        # the page /viser/KEY/ opens ws://host/viser/KEY (viser drops the trailing slash)
        for path in (f"/viser/{KEY}", f"/viser/{KEY}/"):
            async with connect(f"ws://{base}{path}") as ws:
                assert ws.subprotocol == SUBPROTOCOL
                log = FrameLog()
                while not log.live:
                    raw = await asyncio.wait_for(ws.recv(), 5)
                    assert isinstance(raw, bytes)
                    log.add(decode_frame(raw), time.monotonic())
                assert {"MeshMessage", "ReplayDoneMessage"} <= log.types
                assert any(n.endswith("/hand") for n in log.node_names)
                # client -> server: a camera update reaches the session's viser server
                await ws.send(msgspec.msgpack.encode({
                    "type": "ViewerCameraMessage", "wxyz": [1.0, 0.0, 0.0, 0.0], "position": [1.5, -2.0, 1.25],
                    "fov": 1.0, "near": 0.01, "far": 100.0, "image_height": 480, "image_width": 640,
                    "look_at": [0.0, 0.0, 0.0], "up_direction": [0.0, 0.0, 1.0]}))
                runtime = sessions.get(KEY)

                def camera_arrived() -> bool:
                    clients = list(runtime._server.get_clients().values())
                    return any(tuple(c.camera.position) == pytest.approx((1.5, -2.0, 1.25)) for c in clients)

                await asyncio.to_thread(wait_until, camera_arrived, 5, "the camera message")
        await asyncio.to_thread(wait_until, lambda: runtime.stats()["viewers"] == 0, 5,
                                "the viser server seeing the relayed clients leave")

    asyncio.run(run())


def test_unknown_sessions_and_non_viser_clients_are_refused(base):
    async def run():
        with pytest.raises(websockets.InvalidStatus) as info:
            async with connect(f"ws://{base}/viser/no-such-session"):
                pass
        assert info.value.response.status_code == 404
        with pytest.raises(websockets.InvalidStatus) as info:
            async with websockets.connect(f"ws://{base}/viser/{KEY}", open_timeout=10):
                pass
        assert info.value.response.status_code == 400

    asyncio.run(run())


def test_the_client_is_closed_when_the_session_ends(base, sessions):
    sessions.get_or_create("ending")

    async def run():
        async with connect(f"ws://{base}/viser/ending") as ws:
            await asyncio.wait_for(ws.recv(), 5)
            await asyncio.to_thread(sessions.close, "ending")
            with pytest.raises(websockets.ConnectionClosed):
                while True:
                    await asyncio.wait_for(ws.recv(), 5)
            assert ws.close_code in (1000, 1001, 1011)

    asyncio.run(run())
    assert httpx.get(f"http://{base}/viser/ending/").status_code == 404


def test_close_codes_that_cannot_be_sent_are_replaced():
    assert [close_code(c) for c in (None, 1000, 1001, 1005, 1006, 4001, 999)] == [1000, 1000, 1001, 1000, 1011,
                                                                                     4001, 1011]


def _watcher(url: str, seconds: float) -> subprocess.Popen:
    """A viser client in a process of its own, as a browser is (its decoding does not take
    this process's GIL); see ``app.sim.viewer.wire``."""
    return subprocess.Popen([sys.executable, "-m", "app.sim.viewer.wire", url, str(seconds)], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _pose_frames(watcher: subprocess.Popen) -> dict:
    out, err = watcher.communicate(timeout=30)
    result = json.loads(out.strip().splitlines()[-1])
    assert result["replay_done_at"] is not None, err
    return result


def test_a_client_gets_at_least_55_frames_per_second_through_the_relay(base, sessions):
    runtime = sessions.get(KEY)
    runtime.start_trial(1, 30, Condition.mode_switching()).result(2)
    channel = runtime.open_input()
    # the same stream watched through the relay and, for comparison, straight from the loopback port
    relayed = _watcher(f"ws://{base}/viser/{KEY}", 2.6)
    direct = _watcher(f"ws://127.0.0.1:{runtime.port}", 2.6)
    try:
        for watcher in (relayed, direct):
            assert json.loads(watcher.stdout.readline()) == {"connected": True}
        # back and forth along x, so that the arm moves in every control step
        with StickFeeder(channel, lambda t: (1.0 if int(t / 0.4) % 2 == 0 else -1.0, 0.3)):
            via, plain = _pose_frames(relayed), _pose_frames(direct)
    finally:
        for watcher in (relayed, direct):
            watcher.kill()
        channel.close()
        runtime.abort().result(2)
    start = max(via["replay_done_at"], plain["replay_done_at"]) + 0.3
    end = min(via["arrivals"][-1], plain["arrivals"][-1]) - 0.05

    def count(result: dict) -> int:
        return sum(1 for t, n in zip(result["arrivals"], result["pose_counts"]) if n and start <= t <= end)

    fps, direct_fps = count(via) / (end - start), count(plain) / (end - start)
    print(f"relay: {fps:.1f} frames/s through the relay, {direct_fps:.1f} direct, over {end - start:.2f} s; "
          f"loop {runtime.stats()}")
    assert end - start > 1.8
    assert count(via) >= count(plain) - 3, "the relay lost frames that a direct client got"
    # viser merges pose frames pushed within one turn of its event loop, so when the machine
    # stalls the whole process (a bare Python loop sees 80 ms stalls on the shared 2-core test
    # VM) even the direct client gets fewer: then the comparison above is the relay's test
    if direct_fps >= 56:
        assert fps >= 55


def test_the_view_reporter_runs_first_and_the_page_is_otherwise_the_build():
    build = (CLIENT_BUILD / "index.html").read_bytes()
    page = with_head_script(build, "/static/js/view-reporter.js")
    tag = b'<script src="/static/js/view-reporter.js"></script>'
    head = page.index(b"<head>") + len(b"<head>")
    assert page[head:head + len(tag)] == tag and page.replace(tag, b"", 1) == build
    assert page.index(tag) < page.index(b"<script", head + len(tag))  # before viser's own scripts
    with pytest.raises(ValueError, match="no <head>"):
        with_head_script(b"<html><body></body></html>", "/x.js")
