"""The scripted demonstrator: grasp and pour as judged by the study's detectors."""

from __future__ import annotations

import numpy as np
import pytest

from app.sim.demonstrator import Demonstrator
from app.sim.world import World

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def world() -> World:
    return World()


def test_scripted_runs_grab_and_pour(world):
    demo = Demonstrator(world)
    for seed in range(3):
        rec = demo.run(seed)
        assert rec.events["grab"] is not None and rec.events["pour"] is not None, (seed, rec.events)
        assert rec.events["grab"] < rec.events["pour"]
        assert rec.joint_positions.shape == (len(rec.time_s), 7)
        assert np.all(np.diff(rec.time_s) > 0)


def test_participant_reset_keeps_a_held_cup(world):
    demo = Demonstrator(world)
    rec = demo.run(0, stop_after=3)  # grasp and lift: the cup is in the hand
    assert rec.events["grab"] is not None
    world.reset_arm()
    steps = 0
    while world.is_resetting:
        world.step(np.zeros(7))
        steps += 1
    for _ in range(30):
        world.step(np.zeros(7))
    np.testing.assert_allclose(world.joint_positions(), world.home, atol=0.02)
    ee, _ = world.ee_pose()
    cup, _ = world.body_pose("cup")
    assert np.linalg.norm(cup - ee) < 0.08  # still in the hand
    assert cup[2] > 0.2  # not dropped
    assert steps > 10  # a motion, not a teleport
