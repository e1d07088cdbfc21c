"""What the live loop, the controllers and the recorders use of an arm: the simulated
:class:`app.sim.world.World` or a real Franka (:class:`app.robot.franka.FrankaArm`).

A structural type: both classes have these members without inheriting from anything.
Arrays are (7,) in rad or rad/s unless said otherwise.
"""

from __future__ import annotations

from typing import Protocol

import mujoco
import numpy as np

from app.sim.world import WorldConfig


class Arm(Protocol):
    """An arm the live loop drives at ``dt`` [s] per :meth:`step`.

    ``model``/``data``: a MuJoCo model kept at the arm's joints (the whole scene in
    simulation; the arm and hand alone on a robot, its digital twin), for Jacobians, the
    end effector and the 3-D view. ``simulated_scene``: the task's objects (cup, contents,
    container, bin) exist in ``model``, so the subtask detectors and the cup's pose do.
    ``requires_enabling``/``enabled``: the arm moves only while the enabling button is
    held (the loop sets ``enabled``). ``fault``: why the arm stopped (a robot's reflex,
    a lost connection), None while it is fine; only :meth:`recover` clears it.
    """

    model: mujoco.MjModel
    data: mujoco.MjData
    config: WorldConfig
    dt: float
    time: float
    ee_site: int
    arm_dof_adr: np.ndarray
    home: np.ndarray
    gripper_closed: bool
    requires_enabling: bool
    enabled: bool
    simulated_scene: bool
    fault: str | None

    @property
    def is_resetting(self) -> bool: ...

    def step(self, joint_velocity: np.ndarray) -> None: ...

    def reset_arm(self) -> None: ...

    def reset_scene(self) -> None: ...

    def set_gripper(self, closed: bool) -> None: ...

    def toggle_gripper(self) -> None: ...

    def joint_positions(self) -> np.ndarray: ...

    def gripper_opening(self) -> float: ...

    def state(self) -> np.ndarray: ...

    def ee_pose(self) -> tuple[np.ndarray, np.ndarray]: ...

    def recover(self) -> bool: ...

    def close(self) -> None: ...
