"""A stored trial as poses of the task scene: what a replay shows at each sample.

:class:`ReplayTrack` keeps a trial's stored samples as arrays, and :class:`ReplayPoses`
writes sample ``i`` into the task model's ``qpos`` and runs forward kinematics only (no
physics), so a viewer shows the stored joints and cup pose exactly. The fingers and the
contents are not stored; they are estimated, for the picture only.
How: docs/design.md section 3.3 and "app/sim/replay.py".
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from app.sample import FLAG_GRIPPER_CLOSED  # samples' flags bit1: the gripper commanded closed
from app.sim.errors import SimError
from app.sim.world import World

FINGER_OPEN = 0.04  # m, each finger's joint when open
FINGER_SPEED = 0.1  # m/s per finger, about the Panda gripper's
HOLD_DISTANCE = 0.05  # m from the end effector to the cup's axis: the cup is between the fingers


class ReplayError(SimError):
    """Samples that cannot be replayed (empty, wrong shapes, time going back)."""


@dataclass(frozen=True)
class ReplayTrack:
    """A trial's samples as arrays (N samples): ``t`` (N,) [s of the trial's clock],
    ``stick`` (N, 2) in [-1, 1], ``buttons`` (N,) and ``flags`` (N,) bit masks, ``q`` (N, 7)
    [rad], ``ee_pos`` (N, 3) [m], ``cup_pos`` (N, 3) [m], ``cup_quat`` (N, 4) (w, x, y, z);
    ``pour_s``: the trial's pour time [s] or None."""

    t: np.ndarray
    stick: np.ndarray
    buttons: np.ndarray
    flags: np.ndarray
    q: np.ndarray
    ee_pos: np.ndarray
    cup_pos: np.ndarray
    cup_quat: np.ndarray
    pour_s: float | None = None

    def __post_init__(self) -> None:
        n = len(self.t)
        if n == 0:
            raise ReplayError("a replay needs at least one sample; the trial has none")
        shapes = {"t": (n,), "stick": (n, 2), "buttons": (n,), "flags": (n,), "q": (n, 7), "ee_pos": (n, 3),
                  "cup_pos": (n, 3), "cup_quat": (n, 4)}
        for name, shape in shapes.items():
            got = np.shape(getattr(self, name))
            if got != shape:
                raise ReplayError(f"replay samples: {name} has shape {got}, expected {shape}")
        if np.any(np.diff(self.t) < 0):
            at = int(np.flatnonzero(np.diff(self.t) < 0)[0]) + 1
            raise ReplayError(f"replay samples: time goes back at sample {at} ({self.t[at]:.4f} s)")

    @classmethod
    def from_rows(cls, rows: Iterable[Mapping[Any, Any]], pour_s: float | None = None) -> ReplayTrack:
        """From stored sample rows (``app.storage.iter_samples`` mappings, in seq order)."""
        cols: dict[str, list] = {k: [] for k in ("t", "stick", "buttons", "flags", "q", "ee", "cup", "cupq")}
        for r in rows:
            cols["t"].append(r["t"])
            cols["stick"].append((r["stick_x"], r["stick_y"]))
            cols["buttons"].append(r["buttons"])
            cols["flags"].append(r["flags"])
            cols["q"].append(tuple(r[f"q{k}"] for k in range(1, 8)))
            cols["ee"].append((r["ee_x"], r["ee_y"], r["ee_z"]))
            cols["cup"].append((r["cup_x"], r["cup_y"], r["cup_z"]))
            cols["cupq"].append((r["cup_qw"], r["cup_qx"], r["cup_qy"], r["cup_qz"]))
        n = len(cols["t"])

        def arr(key: str, width: int, dtype: type = np.float64) -> np.ndarray:
            return np.asarray(cols[key], dtype=dtype).reshape((n, width) if width else (n,))

        return cls(t=arr("t", 0), stick=arr("stick", 2), buttons=arr("buttons", 0, np.int64),
                   flags=arr("flags", 0, np.int64), q=arr("q", 7), ee_pos=arr("ee", 3), cup_pos=arr("cup", 3),
                   cup_quat=arr("cupq", 4), pour_s=pour_s)

    def __len__(self) -> int:
        return len(self.t)

    @property
    def duration_s(self) -> float:
        return float(self.t[-1])

    def index_at(self, t: float) -> int:
        """The sample shown at trial time ``t`` [s]: the last one at or before it (zero-order hold)."""
        return int(np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.t) - 1))


