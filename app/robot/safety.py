"""The safety rules between a controller's joint velocities and a real arm, as pure functions.

Three layers, from the loop's 60 Hz down to the robot's 1 kHz:

- :func:`limit_joint_velocity`: no joint faster than ``max_joint_velocity``, the direction
  of the command kept (as the simulated world does with the robot's own limits);
- :func:`workspace_factor`: the end effector slows as it nears a face of the workspace
  box and stops at it; moving back in is never slowed;
- the enabling button: released, the command is zero;

and franky's motion generator (Ruckig) shapes each velocity target within the robot's
limits times :attr:`SafetyLimits.dynamics_factor`, so acceleration and jerk are bounded
at 1 kHz, where a 60 Hz loop could not bound them. The stop on the button's release
has its own, higher factor (:attr:`SafetyLimits.stop_dynamics_factor`): a gentle arm
and a quick stop.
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
    #: (velocity, acceleration, jerk): fractions of the robot's own limits that franky's
    #: motion generator keeps to (each in (0, 1])
    dynamics_factor: tuple[float, float, float] = (0.15, 0.5, 0.1)
    #: the same for the stop when the enabling button is released
    stop_dynamics_factor: tuple[float, float, float] = (1.0, 1.0, 0.5)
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
        for name in ("dynamics_factor", "stop_dynamics_factor"):
            factor = getattr(self, name)
            if len(factor) != 3 or not all(0 < f <= 1 for f in factor):
                raise ValueError(f"{name} must be 3 fractions in (0, 1], got {factor}")
        lower, upper = np.asarray(self.workspace_lower), np.asarray(self.workspace_upper)
        if lower.shape != (3,) or upper.shape != (3,) or not np.all(lower < upper):
            raise ValueError(f"the workspace box needs lower < upper on x, y and z, got "
                             f"{self.workspace_lower} and {self.workspace_upper}")
        if not self.slow_margin_m > 0:
            raise ValueError(f"slow_margin_m must be > 0 m, got {self.slow_margin_m}")
        if not 0 < self.hold_s <= 0.5:
            raise ValueError(f"hold_s must be in (0, 0.5] s, got {self.hold_s}")


def limit_joint_velocity(qdot: np.ndarray, max_joint_velocity: float) -> np.ndarray:
    """(7,) rad/s scaled down, direction kept, so that no joint exceeds the limit."""
    over = float(np.max(np.abs(qdot))) / max_joint_velocity
    return qdot / over if over > 1.0 else qdot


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
