"""A trial's samples as poses of the task scene, and the replay's clock."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from app.sim.replay import FINGER_OPEN, FINGER_SPEED, FLAG_GRIPPER_CLOSED, ReplayError, ReplayPoses, ReplayTrack
from app.sim.viewer.replay import ReplayClock
from app.sim.world import World


@pytest.fixture(scope="module")
def world() -> World:
    return World()


def still_track(world: World, n: int = 120, **changes) -> ReplayTrack:
    """``n`` samples at 60 Hz of the start pose (arm, cup), with ``changes`` to the arrays."""
    cup_pos, cup_quat = world.body_pose("cup")
    arrays: dict[str, Any] = dict(t=np.arange(n) / 60.0, stick=np.zeros((n, 2)), buttons=np.zeros(n, np.int64),
                  flags=np.zeros(n, np.int64), q=np.tile(world.joint_positions(), (n, 1)),
                  ee_pos=np.tile(world.ee_pose()[0], (n, 1)), cup_pos=np.tile(cup_pos, (n, 1)),
                  cup_quat=np.tile(cup_quat, (n, 1)))
    arrays.update(changes)
    return ReplayTrack(**arrays)


def test_bad_samples_say_what_is_wrong(world):
    with pytest.raises(ReplayError, match="at least one sample"):
        still_track(world, 0)
    with pytest.raises(ReplayError, match=r"q has shape \(10, 6\), expected \(10, 7\)"):
        still_track(world, 10, q=np.zeros((10, 6)))
    t = np.arange(10) / 60.0
    t[4] = 0.0
    with pytest.raises(ReplayError, match="time goes back at sample 4"):
        still_track(world, 10, t=t)


def test_the_sample_shown_at_a_time_is_the_last_one_before_it(world):
    track = still_track(world, 60)
    assert [track.index_at(t) for t in (-1.0, 0.0, 0.5 / 60, 1 / 60, 0.5, 10.0)] == [0, 0, 0, 1, 30, 59]


def test_a_sample_poses_the_arm_the_cup_and_its_contents(world):
    n = 60
    q = np.tile(world.joint_positions(), (n, 1))
    q[:, 0] += np.linspace(0.0, 0.6, n)  # the base joint turns
    cup_pos, _ = world.body_pose("cup")
    cups = np.tile(cup_pos, (n, 1))
    cups[:, 2] += np.linspace(0.0, 0.1, n)  # the cup is lifted 10 cm
    poses = ReplayPoses(still_track(world, n, q=q, cup_pos=cups), world)
    hand, cup = world.model.body("hand").id, world.model.body("cup").id
    ball = world.model.body("ball0").id
    poses.show(59)
    assert poses.data.qpos[world.arm_qpos_adr] == pytest.approx(q[59])
    assert poses.data.xpos[cup] == pytest.approx(cups[59])
    assert poses.data.xpos[ball] - world.data.xpos[ball] == pytest.approx([0, 0, 0.1], abs=1e-4)  # in the cup
    assert np.linalg.norm(poses.data.xpos[hand] - world.data.xpos[hand]) > 0.1  # the arm turned
    with pytest.raises(ReplayError, match="sample 60 is outside the trial's 60 samples"):
        poses.show(60)


def test_the_contents_are_in_the_container_after_the_pour(world):
    track = still_track(world, 60)
    poured = ReplayPoses(ReplayTrack(**{**track.__dict__, "pour_s": 0.5}), world)
    cx, cy = world.scene.container_pos
    balls = [world.model.body(f"ball{i}").id for i in range(world.scene.n_spheres)]
    poured.show(20)
    assert poured.data.xpos[balls][:, :2] == pytest.approx(world.data.xpos[balls][:, :2], abs=1e-3)
    poured.show(40)
    inside = np.abs(poured.data.xpos[balls][:, :2] - (cx, cy)).max()
    assert inside < world.scene.container_half and (poured.data.xpos[balls][:, 2] < 0.06).all()


def test_the_fingers_close_at_the_gripper_speed_when_commanded(world):
    flags = np.zeros(60, np.int64)
    flags[30:] = FLAG_GRIPPER_CLOSED
    ee = np.tile([0.3, 0.3, 0.5], (60, 1))  # far from the cup: nothing between the fingers
    poses = ReplayPoses(still_track(world, 60, flags=flags, ee_pos=ee), world)
    assert poses.fingers[:30] == pytest.approx(FINGER_OPEN)
    assert poses.fingers[30:] == pytest.approx(np.maximum(FINGER_OPEN - FINGER_SPEED * np.arange(1, 31) / 60, 0))


def test_the_clock_plays_pauses_seeks_and_stops_at_the_end():
    clock = ReplayClock(4.0)
    assert clock.position(10.0) == 0.0 and not clock.playing
    clock.play(10.0)
    assert clock.position(11.0) == pytest.approx(1.0)
    clock.set_speed(2.0, 11.0)
    assert clock.position(11.5) == pytest.approx(2.0)
    clock.pause(11.5)
    assert clock.position(20.0) == pytest.approx(2.0)
    clock.seek(3.5, 20.0)
    clock.play(20.0)
    assert clock.position(25.0) == 4.0 and not clock.playing  # stopped at the end
    clock.play(25.0)  # from the end: from the start again
    assert clock.position(25.5) == pytest.approx(1.0)
    clock.seek(-3.0, 26.0)
    assert clock.position(26.0) == 0.0
    with pytest.raises(ReplayError, match="3 is not one of 0.25, 0.5, 1.0, 2.0, 4.0"):
        clock.set_speed(3, 26.0)
    with pytest.raises(ReplayError, match="finite number"):
        clock.seek(float("nan"), 26.0)
