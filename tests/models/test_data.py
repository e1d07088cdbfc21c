"""Loading demonstrations, differencing, the 90/5/5 split and the normalisation."""

from __future__ import annotations

import numpy as np
import pytest

from models import DataError
from models.data import finite_differences, list_tasks, load_demonstrations, prepare_tuples

TASKS = ["bottle2shelf", "openbox", "platestandingtolying", "pouring", "scoop"]


def test_robottasks9_folder_is_read_where_it_lies(robottasks9):
    assert list_tasks(robottasks9) == TASKS
    demos = load_demonstrations(robottasks9, task="pouring")
    assert len(demos.trajectories) == 9 and demos.trajectories[0].shape == (1000, 7)
    splits = prepare_tuples(demos, k=3)
    n = 9 * 997
    sizes = [len(s[0]) for s in (splits.train, splits.validation, splits.test)]
    assert sum(sizes) == n
    assert sizes[0] == pytest.approx(0.9 * n, abs=9) and sizes[2] == pytest.approx(0.05 * n, abs=9)
    # normalisation is fitted on train only: standardised train states
    x = (splits.train[0] - splits.normalisation.x_mean) / splits.normalisation.x_std
    np.testing.assert_allclose(x.mean(0), 0, atol=1e-9)
    np.testing.assert_allclose(x.std(0), 1, atol=1e-9)
    assert splits.fingerprint == prepare_tuples(load_demonstrations(robottasks9, task="pouring")).fingerprint


def test_folder_with_several_tasks_needs_a_task(robottasks9):
    with pytest.raises(DataError, match="choose one with --task"):
        load_demonstrations(robottasks9)
    with pytest.raises(DataError, match="tasks there: bottle2shelf"):
        load_demonstrations(robottasks9, task="juggling")


def test_finite_differences_span_k_samples():
    traj = np.arange(10.0)[:, None] ** 2
    x, xdot = finite_differences(traj, 3)
    assert len(x) == 7
    np.testing.assert_array_equal(xdot[:, 0], traj[3:, 0] - traj[:-3, 0])


def test_splits_are_disjoint_and_cover_every_demonstration():
    traj = np.stack([np.arange(200.0), np.zeros(200)], 1)
    from models.data import Demonstrations
    splits = prepare_tuples(Demonstrations("t", [traj, traj + 1000], "mem"), k=1)
    parts = [set(s[0][:, 0]) for s in (splits.train, splits.validation, splits.test)]
    assert not (parts[0] & parts[1]) and not (parts[0] & parts[2]) and not (parts[1] & parts[2])
    for part in parts:
        assert any(v < 1000 for v in part) and any(v >= 1000 for v in part)


def test_project_npz_demonstrations(tmp_path):
    rng = np.random.default_rng(0)
    q = rng.normal(size=(250, 7))
    path = tmp_path / "demos.npz"
    np.savez(path, joint_positions=q, gripper=rng.uniform(0, 0.08, 250), lengths=np.array([100, 150]),
             sample_period_s=np.array(1 / 60))
    demos = load_demonstrations(path)
    assert [len(t) for t in demos.trajectories] == [100, 150] and demos.sample_period_s == pytest.approx(1 / 60)
    with_gripper = load_demonstrations(path, state_keys=("joint_positions", "gripper"))
    assert with_gripper.state_dim == 8


@pytest.mark.parametrize("arrays, message", [
    ({"joint_positions": np.zeros((10, 7))}, "missing arrays \\['lengths'\\]"),
    ({"joint_positions": np.zeros((10, 7)), "lengths": np.array([4, 4])}, "summing to 10"),
    ({"joint_positions": np.full((10, 7), np.nan), "lengths": np.array([10])}, "non-finite values"),
])
def test_bad_npz_files_are_named(tmp_path, arrays, message):
    path = tmp_path / "bad.npz"
    np.savez(path, **arrays)
    with pytest.raises(DataError, match=message):
        load_demonstrations(path)


def test_bad_npy_files_are_named(tmp_path):
    np.save(tmp_path / "flat.npy", np.zeros((10, 7)))
    with pytest.raises(DataError, match=r"expected shape \(demonstrations, samples, dim\), got \(10, 7\)"):
        load_demonstrations(tmp_path / "flat.npy")
    (tmp_path / "junk.npy").write_bytes(b"junk")
    with pytest.raises(DataError, match="not a readable"):
        load_demonstrations(tmp_path / "junk.npy")
    with pytest.raises(DataError, match="not found"):
        load_demonstrations(tmp_path / "missing.npy")
    short = tmp_path / "short.npy"
    np.save(short, np.zeros((2, 4, 7)))
    with pytest.raises(DataError, match="too few"):
        prepare_tuples(load_demonstrations(short))
