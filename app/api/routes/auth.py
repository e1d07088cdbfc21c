"""Experimenter login and logout (a session cookie; ``Authorization: Bearer`` works too).

Failed logins slow down later ones per client address and per user name
(:mod:`app.services.login_throttle`); the client address is the connection's, or the
``X-Forwarded-For`` of a proxy named in ``TELEOP_STUDY_TRUSTED_PROXIES`` (uvicorn
rewrites it before the app sees the request, see :mod:`app.cli.serve`).
"""

from __future__ import annotations

import asyncio
import math

from fastapi import APIRouter, HTTPException, Request, Response, status
from starlette.concurrency import run_in_threadpool

from app import storage
from app.api.deps import ADMIN_COOKIE, CtxDep, CurrentAdmin, SessionDep, admin_token
from app.api.schemas import AdminOut, LoginIn
from app.db import Database

router = APIRouter(prefix="/api/admin", tags=["admin: login"])


def client_of(request: Request) -> str:
    return request.client.host if request.client else "unknown"


def check_password(db: Database, *, username: str, password: str, client: str) -> tuple[str, str, int] | None:
    """(user name, new login token, its lifetime [s]) if the password is right, else None;
    the attempt is recorded either way. Blocking: argon2 and the database."""
    with db.session() as s:
        admin = storage.authenticate_admin(s, username=username, password=password)
        storage.record_login_attempt(s, username=username, client=client, succeeded=admin is not None)
        if admin is None:
            return None
        login_session, token = storage.create_login_session(s, admin_id=admin.id)
        lifetime_s = int((login_session.expires_at - login_session.created_at).total_seconds())
        return admin.username, token, lifetime_s


@router.post("/login", response_model=AdminOut)
async def login(body: LoginIn, request: Request, response: Response, ctx: CtxDep) -> AdminOut:
    """Log in; sets an HttpOnly session cookie and returns the account. After a few failed
    logins an address must wait (429 with ``Retry-After``, growing to 15 minutes) and
    attempts on the same user name from anywhere are slowed (by at most 3 s)."""
    client = client_of(request)
    admission = ctx.login_throttle.admit(client, body.username)
    if admission.refused:
        wait_s = math.ceil(admission.wait_s)
        raise HTTPException(status.HTTP_429_TOO_MANY_REQUESTS,
                            f"too many failed logins from this address; try again in {wait_s} s",
                            headers={"Retry-After": str(wait_s)})
    await asyncio.sleep(admission.hold_s)  # holds no thread: a flood of held attempts costs little
    checked = await run_in_threadpool(check_password, ctx.db, username=body.username,
                                      password=body.password, client=client)
    if checked is None:
        ctx.login_throttle.failed(client, body.username)
        raise HTTPException(status.HTTP_401_UNAUTHORIZED, "wrong user name or password")
    ctx.login_throttle.succeeded(client, body.username)
    username, token, lifetime_s = checked
    response.set_cookie(ADMIN_COOKIE, token, httponly=True, samesite="strict",
                        secure=request.url.scheme == "https", path="/", max_age=lifetime_s)
    response.headers["X-Session-Token"] = token  # for scripts that use the Bearer header
    return AdminOut(username=username)


@router.post("/logout", status_code=204)
def logout(request: Request, response: Response, db: SessionDep, admin: CurrentAdmin) -> None:
    token = admin_token(request)
    if token is not None:
        storage.end_login_session(db, token=token)
    response.delete_cookie(ADMIN_COOKIE, path="/")


@router.get("/me", response_model=AdminOut)
def me(admin: CurrentAdmin) -> AdminOut:
    return AdminOut(username=admin.username)
