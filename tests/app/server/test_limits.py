"""Limits a hostile client meets on a real server (issue 15, point 4): a body over the
limit is refused before it is read whole, a 422 quotes only an excerpt of what was sent,
and one link opens only a few WebSockets at once."""

from __future__ import annotations

import json
import re
import socket
import time
from collections.abc import Sequence

import httpx
import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from app.api.socket_cap import LINK_BUSY
from app.pilot.page_input import ws_base
from app.services.protocols import protocol_text
from tests.app.server.conftest import ServerProcess
from tests.app.server.test_study_e2e import enrol

LIMIT = 2 * 1024 * 1024  # the default of TELEOP_STUDY_MAX_BODY_BYTES
CAP = 3  # TELEOP_STUDY_MAX_SOCKETS_PER_LINK of the server below


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("limits")
    s = ServerProcess(f"sqlite:///{tmp / 'study.db'}", tmp,
                      env={"TELEOP_STUDY_MAX_SOCKETS_PER_LINK": str(CAP), "TELEOP_STUDY_LIVE_WORKERS": "false"})
    s.start()
    yield s
    s.stop()


def first_answer(server: ServerProcess, head: bytes, body_parts: Sequence[bytes] = (),
                 timeout_s: float = 10.0) -> bytes:
    """Send ``head`` and then ``body_parts`` on a raw connection (never the end of the body)
    and return the server's whole answer (head and body); b"" if it answers nothing in time."""
    with socket.create_connection(("127.0.0.1", server.port), timeout=timeout_s) as conn:
        conn.sendall(head)
        for part in body_parts:
            try:
                conn.sendall(part)
            except OSError:  # the server answered and closed: it stopped reading
                break
        answer = b""
        try:
            while chunk := conn.recv(65536):
                answer += chunk
                head_end = answer.find(b"\r\n\r\n")
                length = re.search(rb"(?i)\r\ncontent-length: *(\d+)", answer[:head_end])
                if head_end >= 0 and length and len(answer) >= head_end + 4 + int(length[1]):
                    break
        except (TimeoutError, ConnectionResetError):
            pass
        return answer


def test_a_body_declared_too_large_is_refused_before_it_is_sent(server):
    head = (b"POST /api/admin/login HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
            b"Content-Length: 200000000\r\n\r\n")
    started = time.monotonic()
    answer = first_answer(server, head)  # not one byte of the 200 MB is sent
    assert answer.startswith(b"HTTP/1.1 413"), answer[:200]
    assert time.monotonic() - started < 5


def test_a_streamed_body_is_cut_off_at_the_limit(server):
    """Chunked, so no Content-Length: the server counts what arrives and answers 413 once
    it passes the limit, without waiting for the (never sent) end of the body."""
    head = (b"POST /api/admin/login HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
            b"Transfer-Encoding: chunked\r\n\r\n")
    chunk = b"%x\r\n%s\r\n" % (65536, b" " * 65536)
    answer = first_answer(server, head, [chunk] * (2 * LIMIT // 65536))
    assert answer.startswith(b"HTTP/1.1 413"), answer[:200]
    assert b"TELEOP_STUDY_MAX_BODY_BYTES" in answer  # the message says which setting
    assert httpx.get(server.url + "/api/health", timeout=5).json()["ok"]


def test_the_largest_protocol_upload_fits_under_the_limit(server):
    """A protocol at its length limit (200,000 characters), all escaped in the JSON (1.2 MB)."""
    _, text = protocol_text("short")
    text = text + "\n# " + "é" * (200_000 - len(text) - 3)
    body = json.dumps({"name": "padded protocol", "protocol_yaml": text})  # é -> \u00e9
    assert 1_000_000 < len(body) < LIMIT
    admin = server.admin()
    r = admin.post("/api/admin/studies", content=body, headers={"Content-Type": "application/json"})
    admin.close()
    assert r.status_code == 201, r.text[:500]


def test_a_422_quotes_only_an_excerpt_of_what_was_sent(server):
    sent = "A" * 1_500_000
    r = httpx.post(server.url + "/api/admin/login", json={"username": sent, "password": "x"}, timeout=30)
    assert r.status_code == 422
    assert len(r.content) < 2000, len(r.content)
    (error,) = r.json()["detail"]
    assert error["loc"] == ["body", "username"] and "at most 100 characters" in error["msg"]
    assert error["input"].startswith('"AAAA') and "1500002 characters in all" in error["input"]
    # a structure is cut as well, and so is the list of problems it causes
    admin = server.admin()
    r = admin.post("/api/admin/studies", json={"name": ["x" * 100] * 10_000})
    assert r.status_code == 422 and len(r.content) < 2000, len(r.content)
    r = admin.post("/api/admin/studies/1/participants", json={"code": "a", **{f"x{i}": i for i in range(5000)}})
    admin.close()
    assert r.status_code == 422 and len(r.content) < 10_000, len(r.content)
    assert "more problems not listed" in r.text


def test_one_link_opens_only_a_few_websockets(server):
    """The newest of a link's connections controls (as before); past the cap the rest are
    closed with 4429 and a reason; a closed one frees its place."""
    _, token = enrol(server)
    assert httpx.post(f"{server.url}/api/p/{token}/consent").status_code == 200
    url = ws_base(server.url) + f"/ws/session/{token}"

    def opened():
        ws = connect(url, open_timeout=30)
        first = json.loads(ws.recv(timeout=30))
        assert first["type"] in ("status", "control"), first
        return ws

    sockets = [opened() for _ in range(CAP)]
    try:
        for _ in range(3):  # a flood of one token: every one past the cap is refused
            extra, deadline = connect(url, open_timeout=30), time.monotonic() + 10
            with pytest.raises(ConnectionClosed) as closed:
                while time.monotonic() < deadline:  # status messages would come: it is open
                    extra.recv(timeout=10)
            assert closed.value.rcvd.code == LINK_BUSY
            assert f"open in {CAP} tabs or windows already" in closed.value.rcvd.reason
        # the earlier ones were told that the newest took control
        messages = []
        while not any(m.get("type") == "control" for m in messages):
            messages.append(json.loads(sockets[0].recv(timeout=10)))
        assert next(m for m in messages if m.get("type") == "control")["active"] is False
        sockets.pop().close()
        deadline = time.monotonic() + 10
        while True:  # the server notices the close a moment later
            try:
                sockets.append(opened())
                break
            except (ConnectionClosed, AssertionError):
                assert time.monotonic() < deadline, "a place freed by a closed connection was not given again"
                time.sleep(0.2)
    finally:
        for ws in sockets:
            ws.close()
