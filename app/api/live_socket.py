"""The loop both live WebSockets share (the participant's and the experimenter's recording
stick): frames in to an input channel, ``status`` out about ten times a second.

Frames go to :meth:`app.live.channel.InputChannel.receive`, which validates them (a bad
frame gets an ``error`` reply and never moves the robot); its replies go back at once.
``outbox`` carries other messages to send as soon as they come (a ``control`` message
when another tab takes over). When the socket closes the channel is closed: the stick
is released and the robot stops. When the session itself is closed, the socket is closed
with 1012, and the page reconnects to a new one.
"""

from __future__ import annotations

import asyncio
import contextlib
import json

from fastapi import WebSocket, WebSocketDisconnect

from app.live.channel import InputChannel
from app.live.errors import LiveError
from app.live.session import LiveSession

STATUS_PERIOD_S = 0.1
SESSION_CLOSED = 1012  # "service restart": the page reconnects, and gets a new session


async def serve_live_socket(websocket: WebSocket, runtime: LiveSession, channel: InputChannel,
                            outbox: asyncio.Queue[dict] | None = None) -> None:
    """Run an accepted socket until it closes; ``runtime`` gives ``status_message()``."""
    outbox = outbox if outbox is not None else asyncio.Queue()

    async def send_status() -> None:
        while True:
            if not runtime.alive:  # closed (abandoned, or by the experimenter) or its worker died
                await websocket.close(code=SESSION_CLOSED, reason="the live session was closed; reconnecting")
                return
            await websocket.send_text(json.dumps(runtime.status_message()))
            try:  # the next status after STATUS_PERIOD_S, an outbox message at once
                message = await asyncio.wait_for(outbox.get(), STATUS_PERIOD_S)
            except asyncio.TimeoutError:
                continue
            await websocket.send_text(json.dumps(message))

    sender = asyncio.create_task(send_status())
    try:
        while True:
            message = await websocket.receive()
            if message["type"] == "websocket.disconnect":
                break
            raw = message.get("text")
            for reply in channel.receive(raw if raw is not None else message.get("bytes") or b""):
                await websocket.send_text(json.dumps(reply))
    except (WebSocketDisconnect, LiveError, RuntimeError):
        pass
    finally:
        channel.close()
        sender.cancel()
        with contextlib.suppress(asyncio.CancelledError, Exception):
            await sender
