"""All routes of the API, gathered."""

from __future__ import annotations

from fastapi import APIRouter

from app.api.routes import (
    auth,
    dashboard,
    data,
    demos,
    live,
    meta,
    pages,
    participant,
    protocols,
    replays,
    session_ws,
    studies,
)


def api_router() -> APIRouter:
    router = APIRouter()
    for module in (auth, studies, protocols, live, replays, demos, dashboard, data, participant, session_ws,
                   pages):
        router.include_router(module.router)
    router.include_router(meta.router)
    return router
