"""Demonstration files: the generator's report, the file format, training on it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from app.cli.main import main
from app.sim.demo_file import DemoFileError, Trajectory, read_demo_file, write_demo_file
from models.data import load_demonstrations, prepare_tuples


def _traj(n: int, grab: float | None = 1.0) -> Trajectory:
    t = np.arange(n) / 15.0
    return Trajectory(np.outer(t, np.arange(1, 8)), np.full(n, 0.04), t,
                      {"grab": grab, "pour": None, "dispose": 2.0})


def test_file_round_trips_and_models_can_read_it(tmp_path):
    path = write_demo_file(tmp_path / "d.npz", [_traj(20), _traj(31, grab=None)], 1 / 15, "test")
    back, period = read_demo_file(path)
    assert period == pytest.approx(1 / 15)
    assert [len(t.time_s) for t in back] == [20, 31]
    assert back[0].events == {"grab": 1.0, "pour": None, "dispose": 2.0}
    assert back[1].events["grab"] is None
    np.testing.assert_allclose(back[1].joint_positions, _traj(31).joint_positions)
    demos = load_demonstrations(path)
    assert demos.sample_period_s == pytest.approx(1 / 15) and demos.state_dim == 7
    assert len(prepare_tuples(demos, k=3).train[0]) > 30


def test_bad_trajectories_are_refused_and_nothing_is_written(tmp_path):
    bad = Trajectory(np.zeros((5, 6)), np.zeros(5), np.arange(5.0), {})
    with pytest.raises(DemoFileError, match="trajectory 1: expected"):
        write_demo_file(tmp_path / "d.npz", [_traj(5), bad], 0.1, "test")
    with pytest.raises(DemoFileError, match="must end in .npz"):
        write_demo_file(tmp_path / "d.csv", [_traj(5)], 0.1, "test")
    assert list(tmp_path.iterdir()) == []


def test_unreadable_file_names_itself(tmp_path):
    p = tmp_path / "broken.npz"
    p.write_bytes(b"not a zip")
    with pytest.raises(DemoFileError, match="broken.npz"):
        read_demo_file(p)


@pytest.mark.slow
def test_demos_generate_writes_a_file_and_a_report(tmp_path):
    out, report_path = tmp_path / "demos.npz", tmp_path / "report.json"
    assert main(["demos", "generate", "--n", "2", "--seed", "3", "--out", str(out),
                 "--json", str(report_path)]) == 0
    report = json.loads(report_path.read_text())
    assert len(report["trajectories"]) == 2 and report["trajectories_written"] == 2
    assert report["success_rate"]["complete"] == 1.0
    trajs, period = read_demo_file(out)
    assert period == pytest.approx(1 / 15)
    rows = report["trajectories"]
    assert [r["samples"] for r in rows] == [len(t.time_s) for t in trajs]
    assert report["tuples_written"] == sum(r["samples"] - 3 for r in rows)
    assert rows[0]["seed"] != rows[1]["seed"]
