"""Experimenter login and logout (a session cookie; ``Authorization: Bearer`` works too)."""

from __future__ import annotations

from datetime import datetime, timedelta, timezone

from fastapi import APIRouter, HTTPException, Request, Response, status

from app import storage
from app.api.deps import ADMIN_COOKIE, CurrentAdmin, SessionDep, admin_token
from app.api.schemas import AdminOut, LoginIn

router = APIRouter(prefix="/api/admin", tags=["admin: login"])

#: failed logins allowed per user name or client address in the window before refusing
MAX_FAILED_LOGINS = 5
FAILED_LOGIN_WINDOW = timedelta(minutes=15)


def client_of(request: Request) -> str:
    return request.client.host if request.client else "unknown"


@router.post("/login", response_model=AdminOut)
def login(body: LoginIn, request: Request, response: Response, db: SessionDep) -> AdminOut:
    """Log in; sets an HttpOnly session cookie and returns the account. Rate-limited per
    user name and per client address."""
    client = client_of(request)
    since = datetime.now(timezone.utc) - FAILED_LOGIN_WINDOW
    if storage.count_failed_logins(db, since=since, username=body.username, client=client) >= MAX_FAILED_LOGINS:
        raise HTTPException(status.HTTP_429_TOO_MANY_REQUESTS,
                            f"too many failed logins; try again in {FAILED_LOGIN_WINDOW.seconds // 60} minutes",
                            headers={"Retry-After": str(FAILED_LOGIN_WINDOW.seconds)})
    admin = storage.authenticate_admin(db, username=body.username, password=body.password)
    storage.record_login_attempt(db, username=body.username, client=client, succeeded=admin is not None)
    if admin is None:
        raise HTTPException(status.HTTP_401_UNAUTHORIZED, "wrong user name or password")
    login_session, token = storage.create_login_session(db, admin_id=admin.id)
    response.set_cookie(ADMIN_COOKIE, token, httponly=True, samesite="strict",
                        secure=request.url.scheme == "https", path="/",
                        max_age=int((login_session.expires_at - login_session.created_at).total_seconds()))
    response.headers["X-Session-Token"] = token  # for scripts that use the Bearer header
    return AdminOut(username=admin.username)


@router.post("/logout", status_code=204)
def logout(request: Request, response: Response, db: SessionDep, admin: CurrentAdmin) -> None:
    token = admin_token(request)
    if token is not None:
        storage.end_login_session(db, token=token)
    response.delete_cookie(ADMIN_COOKIE, path="/")


@router.get("/me", response_model=AdminOut)
def me(admin: CurrentAdmin) -> AdminOut:
    return AdminOut(username=admin.username)
