"""A scripted participant for an action map: it steers toward a demonstration's via-points.

Every control step it tries a fan of stick deflections on the map, predicts the
joint positions one control step ahead for each, and pushes the stick that gets
closest to the current via-point (distance in units of the demonstrations' spread
per joint, :func:`joint_scale`, so every joint counts alike and every map is judged
by the same yardstick whatever preprocessing it was trained with). It moves on to
the next via-point when close enough or when the via-point's time runs out, and
closes or opens the gripper where the demonstration did. This shows a trained map
can do the task, and stands in for a person in load tests and pilots.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.sim.controllers import ActionMapControl
from app.sim.demo_file import Trajectory
from app.sim.detectors import SubtaskMonitor
from app.sim.world import World

GRIPPER_MOVED_M = 0.003  # finger opening this far below its start: the gripper was closed


@dataclass(frozen=True)
class ViaPoint:
    joint_positions: np.ndarray  # (7,) rad
    gripper_closed: bool  # the gripper state the demonstration had here


@dataclass(frozen=True)
class PolicyConfig:
    via_every_s: float = 0.5  # spacing of via-points along the demonstration [s]
    budget_factor: float = 2.5  # time allowed per via-point, in units of its spacing
    tolerance: float = 0.2  # "reached": distance in units of the joint scale (joint_scale)
    directions: int = 24  # stick directions tried per step
    deflections: tuple[float, ...] = (1.0, 0.5, 0.25, 0.1)  # at each direction
    settle_s: float = 1.0  # hold still at the end, so a released cup lands


def via_points(trajectory: Trajectory, every_s: float) -> list[ViaPoint]:
    """Samples of the demonstration every ``every_s`` seconds, plus every gripper change
    (so the grasp and the release happen at the demonstrated places), plus its end."""
    t, g = trajectory.time_s, trajectory.gripper
    closed = g < g[0] - GRIPPER_MOVED_M
    keep = {0, len(t) - 1}
    keep |= {int(i) for i in np.searchsorted(t, np.arange(every_s, t[-1], every_s))}
    keep |= {int(i) for i in np.flatnonzero(np.diff(closed.astype(int)))}  # last sample before a change
    return [ViaPoint(trajectory.joint_positions[i], bool(closed[i + 1] if i + 1 < len(t) else closed[i]))
            for i in sorted(keep)[1:]]


def joint_scale(trajectories: list[Trajectory]) -> np.ndarray:
    """(7,) rad: the std of each joint's position over all samples of ``trajectories``, the
    unit the policy measures distances in. It comes from the demonstrations, not from a
    map: a map trained without normalisation has the unit 1 rad on every joint, against
    a spread of 0.25 to 0.93 rad in the bundled demonstrations, and judged by it its
    "reached" was up to four times looser than a standardised map's."""
    q = np.concatenate([t.joint_positions for t in trajectories])
    return np.maximum(q.std(axis=0), 1e-6)


def stick_fan(directions: int, deflections: tuple[float, ...]) -> np.ndarray:
    """(directions * len(deflections) + 1, 2) sticks: circles of each deflection, and zero."""
    a = 2 * np.pi * np.arange(directions) / directions
    ring = np.stack([np.cos(a), np.sin(a)], 1)
    return np.concatenate([r * ring for r in deflections] + [np.zeros((1, 2))])


class ViaPointStickPolicy:
    """Drives ``world`` through ``ActionMapControl`` toward the via-points of a demonstration.

    ``scale``: (7,) rad, the unit of joint distance (:func:`joint_scale` of the
    demonstration file), the same for every map compared."""

    def __init__(self, world: World, control: ActionMapControl, scale: np.ndarray,
                 config: PolicyConfig = PolicyConfig()) -> None:
        self.world, self.control, self.config = world, control, config
        m = control.map
        self._sticks = stick_fan(config.directions, config.deflections)
        self._latents = m.latent_from_stick(self._sticks)
        self._scale = np.asarray(scale, dtype=np.float64)
        if self._scale.shape != (7,) or not np.all(self._scale > 0):
            raise ValueError(f"scale must be 7 positive joint units [rad], got {self._scale!r}")
        self._per_second = control.speed_gain / m.seconds_per_step

    def best_stick(self, goal: np.ndarray) -> np.ndarray:
        """The stick (2,) whose predicted next joint positions are closest to ``goal`` (7,)."""
        w = self.world
        x = np.repeat(w.state()[None], len(self._sticks), 0)
        qdot = np.asarray(self.control.map(x, self._latents)[:, :7], dtype=np.float64) * self._per_second
        q_next = w.joint_positions() + w.dt * qdot
        return self._sticks[int(np.argmin((((goal - q_next) / self._scale) ** 2).sum(1)))]

    def run(self, trajectory: Trajectory, monitor: SubtaskMonitor | None = None) -> dict:
        """Play the whole demonstration from the world's current state; returns the
        subtask times (from the study's detectors) and how many via-points were reached."""
        w, c = self.world, self.config
        monitor = monitor or SubtaskMonitor(w)
        points = via_points(trajectory, c.via_every_s)
        budget = max(1, int(round(c.budget_factor * c.via_every_s / w.dt)))
        reached = 0
        t0 = w.time
        for p in points:
            for _ in range(budget):
                if np.linalg.norm((p.joint_positions - w.joint_positions()) / self._scale) < c.tolerance:
                    reached += 1
                    break
                w.step(self.control.joint_velocity(w, self.best_stick(p.joint_positions)))
                monitor.update()
            w.set_gripper(p.gripper_closed)
        for _ in range(int(round(c.settle_s / w.dt))):
            w.step(np.zeros(7))
            monitor.update()
        return {"events": {k: (None if v is None else v - t0) for k, v in monitor.done.items()},
                "via_points": len(points), "reached": reached, "duration_s": w.time - t0}
