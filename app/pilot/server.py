"""A ``teleop-study serve`` child process on a free port (loopback by default), for pilots and tests.

The child gets its settings from the environment (``DATABASE_URL``,
``TELEOP_STUDY_PROTOCOL``, ``TELEOP_STUDY_PORT``, ``TELEOP_STUDY_ADMIN_PASSWORD``);
a random admin password is generated unless one is given. Its output goes to a
log file, shown in the error when it does not come up.
"""

from __future__ import annotations

import os
import secrets
import signal
import socket
import ssl
import subprocess
import sys
import time
from pathlib import Path

import httpx


def free_port() -> int:
    """A TCP port on 127.0.0.1 nobody listens on right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class LocalServer:
    """``teleop-study serve`` as a child process: :meth:`start`, :meth:`stop` (SIGTERM, then
    SIGKILL), :meth:`kill` (SIGKILL at once). ``workdir`` holds the log (and, for the
    default SQLite URL, the database); ``env`` adds variables for the child."""

    def __init__(self, database_url: str, workdir: str | Path, *, protocol: str = "short",
                 admin_password: str | None = None, env: dict[str, str] | None = None,
                 host: str = "127.0.0.1", port: int | None = None, tls: tuple[Path, Path] | None = None) -> None:
        """host, port: where to listen (port None: a free one); tls: (certificate, key) PEM
        files to serve HTTPS with (the certificate is also what :meth:`start` trusts)."""
        self.database_url, self.protocol = database_url, protocol
        self.workdir = Path(workdir)
        self.admin_password = admin_password or secrets.token_urlsafe(18)
        self.port = free_port() if port is None else port
        self.host, self.tls = host, tls
        self.url = f"{'https' if tls else 'http'}://{host}:{self.port}"
        # what a client of this server trusts: its own certificate, for a self-signed one
        self.verify: ssl.SSLContext | bool = ssl.create_default_context(cafile=str(tls[0])) if tls else True
        self.log = self.workdir / "server.log"
        self._env = dict(env or {})
        self.proc: subprocess.Popen | None = None

    @property
    def pid(self) -> int:
        if self.proc is None:
            raise RuntimeError("the server has not been started")
        return self.proc.pid

    def start(self, timeout_s: float = 90.0) -> LocalServer:
        """Start the child and wait until ``/api/health`` answers (RuntimeError with the log
        if it exits or does not answer within ``timeout_s``)."""
        self.workdir.mkdir(parents=True, exist_ok=True)
        env = {**os.environ, **self._env, "DATABASE_URL": self.database_url,
               "TELEOP_STUDY_ADMIN_PASSWORD": self.admin_password, "TELEOP_STUDY_PROTOCOL": self.protocol,
               "TELEOP_STUDY_PORT": str(self.port), "TELEOP_STUDY_HOST": self.host}
        if self.tls is not None:
            env["TELEOP_STUDY_TLS_CERTFILE"], env["TELEOP_STUDY_TLS_KEYFILE"] = map(str, self.tls)
        if env.get("MENAGERIE_ROOT") and not os.path.isabs(env["MENAGERIE_ROOT"]):
            # the child runs in workdir: a root relative to this process's folder would miss there
            env["MENAGERIE_ROOT"] = os.path.abspath(env["MENAGERIE_ROOT"])
        with open(self.log, "ab") as log:
            self.proc = subprocess.Popen([sys.executable, "-m", "app.cli.main", "serve"], cwd=self.workdir,
                                         env=env, stdout=log, stderr=subprocess.STDOUT)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"the server exited ({self.proc.returncode}):\n{self.log_tail()}")
            try:
                if httpx.get(self.url + "/api/health", timeout=1.0, verify=self.verify).status_code == 200:
                    return self
            except httpx.HTTPError:
                pass
            time.sleep(0.2)
        self.stop()
        raise RuntimeError(f"the server did not answer within {timeout_s:g} s:\n{self.log_tail()}")

    def log_tail(self, lines: int = 40) -> str:
        try:
            return "\n".join(self.log.read_text(errors="replace").splitlines()[-lines:])
        except OSError:
            return "(no log)"

    def kill(self) -> None:
        """SIGKILL, as a power cut would."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
            self.proc.wait(timeout=10)

    def stop(self, timeout_s: float = 20.0) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()

    def __enter__(self) -> LocalServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
