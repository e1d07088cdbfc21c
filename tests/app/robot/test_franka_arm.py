"""The robot backend against franky-sim: commands reach the arm, and every safety rule holds
as the robot measures it (velocities, the stop on release, the box, a lost robot)."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from app.robot.errors import RobotUnavailableError
from app.robot.franka import FrankaArm
from app.robot.safety import SafetyLimits
from app.sim.ik import dls_velocity, site_jacobian
from app.sim.robot import HOME

pytestmark = pytest.mark.timeout(120)

STILL = 0.02  # rad/s: every joint slower than this is "stopped"


def drive(arm: FrankaArm, seconds: float, command: Callable[[FrankaArm], np.ndarray],
          after_step: Callable[[FrankaArm], None] | None = None, measure: bool = True,
          desired: list[np.ndarray] | None = None) -> list[np.ndarray]:
    """Step ``arm`` at its control rate in real time for ``seconds``; returns the measured
    joint velocities (7,) [rad/s] after each step (``measure``), and appends to ``desired``
    the robot's own desired ones (``dq_d``: what franky's motion generator commands)."""
    measured = []
    next_tick = time.monotonic()
    for _ in range(int(round(seconds / arm.dt))):
        arm.step(command(arm))
        if measure:
            measured.append(np.asarray(arm.robot.current_joint_velocities))
        if desired is not None:
            desired.append(np.asarray(arm.robot.state.dq_d))
        if after_step is not None:
            after_step(arm)
        next_tick += arm.dt
        time.sleep(max(0.0, next_tick - time.monotonic()))
    return measured


def joint(index: int, speed: float) -> Callable[[FrankaArm], np.ndarray]:
    v = np.zeros(7)
    v[index] = speed
    return lambda arm: v


def test_a_command_moves_the_arm_no_faster_than_the_limit(franky_sim):
    limits = SafetyLimits(max_joint_velocity=0.3)
    with FrankaArm(franky_sim.host, limits) as arm:
        arm.enabled = True
        q0 = arm.joint_positions()
        desired: list[np.ndarray] = []
        speeds = np.abs(drive(arm, 1.5, joint(0, 1.0), desired=desired))  # asks for 1 rad/s
        moved = arm.joint_positions() - q0
        assert arm.fault is None
        assert np.all(np.abs(arm.last_command) <= arm.velocity_limits + 1e-12)  # the target sent
        assert arm.velocity_limits.max() < 0.3  # room for the generator's overshoot
        # what the robot does: franky-sim's desired and measured speeds are finite differences
        # over its own loop's steps, which grow uneven when that loop runs behind on a loaded
        # machine (up to 0.33 rad/s read here with two trainings beside the tests)
        assert np.abs(desired).max() <= 0.3 * 1.15, np.abs(desired).max()
        assert speeds.max() <= 0.3 * 1.25, speeds.max()
        assert speeds[:, 0].max() >= arm.velocity_limits[0] * 0.9  # it reached its cap ...
        # ... on joint 1 alone (franky-sim's clock runs behind the wall's on a loaded machine,
        # so the distance is checked against the robot's own speeds, not the wall time)
        assert moved[0] > 0.1 and np.abs(moved[1:]).max() < 0.01


def test_acceleration_and_jerk_keep_to_their_fractions_of_the_robots_limits(franky_sim):
    limits = SafetyLimits(acceleration_factor=0.5, jerk_factor=0.1)
    with FrankaArm(franky_sim.host, limits) as arm:
        arm.enabled = True
        acc = np.asarray(arm.robot.joint_acceleration_limit.get())  # [rad/s^2]
        jerk = np.asarray(arm.robot.joint_jerk_limit.get())  # [rad/s^3]
        arm.step(np.zeros(7))
        # the start of a push on joint 1, read as often as the robot reports (1 kHz)
        seen: dict[float, float] = {}
        sent, end = -1.0, time.monotonic() + 0.4
        while time.monotonic() < end:
            if time.monotonic() - sent >= arm.dt:
                arm.step(joint(0, 1.0)(arm))
                sent = time.monotonic()
            state = arm.robot.state
            seen[round(state.time.to_sec(), 4)] = state.dq_d[0]
        t = np.array(sorted(seen))
        speed = np.array([seen[k] for k in t])
        target = arm.velocity_limits[0]
        ramp = t[np.argmax(speed > 0.9 * target)] - t[np.argmax(speed > 1e-3)]  # [s]
        # the quickest 0-to-90% a jerk-limited generator allows: 0.9 v / a, plus a / j for the
        # acceleration's own ramp; at the robot's full limits it would take 0.02 s
        a, j = limits.acceleration_factor * acc[0], limits.jerk_factor * jerk[0]
        quickest = 0.9 * target / a + a / j
        assert ramp >= 0.85 * quickest, (ramp, quickest)
        # then a stop at the loop's rate: the mean acceleration over each period, on the robot's clock
        times, speeds = [], []
        for _ in range(45):
            arm.step(np.zeros(7))
            times.append(robot_time(arm))
            speeds.append(np.asarray(arm.robot.state.dq_d))
            time.sleep(arm.dt)
        mean_acc = np.abs(np.diff(speeds, axis=0)) / np.maximum(np.diff(times), 1e-6)[:, None]
        assert np.all(mean_acc.max(axis=0) <= 1.1 * limits.acceleration_factor * acc), mean_acc.max(axis=0)
        assert arm.fault is None


def test_nothing_moves_while_the_enabling_button_is_up(franky_sim):
    with FrankaArm(franky_sim.host) as arm:
        q0 = arm.joint_positions()
        drive(arm, 1.0, joint(1, 0.3))
        assert np.abs(arm.joint_positions() - q0).max() < 1e-3
        assert np.all(arm.last_command == 0)


def robot_time(arm: FrankaArm) -> float:
    """The robot's own clock [s]: franky-sim's runs slower than the wall's when the machine
    is loaded, and a stop is a matter of the robot's dynamics."""
    return float(arm.robot.state.time.to_sec())


