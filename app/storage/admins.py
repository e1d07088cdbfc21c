"""Experimenter accounts (argon2 passwords), login sessions (hashed tokens) and login attempts.

Rate limiting is the caller's policy: :func:`count_failed_logins` tells how
many attempts failed for a user name or a client address since a time.

A password change ends every login session of the account: whoever logged in with
the old password (a colleague who left, a stolen cookie) is logged out.
"""

from __future__ import annotations

from datetime import datetime, timedelta
from functools import cache

from argon2 import PasswordHasher
from argon2.exceptions import InvalidHashError, VerificationError
from sqlalchemy import func, select, update
from sqlalchemy.orm import Session

from app.db.models import AdminUser, LoginAttempt, LoginSession
from app.storage._common import aware, committing, get_or_raise, require_text
from app.storage.errors import InvalidTokenError, InvalidValueError
from app.storage.tokens import hash_token, new_token, verify_token

#: how long a dashboard login lasts unless told otherwise
DEFAULT_SESSION_LIFETIME = timedelta(hours=12)

_hasher = PasswordHasher()


@cache
def _dummy_hash() -> str:
    """Verified against when the user name is unknown, so that both cases take as long."""
    return _hasher.hash("not the password of anyone")


def _check_password(password: str) -> str:
    if not isinstance(password, str) or len(password) < 8:
        raise InvalidValueError("an admin password needs at least 8 characters")
    return password


def create_admin(session: Session, *, username: str, password: str) -> AdminUser:
    """A new experimenter account; the password is stored as an argon2 hash.

    Raises :class:`ConflictError` when the user name is taken.
    """
    username = require_text(username, "user name", 100)
    admin = AdminUser(username=username, password_hash=_hasher.hash(_check_password(password)))
    with committing(session, conflict=f"an admin named {username!r} exists already"):
        session.add(admin)
    return admin


def ensure_admin(session: Session, *, username: str, password: str) -> AdminUser:
    """The account ``username`` with this password: created, or its password replaced.

    For the server's start, from the configured ``ADMIN_PASSWORD``. A replaced password
    ends the account's login sessions, in the same commit.
    """
    admin = session.scalars(select(AdminUser).where(AdminUser.username == username)).one_or_none()
    if admin is None:
        return create_admin(session, username=username, password=password)
    if not _verifies(admin.password_hash, password):
        with committing(session):
            admin.password_hash = _hasher.hash(_check_password(password))
            session.execute(update(LoginSession).where(
                LoginSession.admin_id == admin.id, LoginSession.ended_at.is_(None)).values(ended_at=aware(None)))
    return admin


def authenticate_admin(session: Session, *, username: str, password: str) -> AdminUser | None:
    """The active account whose user name and password these are, else None.

    Takes about as long for an unknown user name as for a wrong password.
    Rehashes the password when the argon2 parameters have changed.
    """
    admin = session.scalars(select(AdminUser).where(AdminUser.username == username)).one_or_none()
    if admin is None:
        _verifies(_dummy_hash(), password)
        return None
    if not _verifies(admin.password_hash, password) or not admin.is_active:
        return None
    if _hasher.check_needs_rehash(admin.password_hash):
        with committing(session):
            admin.password_hash = _hasher.hash(password)
    return admin


def _verifies(password_hash: str, password: str) -> bool:
    try:
        return _hasher.verify(password_hash, password)
    except (VerificationError, InvalidHashError):
        return False


def create_login_session(session: Session, *, admin_id: int,
                         lifetime: timedelta = DEFAULT_SESSION_LIFETIME,
                         now: datetime | None = None) -> tuple[LoginSession, str]:
    """A login session for the admin; returns it and its token (for the cookie; stored hashed)."""
    get_or_raise(session, AdminUser, admin_id, "admin")
    if lifetime <= timedelta(0):
        raise InvalidValueError(f"a login session must last a positive time, not {lifetime}")
    now = aware(now)
    token = new_token()
    login = LoginSession(admin_id=admin_id, token_hash=hash_token(token), created_at=now,
                         expires_at=now + lifetime)
    with committing(session):
        session.add(login)
    return login, token


def admin_by_session_token(session: Session, *, token: str,
                           now: datetime | None = None) -> AdminUser:
    """The admin logged in with ``token``.

    Raises :class:`InvalidTokenError` for an unknown, ended or expired session,
    or a disabled account.
    """
    login = _login_by_token(session, token)
    now = aware(now)
    if login.ended_at is not None:
        raise InvalidTokenError("this login session has ended; log in again")
    if login.expires_at <= now:
        raise InvalidTokenError("this login session has expired; log in again")
    admin = get_or_raise(session, AdminUser, login.admin_id, "admin")
    if not admin.is_active:
        raise InvalidTokenError(f"the account {admin.username!r} is disabled")
    return admin


def end_login_session(session: Session, *, token: str, now: datetime | None = None) -> None:
    """Log out: the session's token stops working."""
    login = _login_by_token(session, token)
    if login.ended_at is None:
        with committing(session):
            login.ended_at = aware(now)


def _login_by_token(session: Session, token: str) -> LoginSession:
    if not isinstance(token, str) or not token:
        raise InvalidTokenError("not logged in (no session token)")
    login = session.scalars(
        select(LoginSession).where(LoginSession.token_hash == hash_token(token))).one_or_none()
    if login is None or not verify_token(token, login.token_hash):
        raise InvalidTokenError("unknown login session; log in again")
    return login


def record_login_attempt(session: Session, *, username: str, client: str, succeeded: bool,
                         at: datetime | None = None) -> LoginAttempt:
    """Record one login attempt (the user name as typed, truncated to 100 characters)."""
    attempt = LoginAttempt(username=str(username)[:100], client=str(client)[:64],
                           succeeded=bool(succeeded), attempted_at=aware(at))
    with committing(session):
        session.add(attempt)
    return attempt


def count_failed_logins(session: Session, *, since: datetime, username: str | None = None,
                        client: str | None = None) -> int:
    """Failed attempts since ``since`` for a user name and/or a client address (both: either)."""
    if username is None and client is None:
        raise InvalidValueError("count failed logins by username, client or both")
    query = select(func.count()).select_from(LoginAttempt).where(
        LoginAttempt.attempted_at >= aware(since, "since"), LoginAttempt.succeeded.is_(False))
    if username is not None and client is not None:
        query = query.where((LoginAttempt.username == username) | (LoginAttempt.client == client))
    elif username is not None:
        query = query.where(LoginAttempt.username == username)
    else:
        query = query.where(LoginAttempt.client == client)
    return session.scalar(query) or 0
