"""A Franka arm driven through franky, behind the interface the live loop uses of the simulated world.

:class:`FrankaArm` takes the same joint-velocity commands as :class:`app.sim.world.World`
and passes them through the safety rules (:mod:`app.robot.safety`) to the robot as
continuously replaced velocity motions: each is held for ``hold_s`` unless a newer one
follows, so a stalled loop or a lost server stops the arm by itself. A MuJoCo model of
the Panda (no scene) is kept at the measured joint positions: it gives mode switching
its Jacobian, the workspace box its end-effector position, and the 3-D view its poses
(a digital twin). The gripper's open and close are asynchronous: the loop never waits
on them. Tested against franky-sim, which speaks libfranka's protocol (tests/app/robot).
"""

from __future__ import annotations

import logging
import threading
import time
from typing import Any

import mujoco
import numpy as np

from app.robot.errors import RobotFaultError, RobotUnavailableError
from app.robot.safety import SafetyLimits, limit_joint_velocity, velocity_caps, workspace_factor
from app.sim.ik import site_jacobian
from app.sim.robot import ARM_JOINTS, EE_SITE, HOME, panda_spec
from app.sim.world import JOINT_MARGIN, WorldConfig, check_joint_velocity

log = logging.getLogger(__name__)

GRIPPER_SPEED = 0.05  # m/s, opening and closing
GRIPPER_FORCE = 20.0  # N, the grasp's force (the Franka Hand: up to 70 N)
#: a grasp succeeds on anything between fully closed and this much wider [m]
GRIPPER_EPSILON_OUTER = 0.08
#: the participant's reset: the motion's fractions of the robot's velocity, acceleration and
#: jerk limits (the velocity's lowered further to keep within max_joint_velocity)
RESET_DYNAMICS = (0.08, 0.2, 0.1)
PANDA_FASTEST_JOINT = 2.61  # rad/s, joints 5 to 7
#: the reset is over when its motion has ended and the joints are this close to the start
#: pose [rad] (they trail the motion's target: franky-sim's by up to 0.04 rad on a loaded
#: machine), or this long [s] after the motion began to settle
RESET_TOLERANCE = 0.01
TARGET_REACHED = 1e-3  # rad: the robot's desired joint positions are the start pose
RESET_SETTLE_S = 2.0
GRIPPER_POLL_S = 0.1  # the width is read this often, off the loop's thread
RECOVER_SETTLE_S = 1.0  # after a recovery, how long the robot's state may still show its errors [s]


def import_franky() -> Any:
    """franky, or RobotUnavailableError saying how to install it."""
    try:
        import franky
    except ImportError as exc:
        raise RobotUnavailableError("hardware mode needs franky (franky-control): "
                                    "pip install -e '.[robot]'") from exc
    return franky


