"""The registry of live sessions: one runtime per key however many ask, thread-safe
creation, the port lookup the relay uses, closing one or all, and the session limit."""

from __future__ import annotations

import threading
import time
from collections.abc import Set as AbstractSet
from concurrent.futures import ThreadPoolExecutor

import pytest

from app.live import LiveSessions, SessionClosedError, TooManySessionsError


class FakeRuntime:
    """Stands in for a SessionRuntime (building a real one takes a second)."""

    def __init__(self, key: str, port: int) -> None:
        self.name, self.port, self.closed = key, port, False
        self.view_host = "127.0.0.1"  # its viser server on this machine

    def close(self) -> None:
        self.closed = True


class Factory:
    def __init__(self, delay: float = 0.0, fail: AbstractSet[str] = frozenset()) -> None:
        self.delay, self.fail = delay, set(fail)
        self.built: list[FakeRuntime] = []
        self._lock = threading.Lock()

    def __call__(self, key: str) -> FakeRuntime:
        time.sleep(self.delay)
        if key in self.fail:
            self.fail.discard(key)
            raise RuntimeError(f"cannot build {key}")
        with self._lock:
            runtime = FakeRuntime(key, 40000 + len(self.built))
            self.built.append(runtime)
        return runtime


def test_one_runtime_per_key_even_when_many_ask_at_once():
    factory = Factory(delay=0.2)
    sessions = LiveSessions(factory)
    with ThreadPoolExecutor(8) as pool:
        got = list(pool.map(sessions.get_or_create, ["a"] * 6 + ["b"] * 2))
    assert len(factory.built) == 2 and len({id(r) for r in got[:6]}) == 1 and got[6] is got[7]
    assert sessions.get("a") is got[0] and sessions.get("zzz") is None
    assert sessions.port("a") == got[0].port and sessions.port("zzz") is None
    assert sorted(sessions.keys()) == ["a", "b"] and len(sessions) == 2 and "a" in sessions


def test_building_one_session_does_not_hold_up_the_others():
    factory = Factory(delay=0.5)
    sessions = LiveSessions(factory)
    sessions.get_or_create("ready")
    slow = threading.Thread(target=sessions.get_or_create, args=("slow",))
    slow.start()
    time.sleep(0.05)
    began = time.monotonic()
    assert sessions.get("ready") is not None and sessions.port("slow") is None
    assert time.monotonic() - began < 0.25  # the slow build holds 0.5 s
    slow.join()


def test_a_failed_build_is_reported_and_can_be_retried():
    sessions = LiveSessions(Factory(fail={"x"}))
    with pytest.raises(RuntimeError, match="cannot build x"):
        sessions.get_or_create("x")
    assert "x" not in sessions
    assert sessions.get_or_create("x").name == "x"


def test_close_one_and_close_all():
    sessions = LiveSessions(Factory())
    a, b = sessions.get_or_create("a"), sessions.get_or_create("b")
    assert sessions.close("a") and a.closed and sessions.port("a") is None
    assert not sessions.close("a")
    sessions.close_all()
    assert b.closed and len(sessions) == 0
    with pytest.raises(SessionClosedError, match="the live sessions were closed"):
        sessions.get_or_create("c")


def test_the_session_limit():
    sessions = LiveSessions(Factory(), max_sessions=2)
    sessions.get_or_create("a")
    sessions.get_or_create("b")
    with pytest.raises(TooManySessionsError, match="2 live sessions are running; close one before starting another"):
        sessions.get_or_create("c")
    sessions.close("a")
    assert sessions.get_or_create("c").name == "c"
