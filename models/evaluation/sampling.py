"""Seeded samples of stick inputs shared by the metrics."""

from __future__ import annotations

import numpy as np


def disc_sticks(n: int, radius: float, rng: np.random.Generator) -> np.ndarray:
    """n points uniform in the disc of ``radius`` (stick units, 1 = full deflection): (n, 2)."""
    angle = rng.uniform(0, 2 * np.pi, n)
    r = radius * np.sqrt(rng.uniform(0, 1, n))
    return np.stack([r * np.cos(angle), r * np.sin(angle)], 1)


def gaussian_sticks(n: int, scale: float, rng: np.random.Generator) -> np.ndarray:
    """n draws of N(0, I) times ``scale`` (the paper's simulated user): (n, 2)."""
    return scale * rng.standard_normal((n, 2))


def circle_sticks(n: int, radius: float, rng: np.random.Generator) -> np.ndarray:
    """n points uniform on the circle of ``radius``: (n, 2)."""
    angle = rng.uniform(0, 2 * np.pi, n)
    return radius * np.stack([np.cos(angle), np.sin(angle)], 1)


def jacobian_at_zero(f, x: np.ndarray, action_dim: int, eps: float = 1e-4) -> tuple[np.ndarray, np.ndarray]:
    """f(x, 0) (N, d) and J_a f(x, 0) (N, d, n) by central differences."""
    n = len(x)
    zero = np.zeros((n, action_dim))
    f0 = f(x, zero)
    cols = []
    for j in range(action_dim):
        e = zero.copy()
        e[:, j] = eps
        cols.append((f(x, e) - f(x, -e)) / (2 * eps))
    return f0, np.stack(cols, -1)