class FrankaArm:
    """A real Franka (or franky-sim) at ``host``. Arrays are (7,) in rad or rad/s.

    ``enabled``: the enabling button is held (the live loop sets it, as
    ``requires_enabling`` asks); released, every command is zero.
    ``fault``: the robot's message after a reflex or a lost connection; nothing moves
    until the experimenter's :meth:`recover`.
    """

    requires_enabling = True
    #: no simulated cup or containers: the experimenter marks the subtasks
    simulated_scene = False

    def __init__(self, host: str, limits: SafetyLimits = SafetyLimits(), config: WorldConfig = WorldConfig(),
                 *, realtime: bool = False, connect_timeout_s: float = 15.0) -> None:
        """realtime: libfranka refuses to run without a real-time kernel (as a real arm
        needs); False lets it run on any kernel (franky-sim, tests). RobotUnavailableError
        if no robot answers within ``connect_timeout_s``."""
        self._franky = import_franky()
        self.host, self.limits, self.config = host, limits, config
        self.robot, self.gripper, width = self._connect(realtime, connect_timeout_s)
        self.model = panda_spec().compile()  # the twin: the arm and hand, no scene
        self.data = mujoco.MjData(self.model)
        m = self.model
        joints = [m.joint(n) for n in ARM_JOINTS]
        self.arm_qpos_adr = np.array([j.qposadr[0] for j in joints])
        self.arm_dof_adr = np.array([j.dofadr[0] for j in joints])
        self._fingers = np.array([m.joint("finger_joint1").qposadr[0], m.joint("finger_joint2").qposadr[0]])
        ranges = np.array([j.range for j in joints])
        self.lower, self.upper = ranges[:, 0] + JOINT_MARGIN, ranges[:, 1] - JOINT_MARGIN
        #: (7,) rad/s: the velocity targets that keep the motion under max_joint_velocity
        self.velocity_limits = velocity_caps(
            limits.max_joint_velocity,
            np.asarray(self.robot.joint_acceleration_limit.get()) * limits.acceleration_factor,
            np.asarray(self.robot.joint_jerk_limit.get()) * limits.jerk_factor)
        self.ee_site = m.site(EE_SITE).id
        self.home = np.array(HOME)
        self.dt = 1.0 / config.control_hz  # control period [s]
        self._box = np.asarray(limits.workspace_lower), np.asarray(limits.workspace_upper)
        self.enabled = False
        self.fault: str | None = None
        self.gripper_closed = False
        self._gripper_sent = False
        self._gripper_future: Any = None
        self._width = width
        #: the reset's stage: None, "stopping", "waiting" (for the velocity motion to end),
        #: "moving", "settling"
        self._reset: str | None = None
        self._settle_until = 0.0  # [s, self.time]: when a reset gives up waiting to settle
        self.time = 0.0
        self.last_command = np.zeros(7)  # what was sent last [rad/s], after the safety rules
        self._q = np.asarray(self.robot.current_joint_positions, dtype=np.float64)
        self._update_twin()
        self._stop = threading.Event()
        self._poller = threading.Thread(target=self._poll_width, name=f"gripper-{host}", daemon=True)
        self._poller.start()

    def _connect(self, realtime: bool, timeout_s: float) -> tuple[Any, Any, float]:
        """The robot and gripper connections and the fingers' opening [m]. libfranka's
        connect has no timeout and waits for ever on a robot another program holds (it
        takes one client), so it runs on a thread of its own that is given up on."""
        franky, host = self._franky, self.host
        outcome: dict[str, Any] = {}

        def connect() -> None:
            try:
                # the robot's own limits; each motion carries its acceleration and jerk
                # factors (a gentle motion, a quick stop)
                robot = franky.Robot(
                    host, realtime_config=franky.RealtimeConfig.Enforce if realtime else franky.RealtimeConfig.Ignore)
                gripper = franky.Gripper(host)
                outcome["done"] = robot, gripper, float(gripper.width)
            except Exception as exc:  # noqa: BLE001 - franky's errors, and the kernel's
                outcome["error"] = exc

        thread = threading.Thread(target=connect, name=f"connect-{host}", daemon=True)
        thread.start()
        thread.join(timeout_s)
        hint = ("check that the robot is on, its brakes are open and FCI is active in Desk, that this "
                "machine reaches it, and that no other program is connected to it")
        if "done" in outcome:
            return outcome["done"]
        if "error" in outcome:
            exc = outcome["error"]
            if isinstance(exc, franky.RealtimeException):
                raise RobotUnavailableError(
                    f"libfranka refuses to drive the Franka at {host!r} from this machine: {exc} A real arm "
                    "needs a real-time (PREEMPT_RT) kernel; TELEOP_STUDY_ROBOT_REALTIME=false is only for "
                    "franky-sim") from exc
            raise RobotUnavailableError(f"no Franka answers at {host!r} ({type(exc).__name__}: {exc}); "
                                        f"{hint}") from exc
        raise RobotUnavailableError(f"no Franka answered at {host!r} within {timeout_s:g} s; {hint}")

    # --- the loop's side: one control step -------------------------------------------
    def step(self, joint_velocity: np.ndarray) -> None:
        """One control step: the command [rad/s] through the safety rules to the robot
        (ignored during a reset, zero while the enabling button is up or a fault stands).
        A reset moves only while the button is held: let go, it stops, and goes on when
        the button is held again."""
        v = check_joint_velocity(joint_velocity)
        self.time += self.dt
        if self.fault is not None:
            return
        try:
            self._read()
            self._gripper_step()
            if self._reset is not None:
                self._reset_step()
            else:
                self._send(self.command(v), stop=not self.enabled)
        except (self._franky.Exception, RuntimeError) as exc:  # a lost connection: RuntimeError
            self._fail(exc)

    def command(self, joint_velocity: np.ndarray) -> np.ndarray:
        """The velocity the safety rules let through [rad/s], from the measured state."""
        if not self.enabled:
            return np.zeros(7)
        v = limit_joint_velocity(np.array(joint_velocity, dtype=np.float64), self.velocity_limits)
        q = self._q
        v[((q <= self.lower) & (v < 0)) | ((q >= self.upper) & (v > 0))] = 0.0  # no joint past its range
        linear = site_jacobian(self.model, self.data, self.ee_site, self.arm_dof_adr)[:3] @ v
        position = self.data.site_xpos[self.ee_site]
        return v * workspace_factor(position, linear, *self._box, self.limits.slow_margin_m)

    def _send(self, v: np.ndarray, stop: bool = False) -> None:
        """A velocity motion to ``v`` [rad/s], held ``hold_s``; ``stop``: at the stop's dynamics."""
        franky, limits = self._franky, self.limits
        hold = franky.Duration(max(1, int(round(limits.hold_s * 1000))))
        factor = (franky.RelativeDynamicsFactor(1.0, limits.stop_acceleration_factor, limits.stop_jerk_factor) if stop
                  else franky.RelativeDynamicsFactor(1.0, limits.acceleration_factor, limits.jerk_factor))
        self.robot.move(franky.JointVelocityMotion(v.tolist(), duration=hold, relative_dynamics_factor=factor),
                        asynchronous=True)
        self.last_command = v

    def _read(self) -> None:
        """The measured joints into the twin; a reflex the robot reports becomes the fault."""
        if self.robot.has_errors:  # the errors read as a list of names, e.g. ["cartesian_reflex"]
            names = str(self.robot.state.current_errors).strip("[]").replace('"', "")
            raise RobotFaultError(f"the robot stopped with an error: {names}")
        self._q = np.asarray(self.robot.current_joint_positions, dtype=np.float64)
        self._update_twin()

    def _update_twin(self) -> None:
        d = self.data
        d.qpos[self.arm_qpos_adr] = self._q
        d.qpos[self._fingers] = self._width / 2
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_comPos(self.model, d)  # for the Jacobian

    def _fail(self, exc: BaseException) -> None:
        self.fault = str(exc) if isinstance(exc, RobotFaultError) else f"{type(exc).__name__}: {exc}"
        self.last_command = np.zeros(7)
        self._reset = None
        log.error("robot %s stopped: %s", self.host, self.fault)

    # --- resets --------------------------------------------------------------------
    def reset_arm(self) -> None:
        """Start the participant's reset: a slow joint motion to the start pose, after the
        velocity motion has stopped (a motion's signal type cannot change mid-motion)."""
        if self.fault is None:
            self._reset = "stopping"

    def reset_scene(self) -> None:
        """A trial's start: the gripper opens and the arm goes to the start pose (a real
        scene is reset by hand)."""
        self.set_gripper(False)
        self.reset_arm()

    @property
    def is_resetting(self) -> bool:
        return self._reset is not None

    def _reset_step(self) -> None:
        """The reset's next move: wait for the velocity motion to end (a zero command,
        sent once), then, while the enabling button is held, a joint motion to the start
        pose, then its end and the joints settled. The button let go during the motion
        stops it (at the stop's dynamics) and the reset waits again."""
        franky, limits = self._franky, self.limits
        if self._reset == "stopping":
            self._send(np.zeros(7), stop=True)
            self._reset = "waiting"
        elif self._reset == "moving" and not self.enabled:
            self.robot.move(franky.JointStopMotion(franky.RelativeDynamicsFactor(
                1.0, limits.stop_acceleration_factor, limits.stop_jerk_factor)), asynchronous=True)
            self._reset = "waiting"
        # franky 2.0's poll_motion is True once the last motion has finished (False while it
        # runs or is queued), whatever its docstring says, and raises the motion's errors;
        # right after a move it may still speak of the motion before, so the reset's motion
        # is over only once the robot's own target is the start pose too
        elif not self.robot.poll_motion() or (
                self._reset == "moving"
                and np.abs(np.asarray(self.robot.state.q_d) - self.home).max() > TARGET_REACHED):
            return
        elif self._reset == "waiting":
            if not self.enabled:
                self.last_command = np.zeros(7)
                return
            velocity = min(RESET_DYNAMICS[0], 0.8 * self.limits.max_joint_velocity / PANDA_FASTEST_JOINT)
            factor = franky.RelativeDynamicsFactor(velocity, *RESET_DYNAMICS[1:])
            self.robot.move(franky.JointMotion(franky.JointState(self.home.tolist()), relative_dynamics_factor=factor),
                            asynchronous=True)
            self._reset = "moving"
        elif self._reset == "moving":
            self._reset, self._settle_until = "settling", self.time + RESET_SETTLE_S
        if self._reset == "settling" and (np.abs(self._q - self.home).max() < RESET_TOLERANCE
                                          or self.time >= self._settle_until):
            self._reset = None
        self.last_command = np.zeros(7)

    # --- the gripper, never waited on -------------------------------------------------
    def set_gripper(self, closed: bool) -> None:
        self.gripper_closed = bool(closed)

    def toggle_gripper(self) -> None:
        self.gripper_closed = not self.gripper_closed

    def _gripper_step(self) -> None:
        """Send the wanted gripper state once the last command has finished."""
        future = self._gripper_future
        if future is not None:
            if not future.wait(0):
                return
            self._gripper_future = None
        if self.gripper_closed == self._gripper_sent:
            return
        if self.gripper_closed:
            self._gripper_future = self.gripper.grasp_async(0.0, GRIPPER_SPEED, GRIPPER_FORCE,
                                                            epsilon_outer=GRIPPER_EPSILON_OUTER)
        else:
            self._gripper_future = self.gripper.open_async(GRIPPER_SPEED)
        self._gripper_sent = self.gripper_closed

    def _poll_width(self) -> None:
        while not self._stop.wait(GRIPPER_POLL_S):
            try:
                self._width = float(self.gripper.width)
            except Exception:  # noqa: BLE001 - a lost robot: the loop's next step reports it
                continue

    # --- the experimenter's side -------------------------------------------------------
    def recover(self) -> bool:
        """The experimenter's error recovery: True if the robot cleared its errors (the
        fault is then cleared too). A robot that cannot be reached keeps its fault, now
        saying so."""
        try:
            ok = bool(self.robot.recover_from_errors())
            # the answer can come before the robot's next state says the errors are gone
            deadline = time.monotonic() + RECOVER_SETTLE_S
            while not ok and time.monotonic() < deadline:
                time.sleep(0.01)
                ok = not self.robot.has_errors
        except (self._franky.Exception, RuntimeError) as exc:  # a lost connection: RuntimeError
            self.fault = f"{type(exc).__name__}: {exc}"
            return False
        if ok:
            self._drop_aborted_motion()
            self.fault = None
        return ok

    def _drop_aborted_motion(self) -> None:
        """franky keeps the error of the motion the fault aborted and raises it at the next
        move or poll: taken here, once, so that the recovered arm starts afresh."""
        try:
            self.robot.poll_motion()
        except (self._franky.Exception, RuntimeError) as exc:
            log.info("robot %s: after recovery, the aborted motion said: %s", self.host, exc)

    def close(self) -> None:
        """Stop the arm (a zero command, waited for) and the gripper's reader, and let the
        robot go (libfranka takes one client at a time)."""
        if self._stop.is_set():
            return
        self._stop.set()
        try:
            if self.fault is None and self._reset is None:
                self._send(np.zeros(7))
            self.robot.join_motion(timeout=2.0)
        except (self._franky.Exception, RuntimeError) as exc:
            log.warning("robot %s: stopping at close: %s", self.host, exc)
        self._poller.join(timeout=1.0)
        self.robot = self.gripper = None  # the last references: their connections close

    def __enter__(self) -> FrankaArm:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- what controllers, the view and recorders read ---------------------------------
    def joint_positions(self) -> np.ndarray:
        """The measured joint positions (7,) [rad], as of the last step."""
        return self._q.copy()

    def gripper_opening(self) -> float:
        """Distance between the fingers [m], read at most ``GRIPPER_POLL_S`` ago."""
        return self._width

    def state(self) -> np.ndarray:
        """The state x an action map sees: (7,) joint positions, or (8,) with the opening."""
        q = self.joint_positions()
        return np.append(q, self._width) if self.config.state_includes_gripper else q

    def ee_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """End-effector position (3,) [m] and rotation matrix (3, 3), robot base frame."""
        return (self.data.site_xpos[self.ee_site].copy(),
                self.data.site_xmat[self.ee_site].reshape(3, 3).copy())
