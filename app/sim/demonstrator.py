"""Scripted demonstrations of the cup task, standing in for kinesthetic teaching.

The script is a list of end-effector poses: a side grasp (the approach pitched
down, the fingers horizontal), the lift, the tilt over the red container, the
release over the green bin. Each pose is solved by IK once, from the previous
solution, and the arm moves between the solutions with minimum-jerk timing in
joint space, so every motion is smooth. Each run varies the start pose, the
poses and the timing a little, and adds noise to the commands.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from app.sim.demo_file import Trajectory
from app.sim.detectors import SubtaskMonitor
from app.sim.errors import PlanningError
from app.sim.ik import solve_pose
from app.sim.world import World, min_jerk

APPROACH_PITCH_RAD = np.radians(40)  # the approach points this much below horizontal
POUR_TILT_RAD = np.radians(160)  # about the pitched approach axis: the cup tips about 97 degrees


@dataclass(frozen=True)
class Waypoint:
    """A pose to reach in ``duration_s``; then the gripper closes or opens if set, and it waits."""

    position: np.ndarray  # (3,) m, world frame
    rotation: Rotation
    duration_s: float
    gripper_closed: bool | None = None
    wait_s: float = 0.0


def side_grasp_rotation(toward: np.ndarray, pitch: float = APPROACH_PITCH_RAD) -> Rotation:
    """EE frame whose z (approach) points horizontally along ``toward`` (2,) and then
    ``pitch`` down, and whose y (the fingers' axis) is horizontal."""
    h = np.array([toward[0], toward[1], 0.0])
    h /= np.linalg.norm(h)
    z = np.cos(pitch) * h - np.sin(pitch) * np.array([0, 0, 1.0])
    y = np.cross(z, [0, 0, 1.0])
    y /= np.linalg.norm(y)
    return Rotation.from_matrix(np.stack([np.cross(y, z), y, z], 1))


def task_waypoints(world: World, rng: np.random.Generator, pour_shift: tuple[float, float] = (0.0, 0.0),
                   release_shift: tuple[float, float] = (0.0, 0.0)) -> list[Waypoint]:
    """The grab, pour and dispose script for this scene, with small random changes.
    ``pour_shift`` and ``release_shift`` (x, y) [m] move the pour and the release
    away from the container and the bin: the near misses the detectors must ignore."""
    s = world.scene
    jitter = lambda scale=0.004: rng.uniform(-scale, scale, 3)  # noqa: E731
    slow = lambda t: t * rng.uniform(0.9, 1.15)  # noqa: E731
    cup = np.array([*s.box_pos, s.cup_rest_z + 0.045])  # side grasp 4.5 cm above the bottom
    grasp = side_grasp_rotation(cup[:2])
    approach = grasp.apply([0, 0, 1.0])
    # the pour is a turn about the approach axis, which is joint 7's (the way joint 7 has room)
    tilted = grasp * Rotation.from_rotvec([0, 0, -POUR_TILT_RAD])
    mouth = tilted.apply(grasp.inv().apply([0, 0, 1.0]))  # where the cup's top points after the turn
    pour_dir = np.array([mouth[0], mouth[1], 0.0]) / max(np.linalg.norm(mouth[:2]), 1e-9)
    over = np.array([*s.container_pos, s.container_height + 0.14]) - 0.08 * pour_dir + [*pour_shift, 0]
    above_bin = np.array([*s.bin_pos, s.bin_height + 0.09]) + [*release_shift, 0]
    return [
        Waypoint(cup - 0.10 * approach + jitter(), grasp, slow(2.5)),
        Waypoint(cup + jitter(0.002), grasp, slow(1.5), gripper_closed=True, wait_s=0.6),
        Waypoint(cup + [0, 0, 0.10] + jitter(), grasp, slow(1.5)),
        Waypoint(over + jitter(), grasp, slow(2.5)),
        Waypoint(over, tilted, slow(3.0), wait_s=1.5),
        Waypoint(over + [0, 0, 0.03], grasp, slow(2.0)),
        Waypoint(above_bin + jitter(0.01), grasp, slow(2.5), gripper_closed=False, wait_s=1.0),
        # pull the fingers back out along the approach, so that no finger holds the rim
        Waypoint(above_bin - 0.10 * approach, grasp, slow(1.2)),
        Waypoint(above_bin - 0.10 * approach + [0, 0, 0.08], grasp, slow(1.0), wait_s=0.5),
    ]


class Demonstrator:
    """Plays the script on a world and records what a map learns from."""

    def __init__(self, world: World, noise_rad_s: float = 0.01) -> None:
        self.world, self.noise = world, noise_rad_s

    def plan(self, waypoints: list[Waypoint], q_start: np.ndarray) -> list[np.ndarray]:
        """Joint positions (7,) for each waypoint, each solved from the one before."""
        w = self.world
        q, out = q_start, []
        for i, wp in enumerate(waypoints):
            q, err = solve_pose(w.model, w.ee_site, w.arm_qpos_adr, w.arm_dof_adr, wp.position,
                                wp.rotation.as_matrix(), q, w.lower, w.upper, posture=q)
            if err > 2e-3:
                raise PlanningError(f"waypoint {i} at {np.round(wp.position, 3)} is out of reach "
                                    f"(error {err:.3g})")
            out.append(q)
        return out

    def _move(self, q_goal: np.ndarray, duration_s: float, rng, monitor, log) -> None:
        w = self.world
        start = w.targets.copy()
        steps = max(1, int(round(duration_s / w.dt)))
        for k in range(1, steps + 1):
            plan = start + min_jerk(k / steps) * (q_goal - start)
            w.step((plan - w.targets) / w.dt + rng.normal(0, self.noise, 7))
            monitor.update()
            log(w)

    def run(self, seed: int, start_noise_rad: float = 0.05, monitor: SubtaskMonitor | None = None,
            stop_after: int | None = None, pour_shift: tuple[float, float] = (0.0, 0.0),
            release_shift: tuple[float, float] = (0.0, 0.0)) -> Trajectory:
        """One demonstration at the control rate; ``stop_after`` plays only the first waypoints;
        the shifts move the pour and the release (see :func:`task_waypoints`)."""
        rng = np.random.default_rng(seed)
        w = self.world
        w.reset_scene()
        monitor = monitor or SubtaskMonitor(w)
        q, g, t = [], [], []

        def log(world: World) -> None:
            q.append(world.joint_positions())
            g.append(world.gripper_opening())
            t.append(world.time)

        # a slightly different start pose, reached before recording starts
        self._move(w.home + rng.uniform(-start_noise_rad, start_noise_rad, 7), 0.5, rng, monitor, lambda _: None)
        monitor.reset()
        t0 = w.time
        waypoints = task_waypoints(w, rng, pour_shift, release_shift)[:stop_after]
        for wp, q_goal in zip(waypoints, self.plan(waypoints, w.targets.copy())):
            self._move(q_goal, wp.duration_s, rng, monitor, log)
            if wp.gripper_closed is not None:
                w.set_gripper(wp.gripper_closed)
            self._move(q_goal, wp.wait_s, rng, monitor, log)
        events = {k: (None if v is None else v - t0) for k, v in monitor.done.items()}
        return Trajectory(np.array(q), np.array(g), np.array(t) - t0, events)
