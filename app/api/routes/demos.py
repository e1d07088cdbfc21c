"""Demonstrations and maps for the experimenter: record with mode switching, save, train, audit."""

from __future__ import annotations

import asyncio
import json
from typing import Literal

from fastapi import APIRouter, HTTPException, WebSocket
from pydantic import Field

from app.api.deps import CtxDep, CurrentAdmin, socket_admin_logged_in
from app.api.live_socket import close_quietly, serve_live_socket
from app.api.schemas import Strict
from app.services.demos import DemoError, DemoSession, check_name, summary

router = APIRouter(tags=["admin: demonstrations and maps"])


class SaveIn(Strict):
    name: str = Field(min_length=1, max_length=64)


class TrainIn(Strict):
    demos: str = Field(min_length=1, max_length=64, description="a saved demonstration file (its name)")
    variant: Literal["scl", "ae", "ae_loss", "noah", "noah_loss"]
    name: str = Field(min_length=1, max_length=64, description="folder name of the new map under maps/")
    epochs: int = Field(500, ge=1, le=5000)


def demo_session(ctx) -> DemoSession:
    if ctx.demos is None:
        ctx.demos = DemoSession(ctx.live, ctx.demo_store)
    return ctx.demos


def trajectory_summary(traj) -> dict | None:
    return None if traj is None else summary(traj)


@router.get("/api/admin/demos")
def list_demos(ctx: CtxDep, _: CurrentAdmin) -> dict:
    """Saved demonstration files, and the recording session if one is open."""
    return {"files": ctx.demo_store.list(), "session": None if ctx.demos is None else ctx.demos.status()}


@router.post("/api/admin/demos/session")
def open_session(ctx: CtxDep, _: CurrentAdmin) -> dict:
    """Open (or return) the recording session: a live view and an input socket of its own."""
    session = demo_session(ctx)
    session.runtime  # noqa: B018 - builds it now, so its view exists
    return {**session.status(), "socket": f"/ws/demo/{session.key}"}


@router.post("/api/admin/demos/session/close", status_code=204)
def close_session(ctx: CtxDep, _: CurrentAdmin) -> None:
    """Close the recording session and end its runtime; recordings not saved are dropped."""
    if ctx.demos is None:
        raise HTTPException(404, "no recording session is open")
    session, ctx.demos = ctx.demos, None
    session.close()


@router.post("/api/admin/demos/record/{action}")
def record(action: Literal["start", "stop", "discard"], ctx: CtxDep, _: CurrentAdmin) -> dict:
    """Start a recording, stop it (it joins the pending recordings), or discard the pending ones."""
    session = demo_session(ctx)
    if action == "start":
        session.start()
        return session.status()
    if action == "stop":
        recording = trajectory_summary(session.stop())
        return {**session.status(), "recording": recording}
    session.discard()
    return session.status()


@router.post("/api/admin/demos/session/recover")
def recover_robot(ctx: CtxDep, _: CurrentAdmin) -> dict:
    """Clear the robot's error (a reflex, a lost connection) in the recording session, once the
    experimenter has seen to the arm (409: no error stands, or the robot refused)."""
    session = demo_session(ctx)
    session.runtime.recover().result(timeout=10.0)
    return session.status()


@router.post("/api/admin/demos/save")
def save(body: SaveIn, ctx: CtxDep, _: CurrentAdmin) -> dict:
    """Save the pending recordings to a demonstration file (added after those already in it)."""
    path = demo_session(ctx).save(check_name(body.name))
    return {"file": path.name, "files": ctx.demo_store.list()}


@router.get("/api/admin/maps")
def list_maps(ctx: CtxDep, _: CurrentAdmin) -> dict:
    """The map folders under the map root's ``maps/`` (what a protocol can reference)."""
    root = ctx.settings.map_root / "maps"
    maps = []
    for meta_file in sorted(root.glob("*/map.json")):
        meta = json.loads(meta_file.read_text())
        maps.append({"reference": f"maps/{meta_file.parent.name}", "variant": meta.get("variant"),
                     "epochs": (meta.get("training") or {}).get("epochs"),
                     "validation_mse": (meta.get("scores") or {}).get("validation_mse")})
    return {"maps": maps, "jobs": [j.as_dict() for j in ctx.jobs.list()]}


@router.post("/api/admin/maps/train", status_code=202)
def train(body: TrainIn, ctx: CtxDep, _: CurrentAdmin) -> dict:
    """Train a map from a saved demonstration file in the background; poll the job for progress."""
    data = ctx.demo_store.path(body.demos)
    if not data.exists():
        raise HTTPException(404, f"no demonstration file {body.demos!r}; saved files: "
                                 f"{', '.join(f['name'] for f in ctx.demo_store.list()) or 'none'}")
    out = ctx.settings.map_root / "maps" / check_name(body.name, "map name")
    if out.exists():
        raise HTTPException(409, f"a map named {body.name!r} exists already; choose another name")
    return ctx.jobs.submit(data=data, variant=body.variant, out=out, epochs=body.epochs).as_dict()


@router.get("/api/admin/maps/jobs/{job_id}")
def job(job_id: str, ctx: CtxDep, _: CurrentAdmin) -> dict:
    found = ctx.jobs.get(job_id)
    if found is None:
        raise HTTPException(404, f"no training job {job_id!r}")
    return found.as_dict()


@router.websocket("/ws/demo/{key}")
async def demo_socket(websocket: WebSocket, key: str) -> None:
    """The experimenter's stick for the recording session (the participant's message format)."""
    ctx = websocket.app.state.ctx
    if not await socket_admin_logged_in(websocket):
        await websocket.close(code=4401, reason="log in as the experimenter first")
        return
    if ctx.demos is None or ctx.demos.key != key:
        await websocket.close(code=4404, reason="no such recording session")
        return
    await websocket.accept()
    runtime = await asyncio.to_thread(lambda: ctx.demos.runtime)
    if await serve_live_socket(websocket, runtime, runtime.open_input()) == "session_ended":
        await close_quietly(websocket, 4409, "the recording session has ended")


__all__ = ["router", "DemoError"]