def test_released_the_arm_stops_within_100_ms(franky_sim):
    """Joint 2 has the Panda's lowest acceleration limit: its stop is the slowest."""
    with FrankaArm(franky_sim.host) as arm:
        arm.enabled = True
        drive(arm, 1.0, joint(1, 0.3))
        assert np.abs(arm.robot.current_joint_velocities[1]) > 0.25
        released = robot_time(arm)
        arm.enabled = False
        stopped_at = None

        def watch(a: FrankaArm) -> None:
            nonlocal stopped_at
            if stopped_at is None and np.abs(np.asarray(a.robot.current_joint_velocities)).max() < STILL:
                stopped_at = robot_time(a)

        drive(arm, 0.5, joint(1, 0.3), after_step=watch)
        assert stopped_at is not None and stopped_at - released <= 0.1, (
            None if stopped_at is None else stopped_at - released)


def test_the_hand_slows_at_the_workspace_box_and_never_leaves_it(franky_sim):
    with FrankaArm(franky_sim.host) as probe:
        start, _ = probe.ee_pose()
    top = start[2] + 0.08  # the box's top face 8 cm above the hand
    limits = SafetyLimits(workspace_upper=(0.8, 0.6, float(top)), slow_margin_m=0.05)
    heights = []
    with FrankaArm(franky_sim.host, limits) as arm:
        arm.enabled = True

        def upward(a: FrankaArm) -> np.ndarray:  # straight up at 0.2 m/s, as mode switching would
            jac = site_jacobian(a.model, a.data, a.ee_site, a.arm_dof_adr)
            return dls_velocity(jac, np.array([0.0, 0.0, 0.2, 0.0, 0.0, 0.0]))

        drive(arm, 4.0, upward, after_step=lambda a: heights.append(a.ee_pose()[0][2]))
        assert arm.fault is None
        assert max(heights) <= top + 0.002, max(heights) - top
        assert heights[-1] >= top - 0.02  # it went up to the face, slowing (as distance / margin)


def test_the_reset_takes_the_arm_slowly_to_the_start_pose(franky_sim):
    with FrankaArm(franky_sim.host) as arm:
        arm.enabled = True
        drive(arm, 1.0, joint(0, 0.3))
        arm.reset_arm()
        desired: list[np.ndarray] = []
        deadline = time.monotonic() + 30.0
        while arm.is_resetting and time.monotonic() < deadline:  # the participant's stick is ignored meanwhile
            drive(arm, arm.dt, joint(0, 0.3), measure=False, desired=desired)
        assert not arm.is_resetting and arm.fault is None
        np.testing.assert_allclose(arm.joint_positions(), HOME, atol=0.01)
        assert np.abs(desired).max() <= 0.3 + 1e-6  # no faster than the participant's limit


