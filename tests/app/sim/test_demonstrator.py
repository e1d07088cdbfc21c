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


def test_scripted_demonstrator_completes_the_task_over_10_seeds(world):
    demo = Demonstrator(world)
    runs = [demo.run(seed) for seed in range(10)]
    complete = [r for r in runs if r.complete]
    assert len(complete) >= 9, [r.events for r in runs]
    for rec in complete:
        assert rec.events["grab"] < rec.events["pour"] < rec.events["dispose"]
        assert rec.joint_positions.shape == (len(rec.time_s), 7)
        assert np.all(np.diff(rec.time_s) > 0)


def test_detectors_ignore_a_scripted_near_miss(world):
    # the same script, but the pour 20 cm past the container and the release 18 cm past the bin
    rec = Demonstrator(world).run(0, pour_shift=(0.2, 0.0), release_shift=(0.18, 0.0))
    assert rec.events["grab"] is not None
    assert rec.events["pour"] is None and rec.events["dispose"] is None, rec.events
    cup, _ = world.body_pose("cup")
    assert cup[2] < 0.05  # it was released: on the table beside the bin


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
