"""The live world: one MuJoCo model and data, commanded at a fixed control rate.

A control step takes a joint-velocity command (7, rad/s), integrates it into the
arm's position targets (clipped to the joint ranges and velocity limits) and runs
the physics substeps with the targets interpolated across them (stepped targets
jolt the cup out of the fingers). Two resets: :meth:`World.reset_arm`, the
participant's, moves the arm to its start pose with a smooth minimum-jerk motion
and leaves the gripper (and a held cup) as it is; :meth:`World.reset_scene`
restores the whole start state exactly, at once.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from app.sim.errors import CommandError
from app.sim.robot import ARM_JOINTS, EE_SITE, GRIPPER_ACTUATOR, HOME, VELOCITY_LIMITS
from app.sim.scene import SceneConfig, build_spec

STATE_SIG = mujoco.mjtState.mjSTATE_INTEGRATION
GRIPPER_OPEN, GRIPPER_CLOSED = 255.0, 0.0
JOINT_MARGIN = 0.02  # rad kept from each joint limit


@dataclass(frozen=True)
class WorldConfig:
    """Control settings of the world."""

    control_hz: float = 60.0
    state_includes_gripper: bool = False  # x = 7 joint positions, or 8 with the finger opening
    settle_s: float = 0.5  # physics run once at start so the contents rest in the cup ...
    #: ... and on, while the scene sleeps (SceneConfig.sleep), until the contents are asleep,
    #: at most this long [s]: a reset then restores them asleep (they sleep again one tick
    #: later), where from 0.5 s they jiggled for 8.4 s at about 1.4 ms of physics per tick
    settle_max_s: float = 20.0
    reset_speed: float = 1.2  # rad/s of the fastest joint during the participant's reset
    min_reset_s: float = 0.4


def check_joint_velocity(joint_velocity: np.ndarray) -> np.ndarray:
    """A joint-velocity command as a (7,) float array [rad/s], or CommandError saying what
    is wrong (the simulated world and a real arm refuse the same commands)."""
    try:
        v = np.asarray(joint_velocity, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise CommandError(f"joint velocity must be 7 numbers, got {joint_velocity!r}") from exc
    if v.shape != (7,):
        raise CommandError(f"joint velocity must have shape (7,), got {v.shape}")
    if not np.isfinite(v).all():
        raise CommandError("joint velocity contains NaN or infinite values")
    return v


def min_jerk(s: float) -> float:
    """Minimum-jerk time scaling: 0 -> 0, 1 -> 1, zero velocity and acceleration at both ends."""
    s = min(max(s, 0.0), 1.0)
    return s ** 3 * (10 - 15 * s + 6 * s ** 2)


#: (scene, config) -> the start state after settling, shared by the worlds of a process
_SETTLED: dict[tuple[SceneConfig, WorldConfig], np.ndarray] = {}


class World:
    """The cup task at a fixed control rate. Arrays are (7,) in rad or rad/s."""

    #: a real arm (app.robot.franka) moves only while the participant holds the enabling
    #: button (the live loop sets ``enabled``); the simulated one needs none
    requires_enabling = False
    enabled = True
    #: the task's objects are simulated: detectors and the cup's pose exist (not on a robot)
    simulated_scene = True
    #: a simulated arm never faults (a real one: app.robot.franka)
    fault: str | None = None

    def __init__(self, scene: SceneConfig = SceneConfig(), config: WorldConfig = WorldConfig()) -> None:
        self.scene, self.config = scene, config
        self.model = build_spec(scene).compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.substeps = max(1, round(1.0 / (config.control_hz * m.opt.timestep)))
        self.dt = self.substeps * m.opt.timestep  # control period [s]
        joints = [m.joint(n) for n in ARM_JOINTS]
        #: qpos and dof addresses of the 7 arm joints, for IK and readers
        self.arm_qpos_adr = np.array([j.qposadr[0] for j in joints])
        self.arm_dof_adr = np.array([j.dofadr[0] for j in joints])
        self._act = np.array([m.actuator(f"actuator{i}").id for i in range(1, 8)])
        self._grip = m.actuator(GRIPPER_ACTUATOR).id
        self._fingers = np.array([m.joint("finger_joint1").qposadr[0], m.joint("finger_joint2").qposadr[0]])
        rng = np.array([j.range for j in joints])
        self.lower, self.upper = rng[:, 0] + JOINT_MARGIN, rng[:, 1] - JOINT_MARGIN
        self.velocity_limits = np.array(VELOCITY_LIMITS)
        self.ee_site = m.site(EE_SITE).id
        self.home = np.array(HOME)
        self._initialise()
        self._start_state = np.empty(mujoco.mj_stateSize(m, STATE_SIG))
        mujoco.mj_getState(m, self.data, self._start_state, STATE_SIG)
        self._start_targets = self.targets.copy()
        self.time = 0.0  # control time since the last scene reset [s]

    # --- set-up and resets ----------------------------------------------------
    def _initialise(self) -> None:
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[self.arm_qpos_adr] = self.home
        d.qpos[self._fingers] = 0.04
        d.ctrl[self._act] = self.home
        d.ctrl[self._grip] = GRIPPER_OPEN
        mujoco.mj_forward(m, d)
        settled = _SETTLED.get((self.scene, self.config))
        if settled is None:
            self._settle()
            settled = _SETTLED[(self.scene, self.config)] = np.empty(mujoco.mj_stateSize(m, STATE_SIG))
            mujoco.mj_getState(m, d, settled, STATE_SIG)
        else:  # the same model settles the same way: once per process
            mujoco.mj_setState(m, d, settled, STATE_SIG)
            mujoco.mj_forward(m, d)
        d.time = 0.0
        self.targets = self.home.copy()
        self.gripper_closed = False
        self._reset_from: np.ndarray | None = None
        self._reset_t = 0.0
        self._reset_T = 0.0

    def _settle(self) -> None:
        """Let the contents come to rest in the cup (see WorldConfig.settle_max_s)."""
        m, d = self.model, self.data
        for _ in range(int(self.config.settle_s / m.opt.timestep)):
            mujoco.mj_step(m, d)
        if not self.scene.sleep:
            return
        loose = np.unique(m.body_treeid[[m.body("cup").id] + [m.body(f"ball{i}").id
                                                                for i in range(self.scene.n_spheres)]])
        for _ in range(int((self.config.settle_max_s - self.config.settle_s) / m.opt.timestep)):
            if (d.tree_asleep[loose] >= 0).all():  # >= 0: asleep (the next tree of its sleeping island)
                return
            mujoco.mj_step(m, d)

    def reset_scene(self) -> None:
        """Restore the start state exactly: arm, gripper, cup and contents."""
        mujoco.mj_setState(self.model, self.data, self._start_state, STATE_SIG)
        mujoco.mj_forward(self.model, self.data)
        self.targets = self._start_targets.copy()
        self.gripper_closed = False
        self._reset_from = None
        self.time = 0.0

    def reset_arm(self) -> None:
        """Start the participant's reset: a smooth motion back to the start pose."""
        self._reset_from = self.targets.copy()
        self._reset_t = 0.0
        travel = float(np.abs(self.home - self._reset_from).max())
        self._reset_T = max(self.config.min_reset_s, travel / self.config.reset_speed * 1.875)
        # 1.875 = peak speed of the minimum-jerk profile relative to its mean

    @property
    def is_resetting(self) -> bool:
        return self._reset_from is not None

    # --- commands ------------------------------------------------------------
    def set_gripper(self, closed: bool) -> None:
        self.gripper_closed = bool(closed)

    def toggle_gripper(self) -> None:
        self.gripper_closed = not self.gripper_closed

    def check_velocity(self, joint_velocity: np.ndarray) -> np.ndarray:
        """The command as a (7,) float array, or CommandError saying what is wrong."""
        return check_joint_velocity(joint_velocity)

    def step(self, joint_velocity: np.ndarray) -> None:
        """One control step with joint velocities [rad/s] (ignored during the arm reset)."""
        v = self.check_velocity(joint_velocity)
        previous = self.targets.copy()
        if self._reset_from is not None:
            self._reset_t += self.dt
            s = min_jerk(self._reset_t / self._reset_T)
            self.targets = self._reset_from + s * (self.home - self._reset_from)
            if self._reset_t >= self._reset_T:
                self._reset_from = None
        else:
            over = float(np.max(np.abs(v) / self.velocity_limits))
            if over > 1.0:  # keep the direction, scale to the limits
                v = v / over
            self.targets = np.clip(self.targets + v * self.dt, self.lower, self.upper)
        d = self.data
        d.ctrl[self._grip] = GRIPPER_CLOSED if self.gripper_closed else GRIPPER_OPEN
        for k in range(1, self.substeps + 1):
            d.ctrl[self._act] = previous + (k / self.substeps) * (self.targets - previous)
            mujoco.mj_step(self.model, d)
        self.time += self.dt

    def recover(self) -> bool:
        """Nothing to recover from in simulation (see :class:`app.sim.arm.Arm`)."""
        return True

    def close(self) -> None:
        """Nothing to release in simulation (a real arm lets its robot go)."""

    # --- what controllers, detectors and recorders read ---------------------
    def joint_positions(self) -> np.ndarray:
        return self.data.qpos[self.arm_qpos_adr].copy()

    def gripper_opening(self) -> float:
        """Distance between the fingers [m]."""
        return float(self.data.qpos[self._fingers].sum())

    def state(self) -> np.ndarray:
        """The state x an action map sees: (7,) joint positions, or (8,) with the opening."""
        q = self.joint_positions()
        return np.append(q, self.gripper_opening()) if self.config.state_includes_gripper else q

    def ee_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """End-effector position (3,) [m] and rotation matrix (3, 3), world frame."""
        return self.data.site_xpos[self.ee_site].copy(), self.data.site_xmat[self.ee_site].reshape(3, 3).copy()

    def body_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Position (3,) and quaternion (4, w first) of a body."""
        b = self.model.body(name).id
        return self.data.xpos[b].copy(), self.data.xquat[b].copy()
