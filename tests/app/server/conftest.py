"""A real ``teleop-study serve`` process on a free loopback port, on SQLite or PostgreSQL."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

ADMIN_PASSWORD = "lab-password-for-tests-7Q"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class ServerProcess:
    """``teleop-study serve`` as a child process; :meth:`kill` is a SIGKILL."""

    def __init__(self, database_url: str, workdir: Path, protocol: str = "short") -> None:
        self.database_url, self.workdir, self.protocol = database_url, workdir, protocol
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.proc: subprocess.Popen | None = None
        self.log = workdir / "server.log"

    def start(self, timeout_s: float = 60.0) -> "ServerProcess":
        env = {**os.environ, "DATABASE_URL": self.database_url, "TELEOP_STUDY_ADMIN_PASSWORD": ADMIN_PASSWORD,
               "TELEOP_STUDY_PROTOCOL": self.protocol, "TELEOP_STUDY_PORT": str(self.port)}
        with open(self.log, "ab") as log:
            self.proc = subprocess.Popen([sys.executable, "-m", "app.cli.main", "serve"], cwd=self.workdir,
                                         env=env, stdout=log, stderr=subprocess.STDOUT)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"the server exited ({self.proc.returncode}):\n{self.log.read_text()}")
            try:
                if httpx.get(self.url + "/api/health", timeout=1.0).status_code == 200:
                    return self
            except httpx.HTTPError:
                pass
            time.sleep(0.2)
        raise RuntimeError(f"the server did not answer within {timeout_s} s:\n{self.log.read_text()}")

    def kill(self) -> None:
        assert self.proc is not None
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(timeout=10)

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()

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
