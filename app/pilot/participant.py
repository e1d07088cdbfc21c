"""A scripted participant: takes a study link and goes through the whole protocol over
the same HTTP and WebSocket interface a browser uses.

The stick policy is a callable ``policy(t_s, status) -> (x, y)`` (default: a
constant push); questionnaires are answered by ``answer(instrument) -> {item: value}``
(default: each scale's middle). Every message the server sends is kept in
:attr:`ScriptedParticipant.received`, so tests can audit them (blinding).
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any
from urllib.parse import urlsplit

import httpx
from websockets.sync.client import connect

Policy = Callable[[float, dict], tuple[float, float]]


def constant_push(x: float = 0.6, y: float = 0.3) -> Policy:
    return lambda _t, _status: (x, y)


@dataclass
class ScriptedParticipant:
    """One participant, given the base URL of the server and the token of their link."""

    base_url: str
    token: str
    policy: Policy = field(default_factory=constant_push)
    answer: Callable[[dict], dict[str, int]] | None = None
    rate_hz: float = 60.0
    received: list[Any] = field(default_factory=list)  # every JSON body and WS message from the server

    def __post_init__(self) -> None:
        self.http = httpx.Client(base_url=self.base_url, timeout=30.0)

    # --- HTTP -----------------------------------------------------------------------------
    def _call(self, method: str, path: str, **kw) -> dict:
        r = self.http.request(method, f"/api/p/{self.token}{path}", **kw)
        body = r.json()
        self.received.append(body)
        if r.status_code >= 400:
            raise RuntimeError(f"{method} {path} -> {r.status_code}: {body}")
        return body

    def state(self) -> dict:
        return self._call("GET", "/state")

    # --- the steps ------------------------------------------------------------------------
    def run_trial(self, step_id: str) -> dict:
        """Start the current trial, push the stick until it ends, return the next state."""
        ws_url = urlsplit(self.base_url)._replace(scheme="ws").geturl() + f"/ws/session/{self.token}"
        with connect(ws_url, open_timeout=30) as ws:
            stop = threading.Event()
            latest: dict = {}

            def read() -> None:
                try:
                    for raw in ws:
                        msg = json.loads(raw)
                        self.received.append(msg)
                        if msg.get("type") == "status":
                            latest.clear()
                            latest.update(msg)
                except Exception:  # the socket closed
                    pass
                stop.set()

            reader = threading.Thread(target=read, daemon=True)
            reader.start()
            state = self._call("POST", f"/trials/{step_id}/start")
            duration = state["step"]["duration_s"]
            t0, seq = time.monotonic(), 0
            while time.monotonic() - t0 < duration + 0.5 and not stop.is_set():
                t = time.monotonic() - t0
                x, y = self.policy(t, dict(latest))
                ws.send(json.dumps({"type": "input", "seq": seq, "t": t * 1000.0, "axes": [x, y],
                                    "buttons": {"gripper": 0, "reset": 0, "mode": 0}}))
                seq += 1
                time.sleep(1.0 / self.rate_hz)
            deadline = time.monotonic() + 10.0
            while time.monotonic() < deadline:
                state = self.state()
                if not (state["step"] and state["step"]["id"] == step_id and state["running"]):
                    return state
                time.sleep(0.1)
            raise RuntimeError(f"trial {step_id} did not end within its time")

    def answer_questionnaire(self, step: dict) -> dict:
        instrument = self._call("GET", f"/instruments/{step['instrument']}")
        if self.answer is not None:
            answers = self.answer(instrument)
        else:
            middle = instrument["minimum"] + (instrument["maximum"] - instrument["minimum"]) // 2
            middle -= (middle - instrument["minimum"]) % instrument["step"]
            answers = {item["id"]: middle for item in instrument["items"]}
        return self._call("POST", f"/questionnaires/{step['id']}", json={"answers": answers})

    def run(self, max_steps: int = 200) -> dict:
        """Go through every step to the end; returns the final state."""
        state = self.state()
        for _ in range(max_steps):
            step = state["step"]
            if state["status"] != "active" or step is None:
                return state
            kind = step["kind"]
            if kind == "consent":
                state = self._call("POST", "/consent")
            elif kind == "trial":
                state = self.run_trial(step["id"])
            elif kind == "questionnaire":
                state = self.answer_questionnaire(step)
            else:
                state = self._call("POST", "/finish")
        raise RuntimeError(f"the session did not end within {max_steps} steps")

    def close(self) -> None:
        self.http.close()
