"""One simulated participant page for the live load test, on asyncio.

It does what the participant's browser does during a trial: consent if needed,
open the session WebSocket (reading the status messages), start the trial, open
the 3-D view through the relay as a viser client (``/viser/{key}`` with the
``viser-v<version>`` subprotocol), and send stick input at 60 Hz until told to
stop. It counts, client-side, the viser frames that carry pose updates.
"""

from __future__ import annotations

import asyncio
import json
import math
import time
from dataclasses import dataclass, field

import httpx
import websockets

from app.pilot.page_input import FrameClock, input_frame, page_frame, ws_base
from app.sim.viewer.wire import POSE_MESSAGES, SUBPROTOCOL, decode_frame


def circle_stick(t: float, period_s: float = 2.0, radius: float = 0.8) -> tuple[float, float]:
    """The stick going round a circle: the arm keeps moving (every frame has poses to send)
    without drifting to a joint limit."""
    a = 2 * math.pi * t / period_s
    return radius * math.cos(a), radius * math.sin(a)


@dataclass
class PageLoad:
    """What one page did and saw. Times are ``time.monotonic()`` [s]."""

    participant_id: int
    token: str
    view: str | None = None
    step_id: str | None = None
    pose_frames: list[float] = field(default_factory=list)  # arrival of each frame with pose updates
    frames: int = 0  # every viser frame received
    replay_done: asyncio.Event = field(default_factory=asyncio.Event)
    inputs_sent: int = 0
    statuses: int = 0
    errors: list[str] = field(default_factory=list)  # error messages from the server, and failures

    def fps(self, start: float, end: float) -> float:
        """Pose frames per second that arrived in [start, end]."""
        n = sum(1 for t in self.pose_frames if start <= t <= end)
        return n / max(end - start, 1e-9)


class Page:
    """Drives one :class:`PageLoad` against ``base_url``; :meth:`open` then :meth:`run`."""

    def __init__(self, base_url: str, load: PageLoad, rate_hz: float = 60.0, phase: float = 0.0) -> None:
        """phase: when in its period this page sends, as a fraction of a period (browsers of
        different participants are not in step)."""
        self.base_url, self.load, self.rate_hz, self.phase = base_url.rstrip("/"), load, rate_hz, phase
        self._tasks: list[asyncio.Task] = []
        self._session: websockets.ClientConnection | None = None
        self._viser: websockets.ClientConnection | None = None

    async def _post(self, http: httpx.AsyncClient, path: str) -> dict:
        r = await http.post(f"/api/p/{self.load.token}{path}")
        if r.status_code >= 400:
            raise RuntimeError(f"POST {path} -> {r.status_code}: {r.text[:200]}")
        return r.json()

    async def open(self, http: httpx.AsyncClient) -> None:
        """Consent, the session socket, the trial's start, the viser view."""
        load = self.load
        r = await http.get(f"/api/p/{load.token}/state")
        state = r.json()
        if state["step"] and state["step"]["kind"] == "consent":
            state = await self._post(http, "/consent")
        step = state["step"]
        if step is None or step["kind"] != "trial":
            raise RuntimeError(f"participant {load.participant_id} is not at a trial: {step}")
        load.step_id = step["id"]
        self._session = await websockets.connect(f"{ws_base(self.base_url)}/ws/session/{load.token}",
                                                 open_timeout=60, compression=None, max_size=2 ** 20)
        self._tasks.append(asyncio.create_task(self._read_session()))
        state = await self._post(http, f"/trials/{load.step_id}/start")
        load.view = state["view"]
        if not load.view:
            raise RuntimeError(f"participant {load.participant_id}: no live view after the trial started")
        self._viser = await websockets.connect(
            ws_base(self.base_url) + load.view.rstrip("/"), subprotocols=[websockets.Subprotocol(SUBPROTOCOL)],
            open_timeout=30, compression=None, max_size=None)
        self._tasks.append(asyncio.create_task(self._read_viser()))

    async def _read_session(self) -> None:
        assert self._session is not None
        try:
            async for raw in self._session:
                msg = json.loads(raw)
                if msg.get("type") == "status":
                    self.load.statuses += 1
                elif msg.get("type") == "error":
                    self.load.errors.append(f"{msg.get('code')}: {msg.get('message')}")
        except websockets.ConnectionClosed:
            pass

    async def _read_viser(self) -> None:
        assert self._viser is not None
        load = self.load
        try:
            async for raw in self._viser:
                if not isinstance(raw, bytes):
                    continue
                arrived = time.monotonic()
                load.frames += 1
                messages = decode_frame(raw)
                if not load.replay_done.is_set():
                    if any(m.get("type") == "ReplayDoneMessage" for m in messages):
                        load.replay_done.set()
                    continue
                if any(m.get("type") in POSE_MESSAGES for m in messages):
                    load.pose_frames.append(arrived)
        except websockets.ConnectionClosed:
            pass

    async def run(self, stop: asyncio.Event) -> None:
        """Stick input at ``rate_hz`` until ``stop`` is set (absolute schedule: no drift)."""
        assert self._session is not None
        try:  # the page is ready once its view has the scene: the trial's clock starts then
            await asyncio.wait_for(self.load.replay_done.wait(), 30.0)
            await self._session.send(page_frame(view=True, input_kind="gamepad"))
        except (TimeoutError, websockets.ConnectionClosed) as exc:
            self.load.errors.append(f"the page could not say it was ready: {exc!r}")
            return
        await asyncio.sleep(self.phase / self.rate_hz)
        clock, seq = FrameClock(self.rate_hz), 0
        while not stop.is_set():
            t = clock.elapsed()
            try:
                await self._session.send(input_frame(seq, circle_stick(t), t_ms=t * 1e3))
            except websockets.ConnectionClosed as exc:
                self.load.errors.append(f"session socket closed: {exc}")
                return
            seq += 1
            self.load.inputs_sent = seq
            await asyncio.sleep(clock.wait_s())

    async def close(self) -> None:
        for ws in (self._viser, self._session):
            if ws is not None:
                try:
                    await asyncio.wait_for(ws.close(), 5.0)
                except (TimeoutError, websockets.WebSocketException, OSError):
                    pass
        for task in self._tasks:
            task.cancel()
        await asyncio.gather(*self._tasks, return_exceptions=True)
