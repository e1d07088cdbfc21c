"""How a scripted participant moves the stick: from what a browser shows, nothing more.

A :class:`Steering` gives each input frame (60 Hz) a :class:`Command` from the trial time,
the last status message and the poses of the 3-D view; it never sees the condition or the
map. :class:`ViaPointSteering` follows a demonstration's via-points: under mode switching
it picks the mode that covers most of the way, and under a map it learns online what the
stick does, as a person would. More: docs/design.md, "app/pilot/steering.py".
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from app.sim.viewer.wire import PoseTable

HAND = "/world/hand"
#: mode label -> the twist components of its two axes (0-2 world x y z, 3-5 roll pitch yaw of the hand)
MODES = {"translate XY": (0, 1), "translate XZ": (0, 2), "translate YZ": (1, 2),
         "rotate roll/pitch": (3, 4), "rotate pitch/yaw": (4, 5), "rotate roll/yaw": (3, 5)}
TRANSLATION_MODES = {k: v for k, v in MODES.items() if v[1] < 3}
FULL_SPEED = np.array([0.15, 0.15, 0.15, 0.8, 0.8, 0.8])  # mode switching at full deflection [m/s, rad/s]


@dataclass(frozen=True)
class Command:
    """axes (2,) in [-1, 1]; presses: button -> presses to add now (gripper, reset, mode)."""

    axes: tuple[float, float] = (0.0, 0.0)
    presses: dict[str, int] = field(default_factory=dict)


class Steering(Protocol):
    needs_view: bool  # it reads the 3-D view (a viser client is opened for it)

    def start(self) -> None:
        """A new trial (the scene was reset)."""

    def act(self, t: float, status: dict, view: PoseTable | None) -> Command:
        """The command at trial time ``t`` [s]."""


class ConstantSteering:
    """The same axes all trial long (no view)."""

    needs_view = False

    def __init__(self, x: float = 0.6, y: float = 0.3) -> None:
        self.axes = (float(x), float(y))

    def start(self) -> None:
        pass

    def act(self, t: float, status: dict, view: PoseTable | None) -> Command:
        return Command(self.axes)


@dataclass(frozen=True)
class ViaPoint:
    hand: np.ndarray  # (3,) hand position [m], world frame
    gripper_closed: bool  # the gripper state the demonstration had from here on
    hand_quat: np.ndarray | None = None  # (4,) hand orientation (w, x, y, z); None: position only


def rotation_error(current: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(3,) rotation vector [rad] from ``current`` to ``target`` (unit quaternions w, x, y, z),
    in the frame of ``current``: q_current^-1 q_target as axis times angle."""
    w0, v0 = current[0], -np.asarray(current[1:])
    w1, v1 = target[0], np.asarray(target[1:])
    w = w0 * w1 - v0 @ v1
    v = w0 * v1 + w1 * v0 + np.cross(v0, v1)
    if w < 0:  # the shorter way round
        w, v = -w, -v
    n = float(np.linalg.norm(v))
    return np.zeros(3) if n < 1e-12 else v / n * 2.0 * np.arctan2(n, w)


def hand_via_points(joint_positions: np.ndarray, gripper: np.ndarray, every: int, model=None) -> list[ViaPoint]:
    """Via-points of one demonstration, (T, 7) joint positions and (T,) finger openings
    [m]: the hand position every ``every`` samples and at each gripper change, by forward
    kinematics of the task's model (built when not given: about a second)."""
    import mujoco

    from app.sim.robot import ARM_JOINTS
    from app.sim.scene import SceneConfig, build_spec

    model = model if model is not None else build_spec(SceneConfig()).compile()
    data = mujoco.MjData(model)
    adr = [model.joint(n).qposadr[0] for n in ARM_JOINTS]
    hand = model.body("hand").id
    closed = gripper < gripper[0] - 0.003
    keep = sorted({*range(every, len(gripper), every), *np.flatnonzero(np.diff(closed.astype(int))).tolist(),
                   len(gripper) - 1})
    points = []
    for i in keep:
        data.qpos[adr] = joint_positions[i]
        mujoco.mj_kinematics(model, data)
        points.append(ViaPoint(data.xpos[hand].copy(), bool(closed[min(i + 1, len(closed) - 1)]),
                               data.xquat[hand].copy()))
    return points


class LocalLinearModel:
    """v = J a, J (3, 2), by recursive least squares with forgetting ``forget``."""

    def __init__(self, forget: float = 0.97) -> None:
        self.forget = forget
        self.J = np.zeros((3, 2))
        self.P = np.eye(2) * 100.0
        self.samples = 0

    def update(self, a: np.ndarray, v: np.ndarray) -> None:
        Pa = self.P @ a
        k = Pa / (self.forget + a @ Pa)
        self.J += np.outer(v - self.J @ a, k)
        self.P = (self.P - np.outer(k, Pa)) / self.forget
        self.P = np.clip(self.P, -1e4, 1e4)
        self.samples += 1

    def stick_toward(self, velocity: np.ndarray, damping: float = 1e-3) -> np.ndarray:
        """The stick (2,) whose predicted hand velocity is closest to ``velocity`` (3,) [m/s]."""
        J = self.J
        return np.linalg.solve(J.T @ J + damping * np.eye(2), J.T @ velocity)


