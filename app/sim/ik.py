"""Differential inverse kinematics: damped least squares on the site Jacobian."""

from __future__ import annotations

import mujoco
import numpy as np


def site_jacobian(model: mujoco.MjModel, data: mujoco.MjData, site_id: int, dofs: np.ndarray) -> np.ndarray:
    """(6, len(dofs)) Jacobian of the site: linear rows first, then angular, world frame."""
    jacp = np.zeros((3, model.nv))
    jacr = np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jacp, jacr, site_id)
    return np.vstack([jacp[:, dofs], jacr[:, dofs]])


def dls_velocity(jacobian: np.ndarray, twist: np.ndarray, damping: float = 0.05) -> np.ndarray:
    """Joint velocities for a site twist (6,) = (v [m/s], omega [rad/s]):
    qdot = J^T (J J^T + damping^2 I)^-1 twist."""
    jjt = jacobian @ jacobian.T
    return jacobian.T @ np.linalg.solve(jjt + damping ** 2 * np.eye(len(jjt)), twist)


def solve_pose(model: mujoco.MjModel, site_id: int, qadr: np.ndarray, dofs: np.ndarray,
               position: np.ndarray, rotation: np.ndarray, q_start: np.ndarray, lower: np.ndarray,
               upper: np.ndarray, posture: np.ndarray | None = None, iterations: int = 300,
               damping: float = 0.05, posture_gain: float = 0.1) -> tuple[np.ndarray, float]:
    """Joint positions (7,) that put the site at ``position`` (3,) with ``rotation`` (3, 3),
    by repeated damped least-squares steps from ``q_start``, within [lower, upper],
    pulled toward ``posture`` in the Jacobian's null space. Runs on a scratch MjData.
    Returns the solution and its remaining pose error (position [m] + rotation [rad])."""
    data = mujoco.MjData(model)
    q = np.clip(np.asarray(q_start, dtype=np.float64).copy(), lower, upper)
    posture = q.copy() if posture is None else posture
    quat_target, quat_now = np.zeros(4), np.zeros(4)
    mujoco.mju_mat2Quat(quat_target, np.asarray(rotation, dtype=np.float64).ravel())
    for i in range(iterations + 1):
        data.qpos[qadr] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        p = data.site_xpos[site_id]
        r = data.site_xmat[site_id].reshape(3, 3)
        mujoco.mju_mat2Quat(quat_now, r.ravel())
        rot_err = np.zeros(3)
        mujoco.mju_subQuat(rot_err, quat_target, quat_now)  # in the site's frame
        e = np.concatenate([position - p, r @ rot_err])
        err = float(np.linalg.norm(e[:3]) + np.linalg.norm(e[3:]))
        if err < 1e-5 or i == iterations:  # err always belongs to the q returned
            break
        jac = site_jacobian(model, data, site_id, dofs)
        dq = dls_velocity(jac, e, damping)
        null = np.eye(len(q)) - np.linalg.pinv(jac) @ jac
        dq += null @ (posture_gain * (posture - q))
        q = np.clip(q + dq, lower, upper)
    return q, err
