"""Teleoperation properties of a map (paper Section II-B), measured on held-out states.

- oddness error: ||f(x, a) + f(x, -a)|| relative to ||f(x, a)||;
- drift: ||f(x, 0)|| relative to ||f(x, a)|| at full stick;
- reversibility error: after T steps with a and T steps with -a, the distance
  from the start relative to the path length;
- monotonicity violation rate: share of (x, a) where ||f(x, alpha a)|| decreases
  as |alpha| grows from 0 to 1;
- Lipschitz estimates: largest ratios ||f(x, a1) - f(x, a2)|| / ||s1 - s2|| (in
  stick units s) and ||f(x1, a) - f(x2, a)|| / ||x1 - x2|| (in state-std units).
"""

from __future__ import annotations

import numpy as np

from models.deploy import DeployedMap
from models.evaluation.sampling import disc_sticks


def audit_map(m: DeployedMap, states: np.ndarray, seed: int = 0, reversibility_steps: int = 10,
              alphas: int = 21) -> dict[str, float]:
    """All properties over ``states`` (N, state_dim); one stick sample per state."""
    rng = np.random.default_rng(seed)
    n = len(states)
    s = m.velocity_scale
    sticks = disc_sticks(n, 1.0, rng)
    a = m.latent_from_stick(sticks)
    full = m.latent_from_stick(sticks / np.maximum(np.linalg.norm(sticks, axis=1, keepdims=True), 1e-9))

    def vnorm(v: np.ndarray) -> np.ndarray:
        return np.linalg.norm(v / s, axis=-1)

    f_pos, f_neg = m(states, a), m(states, -a)
    scale = vnorm(f_pos).mean()
    oddness = vnorm(f_pos + f_neg).mean() / scale
    drift = vnorm(m(states, np.zeros_like(a))).mean() / vnorm(m(states, full)).mean()

    # reversibility: one sample of progress per step (xdot spans k samples)
    nu = 1.0 / m.k
    x = states.copy()
    path = np.zeros(n)
    for sign in (1.0, -1.0):
        for _ in range(reversibility_steps):
            step = nu * m(x, sign * a)
            path += np.linalg.norm(step / m.state_scale, axis=1)
            x = x + step
    reversibility = np.linalg.norm((x - states) / m.state_scale, axis=1) / np.maximum(path, 1e-12)

    # monotonicity along alpha in [0, 1] and [0, -1]
    grid = np.linspace(0.0, 1.0, alphas)
    violations = np.zeros(n, dtype=bool)
    for sign in (1.0, -1.0):
        norms = np.stack([vnorm(m(states, sign * g * full)) for g in grid], 1)  # (N, alphas)
        violations |= (np.diff(norms, axis=1) < -1e-6 * np.maximum(norms[:, 1:], 1e-12)).any(1)

    # Lipschitz in the stick, and in the state (small perturbations)
    s2 = disc_sticks(n, 1.0, rng)
    lip_a = vnorm(m(states, a) - m(states, m.latent_from_stick(s2))) / np.maximum(
        np.linalg.norm(sticks - s2, axis=1), 1e-9)
    dx = rng.normal(size=states.shape)
    dx *= 1e-2 / np.linalg.norm(dx, axis=1, keepdims=True)
    lip_x = vnorm(m(states + dx * m.state_scale, a) - f_pos) / 1e-2
    return {
        "oddness_error": float(oddness),
        "drift": float(drift),
        "reversibility_error": float(reversibility.mean()),
        "monotonicity_violation_rate": float(violations.mean()),
        "lipschitz_stick_max": float(lip_a.max()),
        "lipschitz_stick_p99": float(np.percentile(lip_a, 99)),
        "lipschitz_state_max": float(lip_x.max()),
        "lipschitz_state_p99": float(np.percentile(lip_x, 99)),
        "states": int(n),
        "reversibility_steps": int(reversibility_steps),
    }
