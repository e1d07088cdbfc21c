"""The project's demonstration file: trajectories of the cup task in one ``.npz``.

Arrays (N samples over D trajectories, concatenated in order):
- ``joint_positions`` (N, 7) rad; ``gripper`` (N,) finger opening, m;
  ``time_s`` (N,) seconds since each trajectory's start;
- ``lengths`` (D,) samples per trajectory; ``sample_period_s`` () seconds;
- ``event_grab_s``, ``event_pour_s``, ``event_dispose_s`` (D,) time of each
  subtask in its trajectory, NaN where it did not happen;
- ``source`` () text, e.g. "scripted seed 0" or "recorded by the experimenter".

``models.data.load_demonstrations`` reads it for training (``teleop-study train``).
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from app.sim.errors import SimError
from study_protocol import SUBTASKS


class DemoFileError(SimError):
    """A demonstration file that cannot be written or read."""


@dataclass
class Trajectory:
    """One demonstration, sampled every ``sample_period_s``."""

    joint_positions: np.ndarray  # (T, 7) rad
    gripper: np.ndarray  # (T,) finger opening, m
    time_s: np.ndarray  # (T,) since the start
    events: dict[str, float | None]  # subtask -> time [s] or None

    @property
    def complete(self) -> bool:
        """All three subtasks happened."""
        return all(self.events.get(s) is not None for s in SUBTASKS)

    def every(self, n: int) -> Trajectory:
        """Every n-th sample (a lower sample rate), events unchanged."""
        return Trajectory(self.joint_positions[::n], self.gripper[::n], self.time_s[::n], dict(self.events))


def write_demo_file(path: str | Path, trajectories: list[Trajectory], sample_period_s: float,
                    source: str) -> Path:
    """Write the trajectories to ``path`` (.npz) atomically: a crash leaves no half file."""
    path = Path(path)
    if path.suffix != ".npz":
        raise DemoFileError(f"{path}: a demonstration file must end in .npz")
    if not trajectories:
        raise DemoFileError(f"{path}: no trajectories to write")
    for i, t in enumerate(trajectories):
        n = len(t.time_s)
        if t.joint_positions.shape != (n, 7) or t.gripper.shape != (n,) or n < 2:
            raise DemoFileError(f"trajectory {i}: expected (T, 7) joints, (T,) gripper and time with T >= 2, "
                                f"got {t.joint_positions.shape}, {t.gripper.shape}, {t.time_s.shape}")
    arrays = {
        "joint_positions": np.concatenate([t.joint_positions for t in trajectories]).astype(np.float64),
        "gripper": np.concatenate([t.gripper for t in trajectories]).astype(np.float64),
        "time_s": np.concatenate([t.time_s for t in trajectories]).astype(np.float64),
        "lengths": np.array([len(t.time_s) for t in trajectories], dtype=np.int64),
        "sample_period_s": np.float64(sample_period_s),
        "source": np.str_(source),
    }
    for s in SUBTASKS:
        arrays[f"event_{s}_s"] = np.array([np.nan if t.events.get(s) is None else t.events[s]
                                           for t in trajectories])
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".npz.part")
    try:
        with os.fdopen(fd, "wb") as f:
            # mypy checks the **dict against allow_pickle: bool too (the names are never that)
            np.savez_compressed(f, **arrays)  # type: ignore[arg-type]
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def read_demo_file(path: str | Path) -> tuple[list[Trajectory], float]:
    """The trajectories of a file written by :func:`write_demo_file`, and its sample period [s]."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            a = {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        raise DemoFileError(f"{path}: not a readable demonstration file ({exc})") from exc
    needed = ("joint_positions", "gripper", "time_s", "lengths", "sample_period_s")
    missing = [k for k in needed if k not in a]
    if missing:
        raise DemoFileError(f"{path}: missing arrays {missing}")
    cuts = np.cumsum(a["lengths"])[:-1]
    parts = [np.split(a[k], cuts) for k in ("joint_positions", "gripper", "time_s")]
    out = []
    for i, (q, g, t) in enumerate(zip(*parts)):
        events: dict[str, float | None] = {}
        for s in SUBTASKS:
            v = a.get(f"event_{s}_s")
            events[s] = None if v is None or np.isnan(v[i]) else float(v[i])
        out.append(Trajectory(q, g, t, events))
    return out, float(a["sample_period_s"])
