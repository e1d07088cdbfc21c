"""Experimenter accounts, login sessions and the login attempts used for rate limiting."""

from __future__ import annotations

import time
from datetime import UTC, datetime, timedelta

import pytest

from app import storage

T0 = datetime(2026, 5, 4, 10, 0, tzinfo=UTC)


@pytest.fixture
def admin(session):
    return storage.create_admin(session, username="anna", password="correct horse battery")


def test_passwords_are_argon2_hashes(admin):
    assert admin.password_hash.startswith("$argon2id$")
    assert "correct horse" not in admin.password_hash


def test_authentication(session, admin):
    assert storage.authenticate_admin(session, username="anna",
                                      password="correct horse battery").id == admin.id
    assert storage.authenticate_admin(session, username="anna", password="wrong password") is None
    assert storage.authenticate_admin(session, username="bob", password="whatever1") is None


def test_an_unknown_user_name_costs_as_much_as_a_wrong_password(session, admin):
    """Timing does not tell which user names exist (an argon2 check runs either way)."""
    def seconds(username: str) -> float:
        start = time.perf_counter()
        for _ in range(3):
            storage.authenticate_admin(session, username=username, password="wrong password")
        return time.perf_counter() - start

    seconds("nobody")  # warm up (the dummy hash is made once)
    wrong, unknown = seconds("anna"), seconds("nobody")
    assert unknown > 0.3 * wrong


def test_admin_rules(session, admin):
    with pytest.raises(storage.ConflictError, match="an admin named 'anna' exists already"):
        storage.create_admin(session, username="anna", password="another password")
    with pytest.raises(storage.InvalidValueError, match="at least 8 characters"):
        storage.create_admin(session, username="bob", password="short")


def test_ensure_admin_creates_then_follows_the_configured_password(session):
    first = storage.ensure_admin(session, username="admin", password="first password")
    again = storage.ensure_admin(session, username="admin", password="second password")
    assert again.id == first.id
    assert storage.authenticate_admin(session, username="admin", password="first password") is None
    assert storage.authenticate_admin(session, username="admin", password="second password")


def test_a_password_change_ends_the_login_sessions_and_the_same_password_keeps_them(session):
    admin = storage.ensure_admin(session, username="admin", password="first password")
    other = storage.create_admin(session, username="colleague", password="their password")
    _, old = storage.create_login_session(session, admin_id=admin.id)
    _, theirs = storage.create_login_session(session, admin_id=other.id)
    storage.ensure_admin(session, username="admin", password="first password")  # a restart, no change
    assert storage.admin_by_session_token(session, token=old).id == admin.id
    storage.ensure_admin(session, username="admin", password="second password")
    with pytest.raises(storage.InvalidTokenError, match="ended"):
        storage.admin_by_session_token(session, token=old)
    assert storage.admin_by_session_token(session, token=theirs).id == other.id  # another account's stays
    _, new = storage.create_login_session(session, admin_id=admin.id)
    assert storage.admin_by_session_token(session, token=new).id == admin.id


def test_login_sessions_expire_and_end(session, admin):
    login, token = storage.create_login_session(session, admin_id=admin.id,
                                                lifetime=timedelta(hours=1), now=T0)
    assert login.token_hash == storage.hash_token(token)
    assert storage.admin_by_session_token(session, token=token, now=T0).id == admin.id
    with pytest.raises(storage.InvalidTokenError, match="expired"):
        storage.admin_by_session_token(session, token=token, now=T0 + timedelta(hours=1))
    with pytest.raises(storage.InvalidTokenError, match="unknown login session"):
        storage.admin_by_session_token(session, token="forged", now=T0)
    storage.end_login_session(session, token=token, now=T0 + timedelta(minutes=1))
    with pytest.raises(storage.InvalidTokenError, match="ended"):
        storage.admin_by_session_token(session, token=token, now=T0 + timedelta(minutes=2))


def test_a_disabled_account_loses_its_sessions(session, admin):
    _, token = storage.create_login_session(session, admin_id=admin.id)
    admin.is_active = False
    session.commit()
    with pytest.raises(storage.InvalidTokenError, match="disabled"):
        storage.admin_by_session_token(session, token=token)
    assert storage.authenticate_admin(session, username="anna",
                                      password="correct horse battery") is None


def test_failed_logins_are_counted_by_user_and_by_client(session):
    attempts = [("anna", "10.0.0.1", False), ("anna", "10.0.0.2", False),
                ("bob", "10.0.0.1", False), ("anna", "10.0.0.1", True), ("anna", "10.0.0.1", False)]
    for i, (user, client, ok) in enumerate(attempts):
        storage.record_login_attempt(session, username=user, client=client, succeeded=ok,
                                     at=T0 + timedelta(minutes=i))
    since = T0 + timedelta(seconds=30)
    assert storage.count_failed_logins(session, since=T0, username="anna") == 3
    assert storage.count_failed_logins(session, since=since, username="anna") == 2
    assert storage.count_failed_logins(session, since=T0, client="10.0.0.1") == 3
    assert storage.count_failed_logins(session, since=T0, username="bob",
                                       client="10.0.0.2") == 2
    with pytest.raises(storage.InvalidValueError, match="by username, client or both"):
        storage.count_failed_logins(session, since=T0)


def test_login_attempt_names_are_truncated(session):
    attempt = storage.record_login_attempt(session, username="x" * 500, client="c",
                                           succeeded=False)
    assert len(attempt.username) == 100
