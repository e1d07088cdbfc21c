"""A protocol's conditions as the live runtime runs them.

A condition's map reference (``maps/noah``) is a folder relative to the server's
map root. Every map is loaded and checked when a study is created or the server
starts (:meth:`StudyConditions.check`), not when a participant reaches it.
"""

from __future__ import annotations

from pathlib import Path

from app.live.conditions import Condition as LiveCondition
from app.live.conditions import ControllerFactory
from app.live.errors import ConditionError
from study_protocol import Condition, Protocol


class StudyConditions:
    """Protocol conditions -> live conditions, maps shared by every session (read-only)."""

    def __init__(self, map_root: Path, factory: ControllerFactory | None = None) -> None:
        self.map_root = Path(map_root)
        self.factory = factory or ControllerFactory()

    def map_path(self, condition: Condition) -> Path:
        if condition.map is None:
            raise ConditionError(f"condition {condition.id!r} has no map")
        return (self.map_root / condition.map).resolve()

    def live(self, condition: Condition) -> LiveCondition:
        """What the runtime needs to build the condition's controller for a trial."""
        if condition.kind == "mode_switching":
            return LiveCondition.mode_switching()
        path = self.map_path(condition)  # a worker process loads it from there
        return LiveCondition("action_map", map_path=path, action_map=self.factory.load(path),
                             speed_gain=condition.speed_gain)

    def check(self, protocol: Protocol, state_dim: int = 7) -> None:
        """Build every condition's controller once; ConditionError names the one that fails."""
        for c in protocol.conditions:
            try:
                self.factory.build(self.live(c), state_dim)
            except ConditionError as exc:
                raise ConditionError(f"condition {c.id!r} ({c.label}): {exc}") from exc