def test_a_reset_stops_when_the_button_is_let_go_and_goes_on_when_it_is_held(franky_sim):
    still = lambda a: np.zeros(7)  # noqa: E731
    with FrankaArm(franky_sim.host) as arm:
        arm.enabled = True
        drive(arm, 1.0, joint(0, 0.3))
        arm.reset_arm()
        drive(arm, 1.0, still)
        assert arm.is_resetting
        away = np.abs(arm.joint_positions() - HOME).max()
        arm.enabled = False
        drive(arm, 0.3, still)  # the stop
        held_at = arm.joint_positions()
        drive(arm, 0.5, still, measure=False)
        assert arm.fault is None and arm.is_resetting
        # still, from the positions (franky-sim's joint 7 velocity reads up to 0.1 rad/s at rest)
        assert np.abs(arm.joint_positions() - held_at).max() < 0.5 * STILL
        assert np.abs(held_at - HOME).max() > 0.02  # stopped on the way, not at the end
        arm.enabled = True
        deadline = time.monotonic() + 30.0
        while arm.is_resetting and time.monotonic() < deadline:
            drive(arm, 0.1, still, measure=False)
        assert not arm.is_resetting and arm.fault is None
        np.testing.assert_allclose(arm.joint_positions(), HOME, atol=0.01)
        assert away > 0.05


def test_the_gripper_closes_and_opens_while_the_loop_runs_on(franky_sim):
    with FrankaArm(franky_sim.host) as arm:
        opened = arm.gripper_opening()
        arm.toggle_gripper()
        durations = []

        def timed(a: FrankaArm) -> np.ndarray:
            return np.zeros(7)

        t = time.monotonic()
        for _ in range(120):  # 2 s
            started = time.perf_counter()
            arm.step(timed(arm))
            durations.append(time.perf_counter() - started)
            time.sleep(arm.dt)
            if arm.gripper_opening() < 0.01:
                break
        assert arm.gripper_opening() < 0.01, arm.gripper_opening()
        assert max(durations) < 0.1  # a step never waits on the gripper (its move takes about 1 s)
        arm.toggle_gripper()
        drive(arm, 2.0, lambda a: np.zeros(7))
        assert arm.gripper_opening() > opened - 0.005
        assert time.monotonic() - t < 10


def test_a_lost_robot_is_reported_and_nothing_more_is_sent(franky_sim):
    with FrankaArm(franky_sim.host) as arm:
        arm.enabled = True
        drive(arm, 0.5, joint(0, 0.2))
        franky_sim.kill()
        deadline = time.monotonic() + 10.0
        while arm.fault is None and time.monotonic() < deadline:
            drive(arm, 0.1, joint(0, 0.2), measure=False)
        assert arm.fault is not None
        assert np.all(arm.last_command == 0)


def test_a_reflex_stops_the_arm_is_reported_with_the_robots_message_and_recovered(reflex_franky_sim):
    with FrankaArm(reflex_franky_sim.host) as arm:
        arm.enabled = True
        drive(arm, 0.5, joint(0, 0.2))
        reflex_franky_sim.reflex()
        deadline = time.monotonic() + 10.0
        while arm.fault is None and time.monotonic() < deadline:
            drive(arm, 0.1, joint(0, 0.2), measure=False)
        assert arm.fault is not None and "cartesian_reflex" in arm.fault, arm.fault
        held = arm.joint_positions()
        drive(arm, 0.5, joint(0, 0.2), measure=False)  # nothing is sent while the fault stands
        assert np.all(arm.last_command == 0)
        np.testing.assert_allclose(arm.robot.current_joint_positions, held, atol=0.005)
        assert arm.recover() and arm.fault is None
        q0 = arm.joint_positions()
        drive(arm, 0.5, joint(0, 0.2), measure=False)  # recovered: it moves again
        assert arm.fault is None and arm.joint_positions()[0] - q0[0] > 0.03


def test_without_a_real_time_kernel_a_real_arm_is_refused_with_why(franky_sim):
    if Path("/sys/kernel/realtime").exists():
        pytest.skip("this kernel is real-time")
    with pytest.raises(RobotUnavailableError, match="real-time .*PREEMPT_RT"):
        FrankaArm(franky_sim.host, realtime=True)


def test_no_robot_at_the_host_says_so_at_start():
    with pytest.raises(RobotUnavailableError, match="no Franka answers at '127.0.0.97'"):
        FrankaArm("127.0.0.97")


def test_a_robot_another_program_holds_is_reported_not_waited_on(franky_sim):
    with FrankaArm(franky_sim.host):  # holds the robot
        started = time.monotonic()
        with pytest.raises(RobotUnavailableError, match="no other program is connected"):
            FrankaArm(franky_sim.host, connect_timeout_s=3.0)
        assert time.monotonic() - started < 6.0
