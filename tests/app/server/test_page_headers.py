"""The pages' Content-Security-Policy: this origin only, but for the 3-D view's frame, which a
page on one loopback name loads from the other (another site: its own renderer process), or
every page from TELEOP_STUDY_VIEW_URL when it is set."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from app.config import ConfigError, load_settings
from app.main import create_app
from tests.app.server.conftest import ADMIN_PASSWORD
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


@pytest.mark.parametrize("host", ["127.0.0.1:8000", "study.lab.example"])
def test_a_view_url_is_the_one_frame_source_whatever_the_pages_host(tmp_path, host):
    """With TELEOP_STUDY_VIEW_URL, pages on any name frame the view from that address only."""
    settings = load_settings(database_url=f"sqlite:///{tmp_path / 'study.db'}", admin_password=ADMIN_PASSWORD,
                             protocol="short", view_url="https://view.lab.example:8443/")
    with TestClient(create_app(settings)) as client:
        response = client.get("/p/some-token", headers={"host": host})
        assert frame_src(response) == "frame-src 'self' https://view.lab.example:8443"


@pytest.mark.parametrize("url", ["https://view.lab.example/viser", "https://view.lab.example/?a=1"])
def test_a_view_url_with_a_path_is_refused_with_its_name(tmp_path, url):
    with pytest.raises(ConfigError, match="TELEOP_STUDY_VIEW_URL|view_url") as info:
        load_settings(database_url=f"sqlite:///{tmp_path / 'study.db'}", view_url=url)
    assert "without a path" in str(info.value)
