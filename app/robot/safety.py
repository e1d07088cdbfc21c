"""The safety rules between a controller's joint velocities and a real arm, as pure functions.

Three layers, from the loop's 60 Hz down to the robot's 1 kHz:

- :func:`limit_joint_velocity`: no joint faster than its cap, the direction of the command
  kept (as the simulated world does with the robot's own limits); the caps are
  ``max_joint_velocity`` less the overshoot of the motion generator (:func:`velocity_caps`);
- :func:`workspace_factor`: the end effector slows as it nears a face of the workspace
  box and stops at it; moving back in is never slowed;
- the enabling button: released, the command is zero;

and franky's motion generator (Ruckig) shapes each velocity target within the robot's
acceleration and jerk limits times :attr:`SafetyLimits.acceleration_factor` and
``jerk_factor``, at 1 kHz, where a 60 Hz loop could not bound them. The stop on the
button's release has its own, higher factors: a gentle arm and a quick stop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SafetyLimits:
    """Conservative limits for a person driving a real arm.

    The stop after the enabling button is released takes about ``max_joint_velocity``
    over the slowest joint's deceleration (joint 2: 7.5 rad/s^2 times the stop's factor),
    plus the jerk ramps and one control period: the defaults keep it under 100 ms
    (measured on franky-sim, tests/app/robot)."""

    #: rad/s, every joint (the Panda's own: 2.175 to 2.61 rad/s)
    max_joint_velocity: float = 0.3
    #: fractions of the robot's acceleration and jerk limits that the participant's motion
    #: keeps to (each in (0, 1])
    acceleration_factor: float = 0.5
    jerk_factor: float = 0.1
    #: the same for the stop when the enabling button is released
    stop_acceleration_factor: float = 1.0
    stop_jerk_factor: float = 0.5
    #: the box the end effector stays in [m, robot base frame]: lower and upper corners
    workspace_lower: tuple[float, float, float] = (0.15, -0.6, 0.03)
    workspace_upper: tuple[float, float, float] = (0.8, 0.6, 0.75)
    #: distance from a face [m] within which motion toward it slows, to zero at the face
    slow_margin_m: float = 0.1
    #: how long [s] the robot keeps a velocity command when no newer one follows, before
    #: it stops by itself (a stalled loop or a lost server stops the arm)
    hold_s: float = 0.05

    def __post_init__(self) -> None:
        if not self.max_joint_velocity > 0:
            raise ValueError(f"max_joint_velocity must be > 0 rad/s, got {self.max_joint_velocity}")
        for name in ("acceleration_factor", "jerk_factor", "stop_acceleration_factor", "stop_jerk_factor"):
            if not 0 < getattr(self, name) <= 1:
                raise ValueError(f"{name} must be a fraction in (0, 1], got {getattr(self, name)}")
        lower, upper = np.asarray(self.workspace_lower), np.asarray(self.workspace_upper)
        if lower.shape != (3,) or upper.shape != (3,) or not np.all(lower < upper):
            raise ValueError(f"the workspace box needs lower < upper on x, y and z, got "
                             f"{self.workspace_lower} and {self.workspace_upper}")
        if not self.slow_margin_m > 0:
            raise ValueError(f"slow_margin_m must be > 0 m, got {self.slow_margin_m}")
        if not 0 < self.hold_s <= 0.5:
            raise ValueError(f"hold_s must be in (0, 0.5] s, got {self.hold_s}")


def limit_joint_velocity(qdot: np.ndarray, caps: np.ndarray | float) -> np.ndarray:
    """(7,) rad/s scaled down, direction kept, so that no joint exceeds its cap (7,) or
    the one cap for all [rad/s]."""
    over = float(np.max(np.abs(qdot) / caps))
    return qdot / over if over > 1.0 else qdot


def velocity_caps(max_joint_velocity: float, acceleration: np.ndarray, jerk: np.ndarray) -> np.ndarray:
    """(7,) rad/s: the velocity target per joint that keeps the motion under
    ``max_joint_velocity``. A jerk-limited generator that reaches a target still
    accelerating at ``acceleration`` (7,) [rad/s^2] overshoots it by a^2 / 2j (``jerk``
    (7,) [rad/s^3]): 0.04 rad/s on joint 1 at the default factors, measured on
    franky-sim as 0.32 rad/s for a 0.3 target. At least half the maximum is kept."""
    overshoot = np.asarray(acceleration) ** 2 / (2.0 * np.asarray(jerk))
    return np.maximum(max_joint_velocity - overshoot, 0.5 * max_joint_velocity)


def workspace_factor(position: np.ndarray, velocity: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                     margin: float) -> float:
    """In [0, 1]: how much of a command the box allows. ``position`` (3,) [m] of the end
    effector and ``velocity`` (3,) [m/s] the command would give it. Along each axis it
    moves toward a face, the factor is its distance to that face over ``margin``
    (clipped to [0, 1]); the least of these. At or beyond a face, motion further out is
    refused (0) and motion back in allowed (1)."""
    factor = 1.0
    for axis in range(3):
        v = velocity[axis]
        if v > 0:
            distance = upper[axis] - position[axis]
        elif v < 0:
            distance = position[axis] - lower[axis]
        else:
            continue
        factor = min(factor, float(np.clip(distance / margin, 0.0, 1.0)))
    return factor


def inside(position: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> bool:
    """Whether ``position`` (3,) [m] is within the box (faces included)."""
    return bool(np.all(position >= lower) and np.all(position <= upper))
