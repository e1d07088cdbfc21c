"""The view's quaternion helpers agree with MuJoCo's, for one quaternion and for a batch."""

from __future__ import annotations

import mujoco
import numpy as np

from app.sim.viewer.quaternions import multiply, rotate


def unit_quaternions(n: int, seed: int) -> np.ndarray:
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_products_and_rotations_match_mujoco():
    a, b = unit_quaternions(20, 0), unit_quaternions(20, 1)
    v = np.random.default_rng(2).normal(size=(20, 3))
    expected_products, expected_rotations = np.empty((20, 4)), np.empty((20, 3))
    for i in range(20):
        mujoco.mju_mulQuat(expected_products[i], a[i], b[i])
        mujoco.mju_rotVecQuat(expected_rotations[i], v[i], a[i])
    np.testing.assert_allclose(multiply(a, b), expected_products, atol=1e-12)
    np.testing.assert_allclose(rotate(a, v), expected_rotations, atol=1e-12)
    np.testing.assert_allclose(multiply(a[3], b[3]), expected_products[3], atol=1e-12)  # one, unbatched
    np.testing.assert_allclose(rotate(a[3], v[3]), expected_rotations[3], atol=1e-12)
