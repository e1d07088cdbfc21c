"""The experimenter's trial replays: each a player with a viser server, named by a random key.

A replay is opened for one completed trial (``open``) and lives while the page that
opened it holds its control socket (``/ws/admin/replays/{key}``): the socket's close
closes it (:meth:`ReplayHub.detach`). A replay whose socket never came within
``connect_within_s``, or came and went without closing it, is closed by the watch thread
within a second of that. At most ``max_replays`` run at once; opening one more closes the
oldest. The relay finds a replay's viser port by its key (:meth:`port_of_key`), as it
finds a live session's.
"""

from __future__ import annotations

import logging
import secrets
import threading
import time
from dataclasses import dataclass, field

from app.sim.replay import ReplayPoses, ReplayTrack
from app.sim.viewer.replay import ReplayPlayer
from app.sim.world import World

log = logging.getLogger(__name__)


@dataclass
class Replay:
    """One open replay: its ``key``, the ``trial_id`` it plays, its player, and since when
    [s, time.monotonic()] it has had no control socket (None while one is attached)."""

    key: str
    trial_id: int
    player: ReplayPlayer
    unattended_since: float | None = field(default_factory=time.monotonic)
    sockets: int = 0

    @property
    def view_path(self) -> str:
        return f"/viser/{self.key}/"


class ReplayHub:
    """The open replays of a server (thread-safe)."""

    def __init__(self, *, max_replays: int = 4, connect_within_s: float = 30.0) -> None:
        self.max_replays, self.connect_within_s = max_replays, connect_within_s
        self._replays: dict[str, Replay] = {}
        self._lock = threading.Lock()
        self._world: World | None = None  # the task's start state, built once and only read
        self._stop = threading.Event()
        self._watch = threading.Thread(target=self._watch_loop, name="replay-watch", daemon=True)
        self._watch.start()

    def _start_world(self) -> World:
        with self._lock:
            if self._world is None:
                self._world = World()
            return self._world

    def open(self, trial_id: int, track: ReplayTrack) -> Replay:
        """A new replay of ``track`` (a second or so: the scene's meshes go to a new viser server)."""
        player = ReplayPlayer(ReplayPoses(track, self._start_world())).start()
        replay = Replay(key=secrets.token_hex(16), trial_id=trial_id, player=player)
        with self._lock:
            self._replays[replay.key] = replay
            oldest = list(self._replays.values())[:-self.max_replays] if len(self._replays) > self.max_replays else []
        for old in oldest:
            log.info("replay of trial %s closed: %d replays are open at most", old.trial_id, self.max_replays)
            self.close(old.key)
        return replay

    def get(self, key: str) -> Replay | None:
        with self._lock:
            return self._replays.get(key)

    def port_of_key(self, key: str) -> int | None:
        """The loopback viser port of a replay (for the relay); None if unknown."""
        replay = self.get(key)
        return None if replay is None else replay.player.port

    def attach(self, key: str) -> Replay | None:
        """A control socket for ``key`` opened (None: no such replay)."""
        with self._lock:
            replay = self._replays.get(key)
            if replay is not None:
                replay.sockets += 1
                replay.unattended_since = None
            return replay

    def detach(self, key: str) -> None:
        """The control socket closed: the page left, so the replay closes."""
        with self._lock:
            replay = self._replays.get(key)
            if replay is not None:
                replay.sockets -= 1
                last = replay.sockets <= 0
        if replay is not None and last:
            self.close(key)

    def close(self, key: str) -> bool:
        """Stop the replay's player and viser server; False if it was not open."""
        with self._lock:
            replay = self._replays.pop(key, None)
        if replay is None:
            return False
        replay.player.close()
        return True

    @property
    def open_keys(self) -> list[str]:
        with self._lock:
            return list(self._replays)

    def _watch_loop(self) -> None:
        while not self._stop.wait(1.0):
            now = time.monotonic()
            with self._lock:
                stale = [r.key for r in self._replays.values()
                         if r.unattended_since is not None and now - r.unattended_since > self.connect_within_s]
            for key in stale:
                log.info("replay %s closed: no page opened its controls", key[:6])
                self.close(key)

    def close_all(self) -> None:
        """Close every replay and stop the watch thread (the server is stopping)."""
        self._stop.set()
        for key in self.open_keys:
            self.close(key)
