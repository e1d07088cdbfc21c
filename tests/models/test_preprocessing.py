"""Preprocessing (``--normalise``, ``--position-scale``): what it fits, that map files record
it and load it back, and that training without normalisation recovers a known linear map."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from app.cli.main import main
from models import DataError, MapFileError, load_map
from models.data import Demonstrations, load_demonstrations, prepare_tuples
from models.deploy import META_FILE, deploy, load_member, save_map
from models.preprocessing import Preprocessing
from models.training import TrainConfig, train_ensemble

A = np.array([[1.0, 0.0], [0.5, 1.0], [0.0, -1.0], [0.2, 0.3], [-0.4, 0.1], [0.0, 0.5], [0.3, -0.2]])
MAPS = Path(__file__).resolve().parents[2] / "maps"
CM = np.array([100.0, 100.0, 100.0, 1, 1, 1, 1])  # pose data: positions in cm, a quaternion


def linear_pose_demos(n: int = 8, length: int = 200, seed: int = 0) -> np.ndarray:
    """(n, length, 7) trajectories of x_{t+1} = x_t + A a_t (a smooth 2-D a_t), in metres,
    then the position columns in cm as RoboTasks9 has them: xdot = CM * A (sum of 3 a)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        phase, turn = rng.uniform(0, 2 * np.pi), rng.uniform(-0.05, 0.05)
        angles = phase + turn * np.arange(length - 1)
        a = 0.15 * np.stack([np.cos(angles), np.sin(angles)], 1)  # (T-1, 2), about 0.5 m per xdot
        x0 = rng.uniform(-0.5, 0.5, 7)
        out.append(np.vstack([x0, x0 + np.cumsum(a @ A.T, 0)]))
    return np.stack(out) * CM


@pytest.fixture(scope="module")
def pose_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("pose") / "linear.npy"
    np.save(path, linear_pose_demos())
    return path


def test_none_keeps_data_units_and_the_position_scale_sets_them(pose_file):
    demos = load_demonstrations(pose_file)
    assert demos.position_columns == (0, 1, 2)
    standard = prepare_tuples(demos).normalisation
    scaled = prepare_tuples(demos, preprocessing=Preprocessing("standard", 0.01)).normalisation
    for name in ("x_mean", "x_std", "xdot_scale"):  # standardising undoes any scale
        np.testing.assert_allclose(getattr(scaled, name), getattr(standard, name), rtol=1e-12)
    none = prepare_tuples(demos, preprocessing=Preprocessing("none")).normalisation
    np.testing.assert_array_equal(none.x_std, np.ones(7))
    np.testing.assert_array_equal(none.x_mean, np.zeros(7))
    metres = prepare_tuples(demos, preprocessing=Preprocessing("none", 0.01))
    np.testing.assert_allclose(metres.normalisation.x_std, CM)  # x_n = x / 100 on positions: metres
    np.testing.assert_allclose(metres.normalisation.xdot_scale, CM)
    assert metres.fingerprint.endswith("-none-p0.01") and not prepare_tuples(demos).fingerprint.endswith("p1")


def test_bad_choices_and_a_scale_without_positions_are_named(tmp_path):
    with pytest.raises(DataError, match="unknown normalisation 'minmax'; choose standard or none"):
        Preprocessing("minmax")
    with pytest.raises(DataError, match="positive number"):
        Preprocessing("none", 0.0)
    joints = Demonstrations("q", [np.random.default_rng(0).normal(size=(50, 7))], "demos.npz",
                            state_keys=("joint_positions",))
    with pytest.raises(DataError, match="position columns .* demos.npz has none"):
        prepare_tuples(joints, preprocessing=Preprocessing("none", 0.01))
    assert Preprocessing.from_json(None) == Preprocessing()  # map files from before the choice
    with pytest.raises(DataError, match="map.json: unknown normalisation"):
        Preprocessing.from_json({"normalise": "minmax", "position_scale": 1})


