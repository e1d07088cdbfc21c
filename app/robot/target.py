"""Which real arm a live session drives, as a small value a worker process receives."""

from __future__ import annotations

from dataclasses import dataclass

from app.robot.franka import FrankaArm
from app.robot.safety import SafetyLimits
from app.sim.world import WorldConfig


@dataclass(frozen=True)
class RobotTarget:
    """A Franka at ``host`` (its FCI address) and the safety rules to drive it by.

    realtime: libfranka runs its 1 kHz loop only on a real-time kernel, as a real arm
    needs; False runs it on any kernel (franky-sim). connect_timeout_s: how long a robot
    that does not answer is waited for [s]."""

    host: str
    limits: SafetyLimits = SafetyLimits()
    realtime: bool = True
    connect_timeout_s: float = 15.0

    def __post_init__(self) -> None:
        if not self.host.strip():
            raise ValueError("a robot needs its host (the FCI address of the Franka)")
        if not self.connect_timeout_s > 0:
            raise ValueError(f"connect_timeout_s must be > 0 s, got {self.connect_timeout_s}")

    def open(self, config: WorldConfig = WorldConfig()) -> FrankaArm:
        """Connect (RobotUnavailableError, saying what to check, if the robot does not answer
        or franky is not installed)."""
        return FrankaArm(self.host, self.limits, config, realtime=self.realtime,
                         connect_timeout_s=self.connect_timeout_s)
