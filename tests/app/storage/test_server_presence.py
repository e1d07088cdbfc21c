"""A server's presence lock on a real database: held while it runs, seen by another server,
gone when it stops; and a start whose lock is taken fails at once with the reason
instead of waiting for as long as the other server runs."""

from __future__ import annotations

import time

import pytest
from sqlalchemy import create_engine

from app.db.server_presence import ServerPresence


@pytest.fixture
def engine(empty_database_url):
    engine = create_engine(empty_database_url)
    yield engine
    engine.dispose()


def test_a_running_server_is_alive_to_another_until_it_releases(engine):
    first, second = ServerPresence(engine).hold(), ServerPresence(engine).hold()
    try:
        assert second.alive(first.id) and first.alive(second.id)
        first.release()
        assert not second.alive(first.id)
        assert second.alive(second.id) and not second.alive(None)
    finally:
        first.release()
        second.release()


def test_a_start_whose_lock_another_server_holds_fails_at_once_and_says_why(engine):
    running = ServerPresence(engine).hold()
    twin = ServerPresence(engine)
    twin.id = running.id[:8] + "0" * 24  # the same first 32 bits: the same lock
    try:
        started = time.monotonic()
        if engine.dialect.name == "postgresql":
            with pytest.raises(RuntimeError, match="holds the presence lock .*start this server again"):
                twin.hold()
        else:  # a file per whole id: no such collision
            twin.hold()
            assert running.alive(twin.id)
        assert time.monotonic() - started < 5.0
    finally:
        twin.release()
        running.release()