def test_the_preprocessing_round_trips_through_save_and_load(pose_file, tmp_path):
    splits = prepare_tuples(load_demonstrations(pose_file), preprocessing=Preprocessing("none", 0.01))
    member = train_ensemble("noah", [splits], [0], TrainConfig(epochs=2), progress=False)[0]
    folder = save_map(member, tmp_path / "m")
    meta = json.loads((folder / META_FILE).read_text())
    assert meta["preprocessing"] == {"normalise": "none", "position_scale": 0.01}
    assert "positions times 0.01" in meta["scores"]["units"]
    m = load_map(folder, dtype=np.float64)
    assert m.preprocessing == Preprocessing("none", 0.01)
    np.testing.assert_allclose(m.state_scale, CM)
    x, xdot = splits.test
    a = m.encode(x, xdot)  # data units in, data units out, as before saving
    np.testing.assert_allclose(m(x, a), deploy(member)(x, a), rtol=1e-5, atol=1e-7)
    # the cache gives it back only for the same preprocessing
    assert load_member(folder, "noah", splits, 0, member.config) is not None
    standard = prepare_tuples(load_demonstrations(pose_file))
    assert load_member(folder, "noah", standard, 0, member.config) is None
    (folder / META_FILE).write_text(json.dumps({**meta, "preprocessing": {"normalise": "z"}}))
    with pytest.raises(MapFileError, match="'preprocessing' must have 'normalise' and 'position_scale'"):
        load_map(folder)


def test_a_map_file_from_before_the_choice_loads_as_standard():
    meta = json.loads((MAPS / "noah" / META_FILE).read_text())
    assert "preprocessing" not in meta  # trained before it was recorded
    m = load_map(MAPS / "noah")
    assert m.preprocessing == Preprocessing("standard", 1.0)
    np.testing.assert_allclose(m.state_scale, meta["normalisation"]["x_std"], rtol=1e-6)


@pytest.mark.slow
def test_normalise_none_recovers_a_known_linear_map_in_metres(pose_file, tmp_path):
    """`train --normalise none --position-scale 0.01` on data of a known linear map: the map
    reconstructs held-out velocities (data units in and out), its directions span A's columns,
    and the MSE it records is in metres."""
    out = tmp_path / "scl"
    assert main(["train", "--data", str(pose_file), "--variant", "scl", "--epochs", "40",
                 "--normalise", "none", "--position-scale", "0.01",
                 "--out", str(out), "--json", str(tmp_path / "r.json")]) == 0
    m = load_map(out, dtype=np.float64)
    np.testing.assert_array_equal(m.velocity_scale, CM)
    splits = prepare_tuples(load_demonstrations(pose_file), preprocessing=m.preprocessing)
    x, xdot = splits.test
    err = m(x, m.encode(x, xdot)) - xdot
    in_metres = ((err / CM) ** 2).mean()
    assert in_metres <= 0.03 * ((xdot / CM) ** 2).mean(), in_metres
    assert json.loads((tmp_path / "r.json").read_text())["test_mse"] == pytest.approx(in_metres, rel=0.05)
    # the map's directions in metres lie in the span of A
    cols = np.stack([m(x[:50], np.tile(e, (50, 1))) / CM for e in np.eye(2) * 1e-3], -1)  # (50, 7, 2)
    q, _ = np.linalg.qr(A)
    outside = cols - q @ (q.T @ cols)
    assert np.linalg.norm(outside) <= 0.1 * np.linalg.norm(cols), np.linalg.norm(outside) / np.linalg.norm(cols)


@pytest.mark.slow
def test_eval_trains_with_the_choice_and_keeps_its_maps_apart(robottasks9, tmp_path, capsys):
    maps = tmp_path / "maps"
    common = ["eval", "regression", "--data", str(robottasks9), "--tasks", "pouring", "--variants", "scl",
              "--seeds", "1", "--epochs", "1", "--maps", str(maps)]
    assert main([*common, "--normalise", "none", "--position-scale", "0.01", "--json", str(tmp_path / "r.json")]) == 0
    assert "positions times 0.01" in capsys.readouterr().out  # the table says its units
    meta = json.loads((maps / "pouring" / "scl.none-p0.01" / "seed0" / META_FILE).read_text())
    assert meta["preprocessing"] == {"normalise": "none", "position_scale": 0.01}
    assert json.loads((tmp_path / "r.json").read_text())["config"]["preprocessing"]["normalise"] == "none"
    assert main(common) == 0  # the default trains its own map beside it, reusing nothing
    assert "reused" not in capsys.readouterr().err
    assert (maps / "pouring" / "scl" / "seed0" / META_FILE).is_file()
    assert main([*common, "--normalise", "none", "--position-scale", "0.01"]) == 0
    assert "1 of 1 maps reused" in capsys.readouterr().err