def finger_track(track: ReplayTrack, cup_radius: float) -> np.ndarray:
    """Each finger's joint position (N,) [m] at every sample, estimated as the module says."""
    closed = (track.flags & FLAG_GRIPPER_CLOSED) != 0
    # the cup's axis point nearest the end effector (the cup's origin is its bottom centre)
    w, x, y, z = track.cup_quat.T
    axis = np.stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)], axis=1)  # (N, 3)
    rel = track.ee_pos - track.cup_pos
    along = np.einsum("ij,ij->i", rel, axis)
    near = np.linalg.norm(rel - along[:, None] * axis, axis=1) < HOLD_DISTANCE
    target = np.where(closed, np.where(near, cup_radius, 0.0), FINGER_OPEN)
    out = np.empty(len(track))
    out[0] = FINGER_OPEN if not closed[0] else target[0]
    dt = np.diff(track.t, prepend=track.t[0])
    for i in range(1, len(track)):
        step = FINGER_SPEED * dt[i]
        out[i] = out[i - 1] + np.clip(target[i] - out[i - 1], -step, step)
    return out


def quat_rotate(quat: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``v`` (K, 3) rotated by the unit quaternion ``quat`` (4,) (w, x, y, z)."""
    out = np.empty_like(v)
    for k in range(len(v)):
        mujoco.mju_rotVecQuat(out[k], v[k], quat)
    return out


class ReplayPoses:
    """The task scene posed from a :class:`ReplayTrack`, one sample at a time.

    ``model`` and ``data`` (the viewer's ``PoseSource``): a fresh world of the task (its
    start state: the contents settled in the cup). :meth:`show` is the only method that
    writes ``data``; call it from one thread.
    """

    def __init__(self, track: ReplayTrack, world: World | None = None) -> None:
        world = world or World()
        self.track = track
        self.model = world.model
        self.data = mujoco.MjData(self.model)
        m, cfg = self.model, world.scene
        self.data.qpos[:] = world.data.qpos
        self._arm = world.arm_qpos_adr
        self._fingers = np.array([m.joint(f"finger_joint{k}").qposadr[0] for k in (1, 2)])
        self._cup = int(m.joint("cup_free").qposadr[0])
        self._balls = np.array([m.joint(f"ball{i}_free").qposadr[0] for i in range(cfg.n_spheres)], dtype=np.int64)
        self.fingers = finger_track(track, cfg.cup_radius)
        # the contents' start places in the cup's frame, and on the container's floor
        cup_pos, cup_quat = world.data.qpos[self._cup:self._cup + 3], world.data.qpos[self._cup + 3:self._cup + 7]
        inverse = np.array([cup_quat[0], -cup_quat[1], -cup_quat[2], -cup_quat[3]])
        balls = np.array([world.data.qpos[a:a + 3] for a in self._balls])  # (S, 3)
        self._in_cup = quat_rotate(inverse, balls - cup_pos)
        floor = np.array([*cfg.container_pos, cfg.container_floor + cfg.sphere_radius])  # the floor's top
        lift = self._in_cup[:, 2] - self._in_cup[:, 2].min()
        self._poured = floor + np.column_stack([1.5 * self._in_cup[:, :2], lift])
        self.shown: int | None = None
        self.show(0)

    def show(self, i: int) -> None:
        """Pose the scene as at sample ``i`` (0 <= i < N) and update ``data.xpos``/``xquat``."""
        tr, qpos = self.track, self.data.qpos
        if not 0 <= i < len(tr):
            raise ReplayError(f"sample {i} is outside the trial's {len(tr)} samples")
        qpos[self._arm] = tr.q[i]
        qpos[self._fingers] = self.fingers[i]
        qpos[self._cup:self._cup + 3] = tr.cup_pos[i]
        qpos[self._cup + 3:self._cup + 7] = tr.cup_quat[i]
        poured = tr.pour_s is not None and tr.t[i] >= tr.pour_s
        places = self._poured if poured else tr.cup_pos[i] + quat_rotate(tr.cup_quat[i], self._in_cup)
        for k, adr in enumerate(self._balls):
            qpos[adr:adr + 3] = places[k]
            qpos[adr + 3:adr + 7] = (1.0, 0.0, 0.0, 0.0)
        mujoco.mj_kinematics(self.model, self.data)
        self.shown = i
