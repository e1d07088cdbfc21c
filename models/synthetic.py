"""Synthetic demonstrations with a known state-conditioned linear structure.

Trajectories follow x_{t+1} = x_t + A(x_t) a_t with a smooth 2-D latent a_t and
A(x) (state_dim, 2) a fixed smooth function of the state, so that
xdot = x_{t+k} - x_t is (nearly) a state-conditioned linear function of a 2-D
action: the structure every variant can represent. Used to check that training
recovers a known map and to benchmark training on data of the study's size.
"""

from __future__ import annotations

import numpy as np

from models.data import Demonstrations, fingerprint_arrays


def known_matrix(x: np.ndarray, rng_seed: int = 1234) -> np.ndarray:
    """A(x): (N, d) -> (N, d, 2), smooth in x, the same for a seed."""
    rng = np.random.default_rng(rng_seed)
    d = x.shape[1]
    base = rng.normal(size=(d, 2))
    mix = rng.normal(size=(d, d, 2)) * 0.3
    return base[None] + np.tanh(np.einsum("nj,ijk->nik", x, mix))


def linear_map_demonstrations(n_trajectories: int = 32, lengths: int | list[int] = 293, state_dim: int = 7,
                              step: float = 0.02, seed: int = 0) -> Demonstrations:
    """Demonstrations of a known state-conditioned linear map (see the module text)."""
    rng = np.random.default_rng(seed)
    if isinstance(lengths, int):
        lengths = [lengths] * n_trajectories
    trajs = []
    for length in lengths:
        x = rng.uniform(-1, 1, state_dim)
        # smooth latent: a slowly turning unit direction with a varying speed
        phase = rng.uniform(0, 2 * np.pi)
        turn = rng.uniform(-0.03, 0.03)
        traj = [x]
        for t in range(length - 1):
            angle = phase + turn * t
            a = (0.6 + 0.4 * np.sin(0.05 * t)) * np.array([np.cos(angle), np.sin(angle)])
            x = x + step * (known_matrix(x[None])[0] @ a)
            traj.append(x)
        trajs.append(np.asarray(traj))
    flat = np.concatenate(trajs)
    return Demonstrations("synthetic_linear", trajs, f"synthetic(seed={seed})", 1 / 60,
                          fingerprint_arrays(flat, np.asarray(lengths)))


def study_sized_lengths(tuples: int = 9270, trajectories: int = 32, k: int = 3) -> list[int]:
    """Trajectory lengths that give ``tuples`` interaction tuples after k-differencing
    (the paper's study maps: 32 trajectories, 9270 tuples)."""
    base, extra = divmod(tuples, trajectories)
    return [base + k + (1 if i < extra else 0) for i in range(trajectories)]
