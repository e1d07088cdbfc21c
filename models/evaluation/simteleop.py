"""Simulated teleoperation (paper Fig. 5).

A simulated user reaches the end of a demonstration through its via-points, choosing at
every step the best of n sampled actions, ``a_t = argmin_a ||x_goal - x_t - nu f(x_t, a)||^2``,
the actions drawn by ``sampling`` (``gaussian``, the paper's, or ``disc``). The same runs
with the map's linearisation at a = 0, and :func:`simteleop` gives each of the two at its
best norm, as the paper's Fig. 5(a). More: docs/design.md section 1.2 and
"models/evaluation/simteleop.py".
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from models.deploy import DeployedMap
from models.evaluation.sampling import disc_sticks, gaussian_sticks, jacobian_at_zero

Map = Callable[[np.ndarray, np.ndarray], np.ndarray]
SAMPLINGS = ("gaussian", "disc")


def linearised(m: DeployedMap) -> Map:
    """The map's linearisation at a = 0, recomputed at every state."""
    def f(x: np.ndarray, a: np.ndarray) -> np.ndarray:
        f0, jac = jacobian_at_zero(m, x[:1], m.action_dim)
        return f0 + (jac @ a[:, :, None])[:, :, 0]
    return f


def reach(f: Map, m: DeployedMap, trajectory: np.ndarray, stick_norm: float, n_actions: int = 64,
          via_every: int = 100, slack: float = 1.5, seed: int = 0, sampling: str = "gaussian") -> float:
    """Final distance to the trajectory's end (training units of x) after following its via-points.

    trajectory: (T, state_dim); one step moves by nu f with nu = 1/k (about one sample),
    and each via-point gets ``slack * via_every`` steps; ``sampling``: see the module text."""
    if sampling not in SAMPLINGS:
        raise ValueError(f"unknown action sampling {sampling!r}; choose {' or '.join(SAMPLINGS)}")
    rng = np.random.default_rng(seed)
    actions = m.latent_from_stick(disc_sticks(n_actions, stick_norm, rng))
    nu = 1.0 / m.k
    scale = m.state_scale
    via = list(trajectory[via_every::via_every]) + [trajectory[-1]]
    x = trajectory[0].copy()
    for goal in via:
        for _ in range(int(slack * via_every)):
            if sampling == "gaussian":
                actions = m.latent_from_stick(gaussian_sticks(n_actions, stick_norm, rng))
            cand = x + nu * f(np.repeat(x[None], n_actions, 0), actions)
            x = cand[np.argmin((((goal - cand) / scale) ** 2).sum(1))]
    return float(np.linalg.norm((trajectory[-1] - x) / scale))


def simteleop(m: DeployedMap, trajectories: list[np.ndarray], stick_norms: list[float],
              n_actions: int = 64, via_every: int = 100, seed: int = 0, sampling: str = "gaussian") -> dict:
    """Final distances per stick norm for the map and its linearisation (mean, std over
    trajectories), and each at its best norm: ``{name: {..., "best": {"stick_norm",
    "distance_mean", "distance_std"}}}`` with name ``nonlinear`` or ``linearised``."""
    out: dict = {"stick_norms": list(map(float, stick_norms)), "sampling": sampling,
                 "nonlinear": {}, "linearised": {}}
    for name, f in (("nonlinear", m), ("linearised", linearised(m))):
        per_norm = [[reach(f, m, t, r, n_actions, via_every, seed=seed + i, sampling=sampling)
                     for i, t in enumerate(trajectories)] for r in stick_norms]
        means = [float(np.mean(d)) for d in per_norm]
        stds = [float(np.std(d)) for d in per_norm]
        best = int(np.argmin(means))
        out[name] = {"distance_mean": means, "distance_std": stds, "distance_per_trajectory": per_norm,
                     "best": {"stick_norm": float(stick_norms[best]), "distance_mean": means[best],
                              "distance_std": stds[best]}}
    return out
