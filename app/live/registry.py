"""The live sessions of a server: one :class:`~app.live.session.LiveSession` per session key.

A key is the server's opaque name for a participant's live session (the web layer
decides who may use it). A second viewer, the experimenter, opens the same
session's viser server through the relay: there is one runtime per key, however
many pages watch it. Thread-safe: building a runtime (about a second: the world
and its meshes) happens outside the lock, so other sessions are not held up, and
two callers asking for the same new key get the same runtime.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable

from app.live.errors import SessionClosedError, TooManySessionsError
from app.live.runtime import SessionRuntime
from app.live.session import LiveSession

log = logging.getLogger(__name__)

RuntimeFactory = Callable[[str], LiveSession]


class LiveSessions:
    """``factory(key)`` builds a runtime (default: ``SessionRuntime(name=key)``, no sink);
    at most ``max_sessions`` live at once."""

    def __init__(self, factory: RuntimeFactory | None = None, max_sessions: int = 16,
                 full_reason: str | None = None) -> None:
        """full_reason: what TooManySessionsError says at the limit (None: the count)."""
        self._factory = factory or (lambda key: SessionRuntime(name=key))
        self.max_sessions, self.full_reason = max_sessions, full_reason
        self._lock = threading.Lock()
        self._sessions: dict[str, LiveSession] = {}
        self._building: dict[str, threading.Event] = {}
        self._closed = False

    def get_or_create(self, key: str) -> LiveSession:
        """The runtime of ``key``, built on first use. TooManySessionsError at the limit,
        SessionClosedError after :meth:`close_all`."""
        while True:
            with self._lock:
                if self._closed:
                    raise SessionClosedError("the live sessions were closed (server shutting down)")
                if key in self._sessions:
                    if getattr(self._sessions[key], "alive", True):
                        return self._sessions[key]
                    log.warning("live session %s had stopped; starting a new one", key[:8])
                    del self._sessions[key]  # its worker died: a fresh one below
                pending = self._building.get(key)
                if pending is None:
                    if len(self._sessions) + len(self._building) >= self.max_sessions:
                        raise TooManySessionsError(self.full_reason or f"{self.max_sessions} live sessions are "
                                                   "running; close one before starting another")
                    pending = self._building[key] = threading.Event()
                    break
            pending.wait()  # another caller is building it: take theirs (or retry if it failed)
        try:
            runtime = self._factory(key)
        except BaseException:
            with self._lock:
                del self._building[key]
            pending.set()
            raise
        with self._lock:
            del self._building[key]
            closed = self._closed
            if not closed:
                self._sessions[key] = runtime
        pending.set()
        if closed:
            runtime.close()
            raise SessionClosedError("the live sessions were closed while this one was starting")
        return runtime

    def get(self, key: str) -> LiveSession | None:
        with self._lock:
            return self._sessions.get(key)

    def port(self, key: str) -> int | tuple[str, int] | None:
        """Where ``key``'s viser server listens, for the viser relay: its loopback port, or
        (host, port) on another machine; None for an unknown key."""
        runtime = self.get(key)
        if runtime is None:
            return None
        return runtime.port if runtime.view_host == "127.0.0.1" else (runtime.view_host, runtime.port)

    def keys(self) -> list[str]:
        with self._lock:
            return list(self._sessions)

    def __contains__(self, key: object) -> bool:
        with self._lock:
            return key in self._sessions

    def __len__(self) -> int:
        with self._lock:
            return len(self._sessions)

    def close(self, key: str) -> bool:
        """Close and forget ``key``'s runtime; False if there was none."""
        with self._lock:
            runtime = self._sessions.pop(key, None)
        if runtime is None:
            return False
        runtime.close()
        return True

    def close_all(self) -> None:
        """Close every runtime; the registry takes no new sessions afterwards."""
        with self._lock:
            self._closed = True
            runtimes = list(self._sessions.values())
            self._sessions.clear()
        for runtime in runtimes:
            try:
                runtime.close()
            except Exception:  # noqa: BLE001 - close the others anyway
                log.exception("closing live session %s failed", runtime.name)
