"""Request dependencies as ``Annotated`` aliases: the database session, the admin, the participant."""

from __future__ import annotations

import asyncio
from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, HTTPException, Path, Request, WebSocket, status
from sqlalchemy.orm import Session

from app import storage
from app.context import ServerContext
from app.db.models import AdminUser, Participant

ADMIN_COOKIE = "teleop_admin"


def get_ctx(request: Request) -> ServerContext:
    return request.app.state.ctx


def get_db(request: Request) -> Iterator[Session]:
    with request.app.state.ctx.db.session() as s:
        yield s


CtxDep = Annotated[ServerContext, Depends(get_ctx)]

#: a row id in a path: what the databases can store (a larger number is a 422, not an overflow)
RowId = Annotated[int, Path(ge=1, le=2 ** 63 - 1)]
SessionDep = Annotated[Session, Depends(get_db)]


def admin_token(request: Request) -> str | None:
    """The login token of a request: the session cookie, or ``Authorization: Bearer`` for scripts."""
    auth = request.headers.get("authorization", "")
    if auth.lower().startswith("bearer "):
        return auth[7:].strip() or None
    return request.cookies.get(ADMIN_COOKIE)


def get_current_admin(request: Request, db: SessionDep) -> AdminUser:
    token = admin_token(request)
    if token is None:
        raise HTTPException(status.HTTP_401_UNAUTHORIZED, "log in as the experimenter first",
                            headers={"WWW-Authenticate": "Bearer"})
    try:
        return storage.admin_by_session_token(db, token=token)
    except storage.InvalidTokenError as exc:
        raise HTTPException(status.HTTP_401_UNAUTHORIZED, str(exc),
                            headers={"WWW-Authenticate": "Bearer"}) from None


async def socket_admin_logged_in(websocket: WebSocket) -> bool:
    """Whether a WebSocket handshake carries a valid admin login cookie (the database is read
    in a thread, never on the event loop)."""
    ctx = websocket.app.state.ctx
    token = websocket.cookies.get(ADMIN_COOKIE)

    def check() -> None:
        with ctx.db.session() as s:
            storage.admin_by_session_token(s, token=token or "")

    try:
        await asyncio.to_thread(check)
    except storage.StorageError:
        return False
    return True


#: the lengths a link's token can have (ours are 43 characters); any other is simply not a link
TOKEN_LENGTHS = range(20, 129)


def get_current_participant(db: SessionDep, token: Annotated[str, Path()]) -> Participant:
    """The participant whose link carries ``token``; 404 for any other token, however
    malformed (no hint whether it exists, and every bad link reads the same to a person)."""
    invalid = HTTPException(status.HTTP_404_NOT_FOUND, "this study link is not valid")
    if len(token) not in TOKEN_LENGTHS:
        raise invalid
    try:
        return storage.participant_by_token(db, token=token, allow_withdrawn=True)
    except storage.InvalidTokenError:
        raise invalid from None


CurrentAdmin = Annotated[AdminUser, Depends(get_current_admin)]
CurrentParticipant = Annotated[Participant, Depends(get_current_participant)]
