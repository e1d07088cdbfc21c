"""A protocol's conditions as the live runtime runs them.

A condition's map reference (``maps/noah``) is a folder relative to the server's
map root, and never leads out of it: ``..`` parts are resolved first and a path that
ends outside the root (``../../etc``) is refused. Links the lab put inside the root
(``maps/noah`` -> a shared folder) are followed: a protocol is text and cannot make one.
Every map is loaded and checked when
a study is created or the server starts (:meth:`StudyConditions.check`), not when a
participant reaches it; the errors name the map as the protocol does, never the
server's own paths.
"""

from __future__ import annotations

import os
from pathlib import Path

from app.live.conditions import Condition as LiveCondition
from app.live.conditions import ControllerFactory
from app.live.errors import ConditionError, MapReferenceError
from study_protocol import Condition, Protocol


class StudyConditions:
    """Protocol conditions -> live conditions, maps shared by every session (read-only)."""

    def __init__(self, map_root: Path, factory: ControllerFactory | None = None) -> None:
        self.map_root = Path(map_root)
        self.factory = factory or ControllerFactory()

    def map_path(self, condition: Condition) -> Path:
        """The map's folder, resolved; MapReferenceError if it is not inside the map root."""
        if condition.map is None:
            raise ConditionError(f"condition {condition.id!r} has no map")
        root = Path(os.path.abspath(self.map_root))
        path = Path(os.path.normpath(root / condition.map.replace("\\", "/")))  # ".." resolved, links not
        if not path.is_relative_to(root) or path == root:
            raise MapReferenceError(f"condition {condition.id!r}: map {condition.map!r} is outside the "
                                    "server's map folder; give a map folder inside it, such as maps/noah")
        return path.resolve()

    def live(self, condition: Condition) -> LiveCondition:
        """What the runtime needs to build the condition's controller for a trial."""
        if condition.kind == "mode_switching":
            return LiveCondition.mode_switching()
        path = self.map_path(condition)  # a worker process loads it from there
        return LiveCondition("action_map", map_path=path, action_map=self.factory.load(path),
                             speed_gain=condition.speed_gain)

    def check(self, protocol: Protocol, state_dim: int = 7) -> None:
        """Build every condition's controller once; ConditionError names the first that fails."""
        for c in protocol.conditions:
            self.check_condition(c, state_dim)

    def check_condition(self, condition: Condition, state_dim: int = 7) -> None:
        """Build the condition's controller once: MapReferenceError for a map outside the map
        root, ConditionError naming the condition for one that does not load."""
        roots = (str(self.map_root.resolve()), os.path.abspath(self.map_root))
        c = condition
        try:
            self.factory.build(self.live(c), state_dim)
        except MapReferenceError:
            raise
        except ConditionError as exc:  # the map root's place on the server is no business of a client
            detail = str(exc)
            for root in roots:
                detail = detail.replace(root + os.sep, "").replace(root, "the map folder")
            raise ConditionError(f"condition {c.id!r} ({c.label}): {detail}") from exc
