"""Linearity (paper Fig. 4): cosine similarity of f(x, a) and its linearisation
f(x, 0) + J_a f(x, 0) a, as the stick norm ||s|| grows (a = calibrated latent of s)."""

from __future__ import annotations

import numpy as np

from models.deploy import DeployedMap
from models.evaluation.sampling import circle_sticks, jacobian_at_zero


def linearity_curve(m: DeployedMap, states: np.ndarray, norms: np.ndarray, seed: int = 0) -> dict:
    """Mean and std over states of the cosine similarity at each stick norm in ``norms``."""
    rng = np.random.default_rng(seed)
    f0, jac = jacobian_at_zero(m, states, m.action_dim)
    means, stds = [], []
    for r in norms:
        a = m.latent_from_stick(circle_sticks(len(states), float(r), rng))
        f = m(states, a) / m.velocity_scale
        lin = (f0 + (jac @ a[:, :, None])[:, :, 0]) / m.velocity_scale
        cos = (f * lin).sum(1) / np.maximum(np.linalg.norm(f, axis=1) * np.linalg.norm(lin, axis=1), 1e-12)
        means.append(float(cos.mean()))
        stds.append(float(cos.std()))
    return {"stick_norms": [float(r) for r in norms], "cosine_mean": means, "cosine_std": stds}
