"""Linearity (paper Fig. 4): cosine similarity of f(x, a) and its linearisation
f(x, 0) + J_a f(x, 0) a, as the action norm grows.

The paper's axis is the latent action's norm ||a||; where the data's own latents lie
(:func:`data_latent_norms`) says which part of that axis a user ever reaches. The stick
axis (``a`` = the calibrated latent of a stick deflection ``s``) is the one the live page uses.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from models.deploy import DeployedMap
from models.evaluation.sampling import circle_sticks, jacobian_at_zero

Axis = Literal["latent", "stick"]


def linearity_curve(m: DeployedMap, states: np.ndarray, norms: np.ndarray, seed: int = 0,
                    axis: Axis = "stick") -> dict:
    """Mean and std over ``states`` (N, state_dim) of the cosine similarity at each norm in
    ``norms``: of the latent action itself (``axis="latent"``, a uniform on the circle of
    that radius) or of the stick deflection (``"stick"``, 1 = full deflection)."""
    rng = np.random.default_rng(seed)
    f0, jac = jacobian_at_zero(m, states, m.action_dim)
    means, stds = [], []
    for r in norms:
        on_circle = circle_sticks(len(states), float(r), rng)
        a = on_circle if axis == "latent" else m.latent_from_stick(on_circle)
        f = m(states, a) / m.velocity_scale
        lin = (f0 + (jac @ a[:, :, None])[:, :, 0]) / m.velocity_scale
        cos = (f * lin).sum(1) / np.maximum(np.linalg.norm(f, axis=1) * np.linalg.norm(lin, axis=1), 1e-12)
        means.append(float(cos.mean()))
        stds.append(float(cos.std()))
    key = "latent_norms" if axis == "latent" else "stick_norms"
    return {key: [float(r) for r in norms], "cosine_mean": means, "cosine_std": stds}


def data_latent_norms(m: DeployedMap, x: np.ndarray, xdot: np.ndarray) -> dict:
    """The median and 95th percentile of ||g(x, xdot)||, the latents the encoder gives the
    demonstrations ``x`` (N, state_dim), ``xdot`` (N, velocity_dim) in data units."""
    norms = np.linalg.norm(m.encode(x, xdot), axis=1)
    return {"median": float(np.median(norms)), "p95": float(np.percentile(norms, 95))}


def across_seeds(curves: list[dict]) -> dict:
    """Several seeds' curves of one variant (the same norms) -> the mean over seeds of each
    seed's mean cosine, their std over seeds, and every seed's curve."""
    key = "latent_norms" if "latent_norms" in curves[0] else "stick_norms"
    per_seed = np.array([c["cosine_mean"] for c in curves])
    return {key: curves[0][key], "cosine_mean": per_seed.mean(0).tolist(),
            "cosine_std_over_seeds": per_seed.std(0).tolist(), "seeds": len(curves),
            "cosine_mean_per_seed": per_seed.tolist()}
