"""A real ``teleop-study serve`` process on a free loopback port, on SQLite or PostgreSQL."""

from __future__ import annotations

from pathlib import Path

import httpx
import pytest

from app.pilot.server import LocalServer

ADMIN_PASSWORD = "lab-password-for-tests-7Q"


class ServerProcess(LocalServer):
    """``teleop-study serve`` as a child process (:class:`app.pilot.server.LocalServer`) with
    the tests' admin password; :meth:`kill` is a SIGKILL. ``env`` adds settings of the child."""

    def __init__(self, database_url: str, workdir: Path, protocol: str = "short",
                 env: dict[str, str] | None = None) -> None:
        super().__init__(database_url, workdir, protocol=protocol, admin_password=ADMIN_PASSWORD, env=env)

    def admin(self) -> httpx.Client:
        """An HTTP client logged in as the experimenter."""
        client = httpx.Client(base_url=self.url, timeout=30.0)
        r = client.post("/api/admin/login", json={"username": "admin", "password": ADMIN_PASSWORD})
        r.raise_for_status()
        return client


@pytest.fixture
def server(empty_database_url: str, tmp_path: Path):
    """A running server on an empty database of the backend under test."""
    s = ServerProcess(empty_database_url, tmp_path).start()
    yield s
    s.stop()
