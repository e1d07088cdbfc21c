"""Controllers: turn the 2-axis stick (2,), in [-1, 1], into joint velocities (7,) [rad/s].

- :class:`ModeSwitching`, the paper's baseline: six modes, each mapping the two
  axes to two end-effector directions, translation in the world frame and
  rotation in the end-effector frame, solved by damped least squares;
- :class:`ActionMapControl`: stick -> calibrated latent -> xdot of a learned map,
  converted to rad/s with the demonstrations' sample period and k.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from app.sim.arm import Arm
from app.sim.errors import CommandError
from app.sim.ik import dls_velocity, site_jacobian

# mode name -> the twist components (0-2 linear x y z, 3-5 angular roll pitch yaw) of axes 0 and 1
DEFAULT_MODES: dict[str, tuple[int, int]] = {
    "translate_xy": (0, 1), "translate_xz": (0, 2), "translate_yz": (1, 2),
    "rotate_roll_pitch": (3, 4), "rotate_pitch_yaw": (4, 5), "rotate_roll_yaw": (3, 5),
}


def check_stick(stick: np.ndarray) -> np.ndarray:
    s = np.asarray(stick, dtype=np.float64)
    if s.shape != (2,) or not np.isfinite(s).all():
        raise CommandError(f"stick input must be 2 finite numbers, got {stick!r}")
    return np.clip(s, -1.0, 1.0)


class Controller(ABC):
    """Stick to joint velocity; ``mode`` names what the participant is told (or None)."""

    mode: str | None = None

    @abstractmethod
    def joint_velocity(self, world: Arm, stick: np.ndarray) -> np.ndarray:
        """(2,) stick in [-1, 1] -> (7,) joint velocity [rad/s]."""

    def next_mode(self) -> None:  # noqa: B027 - a no-op by design, not abstract
        """The mode button; controllers without modes ignore it."""


@dataclass
class ModeSwitching(Controller):
    linear_speed: float = 0.15  # m/s at full deflection
    angular_speed: float = 0.8  # rad/s at full deflection
    modes: tuple[str, ...] = tuple(DEFAULT_MODES)
    damping: float = 0.05

    def __post_init__(self) -> None:
        unknown = [m for m in self.modes if m not in DEFAULT_MODES]
        if unknown or not self.modes:
            raise ValueError(f"unknown modes {unknown}; known modes: {', '.join(DEFAULT_MODES)}")
        self._index = 0

    @property
    def mode(self) -> str:  # type: ignore[override]
        return self.modes[self._index]

    def next_mode(self) -> None:
        self._index = (self._index + 1) % len(self.modes)

    def twist(self, world: Arm, stick: np.ndarray) -> np.ndarray:
        """(6,) end-effector twist in the world frame for this mode."""
        s = check_stick(stick)
        axes = DEFAULT_MODES[self.mode]
        local = np.zeros(6)
        for value, component in zip(s, axes):
            local[component] = value * (self.linear_speed if component < 3 else self.angular_speed)
        _, rot = world.ee_pose()
        return np.concatenate([local[:3], rot @ local[3:]])  # rotation about the ee's own axes

    def joint_velocity(self, world: Arm, stick: np.ndarray) -> np.ndarray:
        jac = site_jacobian(world.model, world.data, world.ee_site, world.arm_dof_adr)
        return dls_velocity(jac, self.twist(world, stick), self.damping)


class ActionMapControl(Controller):
    """A learned map f(x, a): the stick scaled to the map's latent, xdot per k samples
    divided by k times the sample period gives rad/s, times the condition's gain."""

    def __init__(self, action_map, speed_gain: float = 1.0) -> None:
        if action_map.seconds_per_step is None:
            raise ValueError("this map's data had no sample period, so its velocities have no time unit")
        self.map = action_map
        self.speed_gain = float(speed_gain)
        self._per_second = 1.0 / action_map.seconds_per_step

    def joint_velocity(self, world: Arm, stick: np.ndarray) -> np.ndarray:
        s = check_stick(stick)
        latent = self.map.latent_from_stick(s[None])
        xdot = self.map(world.state()[None], latent)[0]
        return np.asarray(xdot[:7], dtype=np.float64) * self._per_second * self.speed_gain
