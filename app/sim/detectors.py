"""Subtask detectors: grab, pour, dispose. Each fires once per trial, with its time.

- grab: the cup lifted ``lift_m`` above its rest height while both fingers touch it;
- pour: at least ``fraction`` of the contents inside the red container;
- dispose: the cup inside the green bin and no finger touching it (released).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np

from app.sim.arm import Arm
from app.sim.world import World


@dataclass(frozen=True)
class DetectorConfig:
    lift_m: float = 0.03
    pour_fraction: float = 0.5
    margin_m: float = 0.0  # shrinks the container and bin regions, for strictness


@dataclass(frozen=True)
class SubtaskEvent:
    name: str
    time_s: float  # world time since the scene reset


class WorldProbe:
    """Geometry lookups shared by the detectors, computed once per world."""

    def __init__(self, world: World) -> None:
        m = world.model
        self.world = world
        self.cup = m.body("cup").id
        self.fingers = {m.body("left_finger").id, m.body("right_finger").id}
        self.balls = np.array([m.body(f"ball{i}").id for i in range(world.scene.n_spheres)])

    def finger_contacts(self) -> set[int]:
        """Finger bodies touching the cup now."""
        d, m = self.world.data, self.world.model
        touching: set[int] = set()
        for c in d.contact[:d.ncon]:
            b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
            if b1 == self.cup and b2 in self.fingers:
                touching.add(int(b2))
            elif b2 == self.cup and b1 in self.fingers:
                touching.add(int(b1))
        return touching

    def cup_position(self) -> np.ndarray:
        return self.world.data.xpos[self.cup]

    def ball_positions(self) -> np.ndarray:
        return self.world.data.xpos[self.balls]


def inside_box(points: np.ndarray, centre: tuple[float, float], half: float, top: float) -> np.ndarray:
    """Which (N, 3) points lie within the open box of inner half width ``half`` [m] below ``top``."""
    points = np.atleast_2d(points)
    return ((np.abs(points[:, 0] - centre[0]) < half) & (np.abs(points[:, 1] - centre[1]) < half)
            & (points[:, 2] < top) & (points[:, 2] > -0.01))


class Detector(ABC):
    name: str = ""

    def __init__(self, probe: WorldProbe, config: DetectorConfig) -> None:
        self.probe, self.config = probe, config

    @abstractmethod
    def holds(self) -> bool:
        """Whether the subtask's condition holds in the world now."""


class GrabDetector(Detector):
    name = "grab"

    def holds(self) -> bool:
        lifted = self.probe.cup_position()[2] - self.probe.world.scene.cup_rest_z >= self.config.lift_m
        return bool(lifted and len(self.probe.finger_contacts()) == 2)


class PourDetector(Detector):
    name = "pour"

    def holds(self) -> bool:
        s = self.probe.world.scene
        inside = inside_box(self.probe.ball_positions(), s.container_pos, s.container_half - self.config.margin_m,
                            s.container_height)
        return bool(inside.mean() >= self.config.pour_fraction)


class DisposeDetector(Detector):
    name = "dispose"

    def holds(self) -> bool:
        s = self.probe.world.scene
        in_bin = inside_box(self.probe.cup_position(), s.bin_pos, s.bin_half - self.config.margin_m,
                            s.bin_height)[0]
        return bool(in_bin and not self.probe.finger_contacts())


@dataclass
class SubtaskMonitor:
    """Runs the detectors after each control step; each fires once until :meth:`reset`.
    A world without a simulated scene (a real arm) has none: the experimenter marks the
    subtasks there."""

    world: Arm
    config: DetectorConfig = DetectorConfig()
    events: list[SubtaskEvent] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.detectors: list[Detector] = []
        if self.world.simulated_scene and isinstance(self.world, World):
            probe = WorldProbe(self.world)
            self.detectors = [cls(probe, self.config) for cls in (GrabDetector, PourDetector, DisposeDetector)]

    @property
    def done(self) -> dict[str, float | None]:
        """Subtask -> time it fired [s], or None."""
        fired = {e.name: e.time_s for e in self.events}
        return {d.name: fired.get(d.name) for d in self.detectors}

    def update(self) -> list[SubtaskEvent]:
        """Check the subtasks not yet done; returns the events that fired now."""
        done = {e.name for e in self.events}
        new = [SubtaskEvent(d.name, self.world.time) for d in self.detectors
               if d.name not in done and d.holds()]
        self.events.extend(new)
        return new

    def reset(self) -> None:
        self.events.clear()
