"""The per-step Lipschitz projection (compiled power iteration)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from models.layers import ParamSpec
from models.lipschitz import SpectralProjector

SPECS = {"W": ParamSpec((6, 4), 4, constrain_as=(6, 4)), "b": ParamSpec((1, 6), 4)}


def _with_singular_values(values: list[float], seed: int) -> np.ndarray:
    """A (6, 4) matrix with the given singular values and random singular vectors."""
    rng = np.random.default_rng(seed)
    u, _ = np.linalg.qr(rng.normal(size=(6, 4)))
    v, _ = np.linalg.qr(rng.normal(size=(4, 4)))
    return (u * np.asarray(values)) @ v.T


def test_power_iteration_finds_each_members_norm_and_scales_only_those_above_the_bound():
    above, below = _with_singular_values([9.0, 3.0, 1.0, 0.5], 0), _with_singular_values([1.5, 1.0, 0.2, 0.1], 1)
    params = {"W": torch.tensor(np.stack([above, below]), dtype=torch.float32, requires_grad=True),
              "b": torch.zeros(2, 1, 6, requires_grad=True)}
    projector = SpectralProjector(SPECS, params, bound=2.0, iterations=30, seeds=[0, 1])
    projector.project(params)
    w = params["W"].detach().numpy()
    np.testing.assert_allclose(np.linalg.norm(w[0], ord=2), 2.0, rtol=1e-4)
    np.testing.assert_allclose(w[0] * 4.5, above, rtol=1e-4, atol=1e-5)  # scaled, not reshaped
    np.testing.assert_array_equal(w[1], below.astype(np.float32))  # below the bound: untouched
    assert not params["W"].grad_fn  # still the leaf the optimiser updates


def test_one_iteration_per_step_converges_as_steps_repeat():
    """The start vector persists across calls, so repeated one-iteration steps on the
    same matrix approach the exact projection (what training relies on)."""
    w0 = _with_singular_values([4.0, 3.5, 1.0, 0.5], 2)
    params = {"W": torch.tensor(w0[None], dtype=torch.float32, requires_grad=True),
              "b": torch.zeros(1, 1, 6, requires_grad=True)}
    projector = SpectralProjector(SPECS, params, bound=1.0, iterations=1)
    norms = []
    for _ in range(40):
        projector.project(params)
        norms.append(float(np.linalg.norm(params["W"].detach().numpy()[0], ord=2)))
    assert norms[0] > 1.0 + 1e-3  # one iteration underestimates the norm at first
    assert abs(norms[-1] - 1.0) < 1e-3, norms[-5:]


def test_the_projector_refuses_bad_settings():
    params = {"W": torch.zeros(1, 6, 4), "b": torch.zeros(1, 1, 6)}
    with pytest.raises(ValueError, match="bound must be positive"):
        SpectralProjector(SPECS, params, bound=0.0)
    with pytest.raises(ValueError, match="at least one power iteration"):
        SpectralProjector(SPECS, params, bound=1.0, iterations=0)
    with pytest.raises(ValueError, match="one seed per member"):
        SpectralProjector(SPECS, params, bound=1.0, seeds=[0, 1])
