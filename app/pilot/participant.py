"""A scripted participant: takes a study link and goes through the whole protocol over
the same HTTP and WebSocket interface a browser uses.

The stick follows a :class:`~app.pilot.steering.Steering` (default: a constant push;
:class:`~app.pilot.steering.ViaPointSteering` watches the 3-D view through the viser
relay, as the page does); a plain ``policy(t_s, status) -> (x, y)`` callable still
works. Questionnaires are answered by ``answer(instrument, step) -> {item: value}``
(default: each scale's middle). ``think_s`` and ``answer_s`` make it take its time
between steps and over a questionnaire, as a person would. Every message the server
sends is kept in :attr:`ScriptedParticipant.received` (tests audit them for
blinding), and every step the server acknowledged in :attr:`ScriptedParticipant.done`.
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import httpx
from websockets.sync.client import connect

from app.pilot.page_input import BUTTONS, FrameClock, input_frame, page_frame, ws_base
from app.pilot.steering import Command, ConstantSteering, Steering
from app.pilot.view import SceneWatcher

Policy = Callable[[float, dict], tuple[float, float]]
MAX_HELD_S = 120.0  # a trial's clock waiting or held longer than this is not waited for [s]
Answer = Callable[[dict, dict], dict[str, int]]


def constant_push(x: float = 0.6, y: float = 0.3) -> Policy:
    return lambda _t, _status: (x, y)


class PolicySteering:
    """A plain ``policy(t, status) -> (x, y)`` as a :class:`Steering` (no view, no buttons)."""

    needs_view = False

    def __init__(self, policy: Policy) -> None:
        self.policy = policy

    def start(self) -> None:
        pass

    def act(self, t: float, status: dict, view) -> Command:
        x, y = self.policy(t, status)
        return Command((float(x), float(y)))


@dataclass
class ScriptedParticipant:
    """One participant, given the base URL of the server and the token of their link."""

    base_url: str
    token: str
    policy: Policy | None = None
    answer: Answer | None = None
    steering: Steering | None = None
    rate_hz: float = 60.0
    think_s: float = 0.0  # pause before each step [s]
    answer_s: float = 0.0  # time spent on a questionnaire before submitting it [s]
    hold_enable: bool = True  # holds the enabling button throughout (a real robot moves only then)
    received: list[Any] = field(default_factory=list)  # every JSON body and WS message from the server
    done: list[tuple[str, str]] = field(default_factory=list)  # (kind, step id) the server acknowledged

    def __post_init__(self) -> None:
        self.http = httpx.Client(base_url=self.base_url, timeout=30.0)
        if self.steering is None:
            self.steering = PolicySteering(self.policy) if self.policy is not None else ConstantSteering()
        self.view_frames = 0  # viser frames seen in the last trial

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
        """Start the current trial, steer until it ends, return the next state."""
        with connect(f"{ws_base(self.base_url)}/ws/session/{self.token}", open_timeout=30) as ws:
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
            # a script needs no 3-D view to act (one that steers by it watches it below): its
            # "page" is ready at once, so the trial's clock starts
            ws.send(page_frame(view=True, input_kind="gamepad"))
            state = self._call("POST", f"/trials/{step_id}/start")
            steering = self.steering
            assert steering is not None
            watcher = (SceneWatcher(ws_base(self.base_url) + state["view"].rstrip("/"))
                       if steering.needs_view and state.get("view") else None)
            try:
                self._steer(ws, steering, watcher, state["step"]["duration_s"], stop, latest)
            finally:
                if watcher is not None:
                    self.view_frames = watcher.frames
                    watcher.close()
            deadline = time.monotonic() + 10.0
            while time.monotonic() < deadline:
                state = self.state()
                if not (state["step"] and state["step"]["id"] == step_id and state["running"]):
                    self.done.append(("trial", step_id))
                    return state
                time.sleep(0.1)
            raise RuntimeError(f"trial {step_id} did not end within its time")

    def _steer(self, ws, steering: Steering, watcher: SceneWatcher | None, duration: float,
               stop: threading.Event, latest: dict) -> None:
        """Steer for the trial's ``duration`` [s] of running clock: time the server's clock
        waits (for a real arm's reset to the start pose, say) or is held is added on, up to
        MAX_HELD_S."""
        steering.start()
        counts = dict.fromkeys(BUTTONS, 0)
        clock, seq = FrameClock(self.rate_hz), 0
        held, last_t = 0.0, 0.0
        while clock.elapsed() < duration + 0.5 + held and not stop.is_set():
            t = clock.elapsed()
            if latest.get("clock") in ("waiting", "paused", "page_away") and held < MAX_HELD_S:
                held += t - last_t
            last_t = t
            command = steering.act(t, dict(latest), None if watcher is None else watcher.table())
            for name, n in command.presses.items():
                counts[name] += int(n)
            ws.send(input_frame(seq, command.axes, counts, t_ms=t * 1000.0, enable=self.hold_enable))
            seq += 1
            time.sleep(clock.wait_s())

    def answer_questionnaire(self, step: dict) -> dict:
        instrument = self._call("GET", f"/instruments/{step['instrument']}")
        if self.answer is not None:
            answers = self.answer(instrument, step)
        else:
            middle = instrument["minimum"] + (instrument["maximum"] - instrument["minimum"]) // 2
            middle -= (middle - instrument["minimum"]) % instrument["step"]
            answers = {item["id"]: middle for item in instrument["items"]}
        time.sleep(self.answer_s)
        state = self._call("POST", f"/questionnaires/{step['id']}", json={"answers": answers})
        self.done.append(("questionnaire", step["id"]))
        return state

    def run(self, max_steps: int = 200) -> dict:
        """Go through every step to the end; returns the final state."""
        state = self.state()
        for _ in range(max_steps):
            step = state["step"]
            if state["status"] != "active" or step is None:
                return state
            time.sleep(self.think_s)
            kind = step["kind"]
            if kind == "consent":
                state = self._call("POST", "/consent")
            elif kind == "trial":
                state = self.run_trial(step["id"])
            elif kind == "questionnaire":
                state = self.answer_questionnaire(step)
            else:
                state = self._call("POST", "/finish")
            if kind in ("consent", "final"):
                self.done.append((kind, step["id"]))
        raise RuntimeError(f"the session did not end within {max_steps} steps")

    def close(self) -> None:
        self.http.close()
