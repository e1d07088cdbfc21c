"""Simulated teleoperation (Fig. 5): the paper's sampling draws N(0, I) times the norm at
every step, the disc sampling once per trajectory, and each model is also given at its best norm."""

from __future__ import annotations

import numpy as np
import pytest

from models.deploy import deploy
from models.evaluation.simteleop import reach, simteleop


@pytest.fixture(scope="module")
def noah(quick_members):
    return deploy(quick_members["noah"])


def _actions_seen(m, trajectory, sampling: str, n_actions: int = 200) -> list[np.ndarray]:
    seen: list[np.ndarray] = []

    def recording(x, a):
        seen.append(a.copy())
        return m(x, a)

    reach(recording, m, trajectory, 0.5, n_actions=n_actions, via_every=20, sampling=sampling)
    return seen


def test_gaussian_actions_are_drawn_at_every_step_with_the_norm_as_std(noah, synthetic_splits):
    trajectory = synthetic_splits.demos.trajectories[0]
    gaussian = _actions_seen(noah, trajectory, "gaussian")
    assert not np.array_equal(gaussian[0], gaussian[1])
    sticks = np.concatenate(gaussian) / noah.stick_scale
    np.testing.assert_allclose(sticks.std(0), 0.5, rtol=0.05)  # N(0, I) times the norm
    assert np.abs(sticks).max() > 1.0  # not held inside a disc
    disc = _actions_seen(noah, trajectory, "disc")
    assert all(np.array_equal(d, disc[0]) for d in disc)  # drawn once
    assert (np.linalg.norm(disc[0] / noah.stick_scale, axis=1) <= 0.5 + 1e-6).all()
    with pytest.raises(ValueError, match="unknown action sampling 'grid'"):
        reach(noah, noah, trajectory, 0.5, sampling="grid")


def test_each_map_is_given_at_its_best_norm(noah, synthetic_splits):
    norms = [0.25, 1.0, 2.0]
    out = simteleop(noah, synthetic_splits.demos.trajectories[:2], norms, n_actions=8, via_every=50)
    assert out["sampling"] == "gaussian"
    for name in ("nonlinear", "linearised"):
        best = out[name]["best"]
        i = int(np.argmin(out[name]["distance_mean"]))
        assert best["stick_norm"] == norms[i] and best["distance_mean"] == min(out[name]["distance_mean"])
