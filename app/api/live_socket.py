"""The loop both live WebSockets share (the participant's and the experimenter's recording
stick): frames in to an input channel, ``status`` out about ten times a second.

A bad frame gets an ``error`` reply and never moves the robot; a closed socket releases
the stick and the robot stops. When the live session ends under the socket,
:func:`serve_live_socket` says so and the caller closes it with a code that tells the page
whether to come back. More: docs/design.md, "app/api/live_socket.py".
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
from typing import Literal

from fastapi import WebSocket, WebSocketDisconnect

from app.live.channel import InputChannel
from app.live.errors import LiveError, SessionClosedError
from app.live.session import LiveSession

log = logging.getLogger(__name__)

STATUS_PERIOD_S = 0.1
SERVER_FAILED = (1011, "the server could not handle a message; reconnecting")

#: how a served socket ended: the client left, or the live session ended under it
Ending = Literal["client_left", "session_ended"]


async def serve_live_socket(websocket: WebSocket, runtime: LiveSession, channel: InputChannel,
                            outbox: asyncio.Queue[dict] | None = None) -> Ending:
    """Run an accepted socket until the client leaves or the session ends; ``runtime`` gives
    ``status_message()``. On ``"session_ended"`` the socket is still open: the caller closes
    it with its code (:func:`close_quietly`)."""
    outbox = outbox if outbox is not None else asyncio.Queue()

    async def send_status() -> Ending:
        while runtime.alive:
            await websocket.send_text(json.dumps(runtime.status_message()))
            try:  # the next status after STATUS_PERIOD_S, an outbox message at once
                message = await asyncio.wait_for(outbox.get(), STATUS_PERIOD_S)
            except TimeoutError:
                continue
            await websocket.send_text(json.dumps(message))
        return "session_ended"

    async def receive_frames() -> Ending:
        while True:
            message = await websocket.receive()
            if message["type"] == "websocket.disconnect":
                return "client_left"
            raw = message.get("text")
            try:
                replies = channel.receive(raw if raw is not None else message.get("bytes") or b"")
            except SessionClosedError:
                return "session_ended"
            for reply in replies:
                await websocket.send_text(json.dumps(reply))

    tasks = [asyncio.create_task(send_status()), asyncio.create_task(receive_frames())]
    try:
        done, _ = await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        ending: Ending = "client_left"
        for task in done:
            try:
                ending = task.result()
            except (WebSocketDisconnect, RuntimeError, OSError):
                ending = "client_left"  # sending to a socket the client closed
            except Exception:  # noqa: BLE001 - a bug handling a frame: logged, the page is told
                log.exception("a live socket failed")
                await close_quietly(websocket, *SERVER_FAILED)
                ending = "client_left"
            if ending == "session_ended":
                break
        return ending
    finally:
        for task in tasks:
            task.cancel()
        for task in tasks:
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        with contextlib.suppress(LiveError):  # a session that has ended has nothing to release
            channel.close()


async def close_quietly(websocket: WebSocket, code: int, reason: str) -> None:
    """Close with ``code`` and ``reason``; nothing if the client has gone already."""
    with contextlib.suppress(RuntimeError, OSError, WebSocketDisconnect):
        await websocket.close(code=code, reason=reason)
