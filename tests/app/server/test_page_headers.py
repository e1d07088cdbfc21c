"""The pages' Content-Security-Policy: this origin only, but for the 3-D view's frame, which a
page on one loopback name loads from the other (another site: its own renderer process)."""

from __future__ import annotations

import pytest

from tests.app.server.test_access import app_client  # noqa: F401 (fixture)


def frame_src(response) -> str:
    csp = response.headers["content-security-policy"]
    return next(part.strip() for part in csp.split(";") if part.strip().startswith("frame-src"))


@pytest.mark.parametrize("host, allowed", [
    ("127.0.0.1:8000", "frame-src 'self' http://localhost:8000"),
    ("localhost:8123", "frame-src 'self' http://127.0.0.1:8123"),
    ("lab-host.example:8000", "frame-src 'self'"),
])
def test_a_page_frames_only_its_own_server(app_client, host, allowed):  # noqa: F811
    _, client = app_client
    for path in ("/p/some-token", "/admin/login"):
        response = client.get(path, headers={"host": host})
        assert response.status_code == 200, path
        assert frame_src(response) == allowed, (path, response.headers["content-security-policy"])
        assert "script-src 'self';" in response.headers["content-security-policy"]
