"""Demonstrations recorded by the experimenter: drive the world with mode switching,
keep each recording as a trajectory, save them as a demonstration file that
``teleop-study train`` takes (the same format as ``demos generate``).

The recording runs in a live session of its own (a viser view, the same input
protocol as a participant's page); its samples go to memory, not to the study's
tables. One recorder per server: demonstrations are made by one person at a time.
"""

from __future__ import annotations

import builtins
import re
import secrets
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from app.sample import Sample
from app.sim.demo_file import Trajectory, read_demo_file, write_demo_file

MAX_RECORDING_S = 600.0  # one recording may last up to 10 minutes
RECORD_HZ = 15.0  # kept in the file, as the scripted demonstrations
NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$")


class DemoError(ValueError):
    """A recording or demonstration-file request that cannot be done; the message says why."""


def check_name(name: str, what: str = "name") -> str:
    if not isinstance(name, str) or not NAME.match(name):
        raise DemoError(f"{what} {name!r}: use 1 to 64 letters, digits, '-' or '_' (starting with a letter "
                        "or digit)")
    return name


@dataclass
class RecordingSink:
    """Keeps the joint positions, gripper opening and time of the running recording."""

    q: list[np.ndarray] = field(default_factory=list)
    gripper: list[float] = field(default_factory=list)
    t: list[float] = field(default_factory=list)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def append(self, trial_id: int, sample: Sample) -> None:  # the loop thread: no I/O
        with self.lock:
            self.q.append(np.asarray(sample.q))
            self.gripper.append(float(sample.gripper_m or 0.0))
            self.t.append(float(sample.t))

    def take(self, events: dict[str, float | None], control_hz: float) -> Trajectory | None:
        """The recording so far at :data:`RECORD_HZ` (None if too short), and clear it."""
        with self.lock:
            q, g, t = np.array(self.q), np.array(self.gripper), np.array(self.t)
            self.q, self.gripper, self.t = [], [], []
        every = max(1, round(control_hz / RECORD_HZ))
        if len(t) < 2 * every:
            return None
        return Trajectory(q, g, t, dict(events)).every(every)


class DemoStore:
    """Demonstration files in ``folder`` (``NAME.npz``)."""

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)

    def path(self, name: str) -> Path:
        return self.folder / f"{check_name(name)}.npz"

    def list(self) -> list[dict[str, Any]]:
        out: list[dict[str, Any]] = []
        for p in sorted(self.folder.glob("*.npz")):
            try:
                trajs, period = read_demo_file(p)
            except Exception as exc:  # noqa: BLE001 - shown to the experimenter, not fatal
                out.append({"name": p.stem, "error": str(exc)})
                continue
            out.append({"name": p.stem, "trajectories": len(trajs), "samples": sum(len(t.time_s) for t in trajs),
                        "sample_period_s": period, "complete": sum(t.complete for t in trajs)})
        return out

    def save(self, name: str, trajectories: builtins.list[Trajectory], append: bool = True) -> Path:
        """Write ``trajectories`` to ``name`` (after those already there, if ``append``)."""
        path = self.path(name)
        if not trajectories:
            raise DemoError("no recordings to save: record at least one demonstration first")
        earlier = read_demo_file(path)[0] if append and path.exists() else []
        return write_demo_file(path, earlier + trajectories, 1.0 / RECORD_HZ,
                               source="recorded by the experimenter with mode switching")


def summary(traj: Trajectory) -> dict[str, Any]:
    """What the experimenter sees of a recording: samples, duration [s], subtask times [s] or None,
    and whether every subtask was done."""
    return {"samples": len(traj.time_s), "duration_s": float(traj.time_s[-1]), "events": dict(traj.events),
            "complete": bool(traj.complete)}


class DemoSession:
    """The experimenter's recording session: a live runtime under mode switching whose
    "trials" are recordings; each finished one becomes a pending trajectory."""

    def __init__(self, live, store: DemoStore) -> None:
        from app.live.conditions import Condition
        from app.live.runtime import SessionRuntime

        self.live, self.store = live, store
        self.sink = RecordingSink()
        self.pending: list[Trajectory] = []
        self._ended = threading.Condition()
        self._recording_id = 0
        self._condition = Condition.mode_switching()
        self.key = "demo" + secrets.token_hex(14)
        live.builders[self.key] = lambda: SessionRuntime(sink=self.sink, on_trial_end=self._on_end,
                                                          controllers=live.conditions.factory, name="demo",
                                                          config=live.runtime_config)  # the lab's arm too

    @property
    def runtime(self):
        return self.live.sessions.get_or_create(self.key)

    def _on_end(self, summary) -> None:  # the loop thread
        traj = self.sink.take(summary.subtasks, 1.0 / self.runtime.world.dt)
        with self._ended:
            if traj is not None:
                self.pending.append(traj)
            self._ended.notify_all()

    def start(self) -> None:
        """Start a recording (the scene resets, as at a trial's start)."""
        self._recording_id += 1
        self.sink.take({}, 60.0)  # drop anything left from before
        self.runtime.start_trial(self._recording_id, MAX_RECORDING_S, self._condition).result(timeout=5.0)

    def stop(self) -> Trajectory | None:
        """End the recording; returns its trajectory (None if it was too short to keep)."""
        before = len(self.pending)
        self.runtime.abort().result(timeout=5.0)  # not under the lock: the loop takes it to report
        with self._ended:
            self._ended.wait_for(lambda: len(self.pending) > before, timeout=2.0)
            return self.pending[-1] if len(self.pending) > before else None

    def discard(self) -> None:
        self.pending.clear()

    def close(self) -> None:
        """End the runtime and free its slot; the pending recordings are dropped."""
        self.pending.clear()
        self.live.builders.pop(self.key, None)
        self.live.sessions.close(self.key)

    def save(self, name: str) -> Path:
        path = self.store.save(name, list(self.pending))
        self.pending.clear()
        return path

    def status(self) -> dict:
        """key, view, pending (count), pending_complete, recordings (a :func:`summary` of each
        pending one, oldest first) and live (the runtime's status)."""
        pending = list(self.pending)
        return {"key": self.key, "view": f"/viser/{self.key}/", "pending": len(pending),
                "pending_complete": sum(t.complete for t in pending),
                "recordings": [summary(t) for t in pending], "live": self.runtime.status()}
