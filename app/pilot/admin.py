"""The experimenter's HTTP API as a small client, for scripts (pilots, load tests)."""

from __future__ import annotations

from typing import Any

import httpx


class AdminError(RuntimeError):
    """The server refused an admin request; the message has the method, path, status and body."""


class AdminAPI:
    """Logged in as the experimenter on ``base_url`` (a cookie session)."""

    def __init__(self, base_url: str, password: str, username: str = "admin", timeout_s: float = 30.0) -> None:
        self.http = httpx.Client(base_url=base_url, timeout=timeout_s)
        r = self.http.post("/api/admin/login", json={"username": username, "password": password})
        if r.status_code != 200:
            self.http.close()
            raise AdminError(f"cannot log in as {username!r} on {base_url}: {r.status_code} {r.text[:200]}")

    def call(self, method: str, path: str, **kw: Any) -> Any:
        r = self.http.request(method, path, **kw)
        if r.status_code >= 400:
            raise AdminError(f"{method} {path} -> {r.status_code}: {r.text[:300]}")
        return None if r.status_code == 204 else r.json()

    def studies(self) -> list[dict]:
        return self.call("GET", "/api/admin/studies")

    def create_study(self, name: str, *, protocol: str | None = None, protocol_yaml: str | None = None) -> dict:
        body = {"name": name, "protocol": protocol, "protocol_yaml": protocol_yaml}
        return self.call("POST", "/api/admin/studies", json={k: v for k, v in body.items() if v is not None})

    def enrol(self, study_id: int, code: str | None = None) -> dict:
        """The new participant: id, code, link, token, condition_order."""
        return self.call("POST", f"/api/admin/studies/{study_id}/participants",
                         json={} if code is None else {"code": code})

    def live(self) -> dict:
        """Every live session (status, loop ``stats``) and the ``sample_writer``."""
        return self.call("GET", "/api/admin/live")

    def trials(self, participant_id: int) -> list[dict]:
        return self.call("GET", f"/api/admin/participants/{participant_id}/trials")

    def participant(self, participant_id: int) -> dict:
        return self.call("GET", f"/api/admin/participants/{participant_id}")

    def close(self) -> None:
        self.http.close()

    def __enter__(self) -> AdminAPI:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