class ViaPointSteering:
    """See the module docstring. ``points``: via-points; ``tolerance_m``: reached when the
    hand is this close [m]; ``budget_s``: moves on after this long at one via-point [s];
    ``seed``: the dither."""

    needs_view = True

    def __init__(self, points: list[ViaPoint], *, tolerance_m: float = 0.025, tolerance_rad: float = 0.15,
                 budget_s: float = 2.5, approach_s: float = 0.4, seed: int = 0) -> None:
        if not points:
            raise ValueError("no via-points to steer toward")
        self.points, self.tolerance_m, self.budget_s, self.approach_s = points, tolerance_m, budget_s, approach_s
        self.tolerance_rad = tolerance_rad
        self._rng = np.random.default_rng(seed)
        self.start()

    def start(self) -> None:
        self.index, self.reached = 0, 0
        self._since: float | None = None
        self._closed = False
        self._model = LocalLinearModel()
        self._last: tuple[float, np.ndarray] | None = None  # (view update time, hand position)
        self._last_axes = np.zeros(2)
        self._mode_pressed_at = -np.inf
        self._explore, self._explore_left = np.zeros(2), 0

    def _advance(self, t: float, hand: np.ndarray, turn: np.ndarray | None) -> dict[str, int]:
        """Move on from a reached (or given up) via-point; the gripper press it asks for.
        ``turn``: the rotation still to make (None: orientation not tracked)."""
        point = self.points[self.index]
        if self._since is None:
            self._since = t
        near = np.linalg.norm(point.hand - hand) < self.tolerance_m and (
            turn is None or np.linalg.norm(turn) < self.tolerance_rad)
        if not (near or t - self._since > self.budget_s) or self.index == len(self.points) - 1:
            return {}
        self.reached += int(near)
        self.index, self._since = self.index + 1, t
        if point.gripper_closed != self._closed:
            self._closed = point.gripper_closed
            return {"gripper": 1}
        return {}

    def act(self, t: float, status: dict, view: PoseTable | None) -> Command:
        if view is None or (pose := view.pose(HAND)) is None:
            return Command()
        hand, quat = pose
        mode = status.get("mode")
        turn = self._turn(quat) if mode is not None else None
        presses = self._advance(t, hand, turn)
        error = self.points[self.index].hand - hand
        if mode is not None:
            axes, more = self._mode_switching(t, mode, np.concatenate([error, self._turn(quat)]))
            presses = {**presses, **more}
        else:
            axes = self._learned_map(view, hand, error)
        self._last_axes = np.asarray(axes)
        return Command((float(axes[0]), float(axes[1])), presses)

    def _turn(self, quat: np.ndarray) -> np.ndarray:
        target = self.points[self.index].hand_quat
        return np.zeros(3) if target is None else rotation_error(quat, target)

    def _mode_switching(self, t: float, mode: str, error: np.ndarray) -> tuple[np.ndarray, dict[str, int]]:
        """``error`` (6,): position [m] and rotation [rad, the hand's axes] still to go."""
        timed = error / FULL_SPEED  # seconds at full deflection, per component
        reach = {label: float(np.linalg.norm(timed[list(pair)])) for label, pair in MODES.items()}
        best = max(reach, key=reach.__getitem__)
        if mode not in MODES or reach[mode] < 0.7 * reach[best]:
            if t - self._mode_pressed_at > 0.3:  # one press, then wait for the page to show the new mode
                self._mode_pressed_at = t
                return np.zeros(2), {"mode": 1}
            return np.zeros(2), {}
        pair = list(MODES[mode])
        scale = np.where(np.array(pair) < 3, 0.04, 0.2)  # full deflection beyond 4 cm or 0.2 rad
        return np.clip(error[pair] / scale, -1.0, 1.0), {}

    def _learned_map(self, view: PoseTable, hand: np.ndarray, error: np.ndarray) -> np.ndarray:
        model = self._model
        if self._last is not None and view.updated is not None and view.updated > self._last[0]:
            dt = view.updated - self._last[0]
            if 0.005 < dt < 0.2:
                model.update(self._last_axes, (hand - self._last[1]) / dt)
        if view.updated is not None:
            self._last = (view.updated, hand)
        if model.samples < 45 or np.linalg.norm(model.J) < 1e-4:  # explore: what does the stick do?
            if self._explore_left <= 0:  # a new direction, held for a quarter of a second
                angle = 2 * np.pi * self._rng.random()
                self._explore, self._explore_left = 0.6 * np.array([np.cos(angle), np.sin(angle)]), 15
            self._explore_left -= 1
            return self._explore
        axes = model.stick_toward(error / self.approach_s) + self._rng.normal(0.0, 0.1, 2)
        return np.clip(axes, -1.0, 1.0)
