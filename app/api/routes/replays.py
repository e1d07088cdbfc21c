"""The experimenter's replay of a completed trial: its stored samples in the 3-D view.

``POST /api/admin/trials/{id}/replay`` opens a replay (a viser server of its own posed from
the trial's samples, :mod:`app.services.replays`) and returns its view's path, its control
socket's path and the trial's timeline (stick input and subtask times). The page then
holds ``/ws/admin/replays/{key}``: it sends ``{"type": "play"|"pause"}``,
``{"type": "seek", "t": s}`` and ``{"type": "speed", "speed": x}``, and receives the
replay's ``state`` (``ReplayState``) about 15 times a second and after each command. The
socket's close (the page left) closes the replay; ``DELETE /api/admin/replays/{key}``
closes it at once.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
from typing import Any

from fastapi import APIRouter, WebSocket
from starlette.websockets import WebSocketDisconnect

from app import storage
from app.api.deps import CtxDep, CurrentAdmin, RowId, SessionDep, socket_admin_logged_in
from app.api.routes.studies import trial_out
from app.api.schemas import ReplayOut, ReplayTimeline
from app.db.enums import TrialStatus
from app.sim.replay import ReplayError, ReplayTrack
from study_protocol import SUBTASKS

router = APIRouter(tags=["admin: replays"])

STATE_EVERY_S = 1 / 15  # how often the control socket sends the replay's state [s]
MAX_MESSAGE = 256  # bytes of a control message


def _rounded(values, digits: int) -> list[float]:
    return [round(float(v), digits) for v in values]


@router.post("/api/admin/trials/{trial_id}/replay", response_model=ReplayOut, status_code=201)
def open_replay(trial_id: RowId, ctx: CtxDep, db: SessionDep, _: CurrentAdmin) -> ReplayOut:
    """Open a replay of a completed trial from its stored samples (409: not completed, or
    no samples stored)."""
    trial = storage.get_trial(db, trial_id=trial_id)
    if trial.status != TrialStatus.completed:
        raise storage.ConflictError(f"trial {trial_id} is {trial.status.value}: only a completed trial can be "
                                    "replayed")
    track = ReplayTrack.from_rows(storage.iter_samples(db, trial_ids=[trial_id]), pour_s=trial.pour_s) \
        if storage.count_samples(db, trial_id=trial_id) else None
    if track is None:
        raise storage.ConflictError(f"trial {trial_id} has no stored samples to replay")
    replay = ctx.replays.open(trial_id, track)
    timeline = ReplayTimeline(t=_rounded(track.t, 4), stick_x=_rounded(track.stick[:, 0], 3),
                              stick_y=_rounded(track.stick[:, 1], 3), buttons=track.buttons.tolist(),
                              flags=track.flags.tolist())
    return ReplayOut(key=replay.key, view=replay.view_path, socket=f"/ws/admin/replays/{replay.key}",
                     trial=trial_out(trial), duration_s=track.duration_s, samples=len(track),
                     subtasks={s.value: getattr(trial, f"{s}_s") for s in SUBTASKS},
                     timeline=timeline)


@router.delete("/api/admin/replays/{key}", status_code=204)
def close_replay(key: str, ctx: CtxDep, _: CurrentAdmin) -> None:
    """Close a replay and its 3-D view now."""
    if not ctx.replays.close(key):
        raise storage.NotFoundError("no open replay has this key (it was closed, or the page left)")


def _command(raw: str) -> tuple[Any, Any]:
    """A control message as (kind, value), JSON values that the player's ``command`` checks;
    ReplayError says what is wrong with it."""
    if len(raw) > MAX_MESSAGE:
        raise ReplayError(f"a replay command is at most {MAX_MESSAGE} bytes")
    try:
        message = json.loads(raw)
    except ValueError as exc:
        raise ReplayError(f"a replay command is a JSON object: {exc}") from None
    if not isinstance(message, dict):
        raise ReplayError("a replay command is a JSON object with a 'type'")
    kind = message.get("type")
    field = {"seek": "t", "speed": "speed"}.get(kind) if isinstance(kind, str) else None
    return kind, (message.get(field) if field else None)


async def close_refused(websocket: WebSocket, code: int, reason: str) -> None:
    """Accept only to close with ``code`` and ``reason`` (a refused handshake carries neither)."""
    await websocket.accept()
    await websocket.close(code=code, reason=reason)


@router.websocket("/ws/admin/replays/{key}")
async def replay_socket(websocket: WebSocket, key: str) -> None:
    """Play, pause, seek and set the speed of a replay; its state comes back."""
    ctx = websocket.app.state.ctx
    if not await socket_admin_logged_in(websocket):
        await close_refused(websocket, 4401, "log in as the experimenter first")
        return
    replay = ctx.replays.attach(key)
    if replay is None:
        await close_refused(websocket, 4404, "no open replay has this key (it was closed, or the page left)")
        return
    try:
        await websocket.accept()
        player = replay.player

        async def send_state() -> None:
            last = None
            while True:
                state = player.state().as_message()
                if state != last:
                    await websocket.send_json(state)
                    last = state
                await asyncio.sleep(STATE_EVERY_S)

        sender = asyncio.create_task(send_state())
        try:
            while True:
                raw = await websocket.receive_text()
                try:
                    player.command(*_command(raw))
                except ReplayError as exc:
                    await websocket.send_json({"type": "error", "message": str(exc)})
        finally:
            sender.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await sender
    except (WebSocketDisconnect, RuntimeError):
        pass
    finally:
        await asyncio.to_thread(ctx.replays.detach, key)
