"""The 3-D view of a session on a real arm is its digital twin: the measured joints and
gripper, no simulated scene."""

from __future__ import annotations

import time

import numpy as np
import pytest

from app.live.clock import ManualClock
from app.live.runtime import SessionRuntime
from app.robot.franka import FrankaArm

pytestmark = pytest.mark.timeout(120)


def test_the_view_shows_the_measured_arm_and_no_scene(franky_sim):
    with SessionRuntime(world=FrankaArm(franky_sim.host), clock=ManualClock()) as runtime:
        arm, stream = runtime.world, runtime.stream
        names = stream.node_names
        assert any(n.endswith("/link7") for n in names) and any("finger" in n for n in names)
        assert not [n for n in names if any(w in n for w in ("cup", "ball", "bin", "container", "table"))]
        link1 = arm.model.body("link1").id
        before, q_before = np.array(stream.handles[link1].wxyz), arm.joint_positions()
        arm.enabled = True
        v = np.zeros(7)
        v[0] = 0.25
        for _ in range(60):  # 1 s on the robot's own clock, joint 1 turning
            arm.step(v)
            time.sleep(arm.dt)
        runtime.step(3)  # the loop reads the robot and pushes the twin's poses
        after = np.array(stream.handles[link1].wxyz)
        turned = 2 * np.arccos(min(1.0, abs(float(before @ after))))  # [rad]
        measured = abs(arm.joint_positions()[0] - q_before[0])  # joint 1 turns link 1 about its axis
        assert turned > 0.1 and turned == pytest.approx(measured, abs=0.01), (turned, measured)
        assert runtime.stats()["frames"] >= 1
