"""A stored trial played back on a viser server of its own: play, pause, seek, speed.

:class:`ReplayClock` is the playback position as a function of time (pure);
:class:`ReplayPlayer` owns a viser server on a loopback port (reached through the
app's relay, as a live session's view is), a :class:`~app.sim.viewer.stream.SceneStream`
of the task scene posed by :class:`~app.sim.replay.ReplayPoses`, and one thread that,
at the world's 60 Hz, applies the queued commands, finds the sample at the clock's
position and pushes its poses when it changed. Commands only queue (callers are network
handlers); that thread is the only code that touches the poses.
"""

from __future__ import annotations

import math
import queue
import threading
import time
from dataclasses import asdict, dataclass

import viser

from app.sim.replay import ReplayError, ReplayPoses
from app.sim.viewer.stream import SceneStream, hide_gui

TICK_S = 1.0 / 60.0  # the player's period [s]: the samples' rate
SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0)  # the playback rates offered [trial s per wall s]
COMMANDS = ("play", "pause", "seek", "speed")


class ReplayClock:
    """The playback position [s of the trial] over ``0..duration_s``, on a monotonic clock
    passed in as ``now`` [s]. At the end it stops; ``play`` from the end starts over."""

    def __init__(self, duration_s: float) -> None:
        self.duration_s = max(float(duration_s), 0.0)
        self.speed = 1.0
        self.playing = False
        self._at, self._since = 0.0, 0.0  # the position at wall time _since

    def position(self, now: float) -> float:
        t = self._at + (self.speed * (now - self._since) if self.playing else 0.0)
        if t >= self.duration_s and self.playing:
            self._at, self._since, self.playing = self.duration_s, now, False
        return min(max(t, 0.0), self.duration_s)

    def _rebase(self, now: float) -> None:
        self._at, self._since = self.position(now), now

    def play(self, now: float) -> None:
        self._rebase(now)
        if self._at >= self.duration_s:
            self._at = 0.0
        self.playing = self.duration_s > 0

    def pause(self, now: float) -> None:
        self._rebase(now)
        self.playing = False

    def seek(self, t: float, now: float) -> None:
        if not math.isfinite(t):
            raise ReplayError(f"seek: the time must be a finite number of seconds, got {t!r}")
        self._rebase(now)
        self._at = min(max(float(t), 0.0), self.duration_s)

    def set_speed(self, speed: float, now: float) -> None:
        if speed not in SPEEDS:
            raise ReplayError(f"speed: {speed!r} is not one of {', '.join(map(str, SPEEDS))}")
        self._rebase(now)
        self.speed = float(speed)


@dataclass(frozen=True)
class ReplayState:
    """What the replay shows now: clock ``t`` [s], ``playing``, ``speed``, and the sample on
    screen: index ``i``, its time ``sample_t`` [s], joints ``q`` (7,) [rad], ``cup_pos`` (3,)
    [m], ``cup_quat`` (4,) (w, x, y, z) and each finger's estimated joint ``finger`` [m]."""

    t: float
    playing: bool
    speed: float
    duration_s: float
    i: int
    sample_t: float
    q: tuple[float, ...]
    cup_pos: tuple[float, ...]
    cup_quat: tuple[float, ...]
    finger: float

    def as_message(self) -> dict:
        return {"type": "state", **asdict(self)}


class ReplayPlayer:
    """One trial's playback on its own viser server (``port``: its loopback port).
    Start it with :meth:`start`; :meth:`close` stops the thread and the server."""

    def __init__(self, poses: ReplayPoses, *, host: str = "127.0.0.1") -> None:
        self.poses = poses
        self.clock = ReplayClock(poses.track.duration_s)
        self.server = viser.ViserServer(host=host, port=0, verbose=False)
        try:
            hide_gui(self.server)
            self.stream = SceneStream(self.server, poses)
        except BaseException:
            self.server.stop()
            raise
        self._commands: queue.SimpleQueue[tuple[str, float | None]] = queue.SimpleQueue()
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._state = self._snapshot(0.0)
        self._thread = threading.Thread(target=self._run, name="trial-replay", daemon=True)

    @property
    def port(self) -> int:
        return self.server.get_port()

    def start(self) -> ReplayPlayer:
        self._thread.start()
        return self

    def command(self, kind: str, value: float | None = None) -> None:
        """Queue ``play``, ``pause``, ``seek`` (``value``: trial time [s]) or ``speed``
        (``value``: one of :data:`SPEEDS`); a bad one raises :class:`ReplayError` at once."""
        if kind not in COMMANDS:
            raise ReplayError(f"unknown replay command {kind!r}: use one of {', '.join(COMMANDS)}")
        if kind in ("seek", "speed"):
            if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
                raise ReplayError(f"{kind}: needs a finite number, got {value!r}")
            if kind == "speed" and value not in SPEEDS:
                raise ReplayError(f"speed: {value!r} is not one of {', '.join(map(str, SPEEDS))}")
        self._commands.put((kind, value))

    def state(self) -> ReplayState:
        with self._lock:
            return self._state

    def _apply(self, kind: str, value: float | None, now: float) -> None:
        clock = self.clock
        if kind == "play":
            clock.play(now)
        elif kind == "pause":
            clock.pause(now)
        elif kind == "seek":
            clock.seek(float(value), now)  # type: ignore[arg-type]
        else:
            clock.set_speed(float(value), now)  # type: ignore[arg-type]

    def _snapshot(self, t: float) -> ReplayState:
        p, i = self.poses, self.poses.shown or 0
        tr = p.track
        return ReplayState(t=t, playing=self.clock.playing, speed=self.clock.speed, duration_s=tr.duration_s, i=i,
                           sample_t=float(tr.t[i]), q=tuple(map(float, tr.q[i])),
                           cup_pos=tuple(map(float, tr.cup_pos[i])), cup_quat=tuple(map(float, tr.cup_quat[i])),
                           finger=float(p.fingers[i]))

    def tick(self, now: float) -> None:
        """One period: the queued commands, then the sample at the clock's position."""
        while True:
            try:
                kind, value = self._commands.get_nowait()
            except queue.Empty:
                break
            self._apply(kind, value, now)
        t = self.clock.position(now)
        i = self.poses.track.index_at(t)
        if i != self.poses.shown:
            self.poses.show(i)
            self.stream.push()
        state = self._snapshot(t)
        with self._lock:
            self._state = state

    def _run(self) -> None:
        deadline = time.monotonic()
        while not self._stop.is_set():
            self.tick(time.monotonic())
            deadline = max(deadline + TICK_S, time.monotonic() - TICK_S)
            self._stop.wait(max(deadline - time.monotonic(), 0.0))

    def close(self) -> None:
        """Stop the thread and the viser server (its clients are disconnected)."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(5)
        self.server.stop()
