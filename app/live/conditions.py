"""What a trial runs: mode switching, or a learned action map with its speed gain.

A :class:`Condition` is server-side configuration: the participant never sees it
(single-blind). :class:`ControllerFactory` turns it into a fresh controller for
each trial, loading each map folder once. Mode names are shown to the participant
through :func:`mode_label` only, a neutral label such as ``"translate XY"``.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from app.live.errors import ConditionError
from app.sim.controllers import ActionMapControl, Controller, ModeSwitching

ControllerKind = Literal["mode_switching", "action_map"]


@dataclass(frozen=True)
class Condition:
    """One condition of a trial.

    kind: ``"mode_switching"`` or ``"action_map"``;
    map_path: the folder of a trained map (``teleop-study train``), for action maps;
    action_map: an already loaded map instead of ``map_path`` (tests, benchmarks);
    speed_gain: multiplies the map's joint velocities (1.0: the demonstrations' speed);
    linear_speed [m/s], angular_speed [rad/s]: mode switching at full deflection.
    """

    kind: ControllerKind = "mode_switching"
    map_path: str | Path | None = None
    action_map: Any = None
    speed_gain: float = 1.0
    linear_speed: float = 0.15
    angular_speed: float = 0.8

    @staticmethod
    def mode_switching(linear_speed: float = 0.15, angular_speed: float = 0.8) -> Condition:
        return Condition("mode_switching", linear_speed=linear_speed, angular_speed=angular_speed)

    @staticmethod
    def action_map_at(path: str | Path, speed_gain: float = 1.0) -> Condition:
        return Condition("action_map", map_path=path, speed_gain=speed_gain)


def mode_label(mode: str | None) -> str | None:
    """A controller mode as shown to the participant: ``translate_xy`` -> ``translate XY``,
    ``rotate_roll_pitch`` -> ``rotate roll/pitch``; None stays None."""
    if mode is None:
        return None
    verb, _, rest = mode.partition("_")
    if verb == "translate":
        return f"translate {rest.upper()}"
    return f"{verb} {rest.replace('_', '/')}"


class ControllerFactory:
    """Fresh controllers for conditions; each map folder is loaded once (thread-safe)."""

    def __init__(self, compiled_maps: bool = True) -> None:
        """compiled_maps: maps run through their numba kernels (``models.deploy.DeployedMap``)."""
        self._maps: dict[Path, Any] = {}
        self._lock = threading.Lock()
        self.compiled_maps = compiled_maps

    def load(self, path: str | Path) -> Any:
        key = Path(path).expanduser().resolve()
        with self._lock:
            if key not in self._maps:
                from models import load_map  # torch-free at import, but heavy: only when a map is used

                try:
                    self._maps[key] = load_map(key, compiled=self.compiled_maps)
                except Exception as exc:  # the map folder is the experimenter's to fix
                    raise ConditionError(f"cannot load the action map in {path}: {exc}") from exc
            return self._maps[key]

    def loaded(self) -> list[Path]:
        """The map folders loaded so far (a session's worker loads them before it starts)."""
        with self._lock:
            return list(self._maps)

    def build(self, condition: Condition, state_dim: int = 7) -> Controller:
        """A new controller for ``condition`` on a world whose state x has ``state_dim``
        entries; ConditionError says what is missing or does not fit."""
        if condition.kind == "mode_switching":
            try:
                return ModeSwitching(linear_speed=condition.linear_speed, angular_speed=condition.angular_speed)
            except ValueError as exc:
                raise ConditionError(f"mode switching: {exc}") from exc
        if condition.kind != "action_map":
            raise ConditionError(f"unknown condition kind {condition.kind!r}; known: mode_switching, action_map")
        if not condition.speed_gain > 0:
            raise ConditionError(f"speed_gain must be positive, got {condition.speed_gain}")
        action_map = condition.action_map
        if action_map is None:
            if condition.map_path is None:
                raise ConditionError("an action-map condition needs map_path (or a loaded action_map)")
            action_map = self.load(condition.map_path)
        map_dim = getattr(action_map, "state_dim", state_dim)
        if map_dim != state_dim:
            raise ConditionError(f"the action map takes a state of {map_dim} values but this world gives "
                                 f"{state_dim} (WorldConfig.state_includes_gripper)")
        try:
            return ActionMapControl(action_map, speed_gain=condition.speed_gain)
        except (ValueError, AttributeError) as exc:
            raise ConditionError(f"this action map cannot drive the arm: {exc}") from exc
