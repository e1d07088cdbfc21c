"""The default maps, trained on the scripted demonstrations, can do the task.

A scripted stick policy steers each map toward the via-points of demonstrations
(held-out ones are not needed: the maps are judged on driving, not on fitting);
the study's own detectors judge grab, pour and dispose.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from app.sim.controllers import ActionMapControl
from app.sim.demo_file import read_demo_file
from app.sim.stick_policy import ViaPointStickPolicy, joint_scale, stick_fan, via_points
from app.sim.world import World
from models import load_map

MAPS = Path(__file__).resolve().parents[3] / "maps"


def test_via_points_include_the_gripper_changes():
    trajs, _ = read_demo_file(MAPS / "demos.npz")
    points = via_points(trajs[0], every_s=0.5)
    closed = [p.gripper_closed for p in points]
    assert closed[0] is False and True in closed and closed[-1] is False  # grasp, then release
    assert len(points) >= trajs[0].time_s[-1] / 0.5


def test_stick_fan_covers_every_direction_and_zero():
    fan = stick_fan(8, (1.0, 0.5))
    assert fan.shape == (17, 2)
    np.testing.assert_allclose(np.linalg.norm(fan[:8], axis=1), 1.0)
    assert np.all(fan[-1] == 0)


def test_the_yardstick_is_the_demonstrations_spread_whatever_the_map():
    trajs, _ = read_demo_file(MAPS / "demos.npz")
    scale = joint_scale(trajs)
    np.testing.assert_allclose(scale, np.concatenate([t.joint_positions for t in trajs]).std(axis=0))
    assert np.all((scale > 0.2) & (scale < 1.0))  # rad: not the 1 rad of an unnormalised map's unit
    control = ActionMapControl(load_map(MAPS / "scl"))
    with pytest.raises(ValueError, match="7 positive joint units"):
        ViaPointStickPolicy(World(), control, np.zeros(7))


@pytest.mark.slow
@pytest.mark.parametrize("variant", ["noah", "ae_loss", "scl"])
def test_each_default_map_does_the_task_under_a_stick_policy(variant):
    trajs, _ = read_demo_file(MAPS / "demos.npz")
    world = World()
    policy = ViaPointStickPolicy(world, ActionMapControl(load_map(MAPS / variant)), joint_scale(trajs))
    results = []
    for traj in trajs[::8]:  # 4 demonstrations
        world.reset_scene()
        results.append(policy.run(traj)["events"])
    grabbed = sum(r["grab"] is not None for r in results)
    complete = sum(all(v is not None for v in r.values()) for r in results)
    assert grabbed >= 3 and complete >= 2, results


@pytest.mark.slow
def test_drive_command_reports_success_per_map(tmp_path):
    import json

    from app.cli.main import main

    out = tmp_path / "drive.json"
    assert main(["drive", str(MAPS / "noah"), "--demos", str(MAPS / "demos.npz"), "--every", "16",
                 "--json", str(out)]) == 0
    report = json.loads(out.read_text())
    assert report["demonstrations"] == 2
    entry = report["maps"][str(MAPS / "noah")]
    assert entry["variant"] == "noah" and len(entry["runs"]) == 2
    rates = entry["success_rate"]
    assert set(rates) == {"grab", "pour", "dispose", "complete"}
    assert rates["complete"] == sum(all(v is not None for v in r["events"].values())
                                    for r in entry["runs"]) / 2
