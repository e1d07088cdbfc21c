"""The participant's WebSocket: stick input in, status out (docs/design.md section 3).

Frames go to the session's input channel, which validates them (a bad frame gets an
``error`` reply and never moves the robot); ``status`` goes out about ten times a second.
Of one link open in two tabs the newest connection controls the robot. When the live
session ends under an open socket the server closes it: 4409 once the participant has
finished or withdrawn, else 1012 (reconnect). More: docs/design.md,
"app/api/routes/session_ws.py".
"""

from __future__ import annotations

import asyncio
import logging

from fastapi import APIRouter, WebSocket
from sqlalchemy.exc import DBAPIError

from app import storage
from app.api.live_socket import close_quietly, serve_live_socket
from app.api.socket_cap import capped_per_link
from app.live.control import control_message

log = logging.getLogger(__name__)
router = APIRouter()

SESSION_OVER = (4409, "this session is over")
SESSION_RESTARTS = (1012, "the live session ended; reconnecting")


def _session_over(ctx, participant_id: int) -> bool:
    """Whether the participant's session is over (finished or withdrawn); a database that
    cannot be reached counts as not over (the page comes back and is told then)."""
    try:
        with ctx.db.session() as s:
            participant = storage.get_participant(s, participant_id=participant_id)
            return ctx.flow.where(s, participant).state.status != "active"
    except (storage.StorageError, DBAPIError):
        return False


def participant_of(ctx, token: str) -> tuple[int, bool]:
    """The id of the participant whose link carries ``token``, and whether their session is
    active (a database read: called in a thread, never on the event loop)."""
    with ctx.db.session() as s:
        participant = storage.participant_by_token(s, token=token)
        return participant.id, ctx.flow.where(s, participant).state.status == "active"


@router.websocket("/ws/session/{token}")
@capped_per_link  # a few connections per link at once; the rest are closed with 4429
async def session_socket(websocket: WebSocket, token: str) -> None:
    ctx = websocket.app.state.ctx
    try:  # a database that is slow or locked holds up this handshake only, never the event loop
        pid, active = await asyncio.to_thread(participant_of, ctx, token)
    except storage.StorageError:
        await websocket.close(code=4404, reason="this study link is not valid")
        return
    except DBAPIError:  # the database is away: the page tries again by itself
        await websocket.close(code=1013, reason="the study server cannot reach its database; retrying")
        return
    if not active:
        await websocket.close(code=4409, reason="this session is over")
        return
    await websocket.accept()
    try:
        runtime = await asyncio.to_thread(ctx.live.runtime, pid)
        channel = runtime.open_input()
    except Exception:  # noqa: BLE001 - the session could not start (logged); the page retries
        log.exception("the live session of participant %s could not start", pid)
        await websocket.close(code=1011, reason="the live session could not start; retrying")
        return
    loop = asyncio.get_running_loop()
    outbox: asyncio.Queue[dict] = asyncio.Queue()

    def control_changed(active: bool) -> None:  # any thread
        (channel.activate if active else channel.deactivate)()
        loop.call_soon_threadsafe(outbox.put_nowait, control_message(active))

    seat = ctx.live.seats.join(pid, control_changed)
    try:
        ending = await serve_live_socket(websocket, runtime, channel, outbox)  # closes the channel: the robot stops
    finally:
        ctx.live.seats.leave(seat)  # ... until the newest remaining one sends input
    if ending == "session_ended":
        over = await asyncio.to_thread(_session_over, ctx, pid)
        await close_quietly(websocket, *(SESSION_OVER if over else SESSION_RESTARTS))
