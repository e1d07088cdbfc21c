"""Checking a protocol's text before a study is made of it: every problem with its line and
field, or a preview of the plan a participant will go through.

The checks are the ones ``POST /api/admin/studies`` makes (the file's schema and rules, the
server's step limit, each condition's map inside the map root and loading), but all
conditions are tried, so that one check lists every map that fails.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from app.live.errors import ConditionError
from app.services.conditions import StudyConditions
from study_protocol import Protocol, ProtocolFileError, field_line, parse_protocol, step_count


@dataclass(frozen=True)
class Problem:
    """One problem: ``line`` 1-based (None: the whole text), ``field`` such as
    ``conditions[1].map`` ("" for the whole file)."""

    line: int | None
    field: str
    message: str


@dataclass(frozen=True)
class ProtocolCheck:
    """The problems found, and the plan's preview when there are none."""

    problems: tuple[Problem, ...]
    preview: dict[str, Any] | None

    @property
    def ok(self) -> bool:
        return not self.problems


def check_protocol(text: str, *, conditions: StudyConditions, max_steps: int,
                   source: str = "the protocol") -> ProtocolCheck:
    """Parse and check ``text`` as ``create_study`` would; never raises for a bad protocol."""
    try:
        protocol = parse_protocol(text, source, max_steps=max_steps)
    except ProtocolFileError as exc:
        return ProtocolCheck(tuple(Problem(i.line, i.field, i.message) for i in exc.issues), None)
    problems = []
    for index, condition in enumerate(protocol.conditions):
        try:
            conditions.check_condition(condition)
        except ConditionError as exc:  # MapReferenceError too: the map leads outside the root
            problems.append(Problem(field_line(text, ("conditions", index, "map")),
                                    f"conditions[{index}].map", str(exc)))
    if problems:
        return ProtocolCheck(tuple(problems), None)
    return ProtocolCheck((), preview(protocol))


def preview(protocol: Protocol) -> dict[str, Any]:
    """What a study of ``protocol`` will do, JSON-ready (durations in seconds)."""
    trial_s = sum(t.duration_s for t in protocol.trials)
    return {
        "name": protocol.name, "description": protocol.description,
        "conditions": [{"id": c.id, "kind": c.kind, "label": c.label, "map": c.map,
                        "speed_gain": c.speed_gain} for c in protocol.conditions],
        "first": protocol.first, "counterbalanced": list(protocol.counterbalanced),
        "counterbalancing": protocol.counterbalancing, "seed": protocol.seed,
        "trials": [{"kind": t.kind, "duration_s": t.duration_s} for t in protocol.trials],
        "questionnaires": list(protocol.questionnaires), "outcomes": list(protocol.outcomes),
        "clock": {"wait_for_page": protocol.clock.wait_for_page,
                  "pause_when_page_away": protocol.clock.pause_when_page_away,
                  "page_needs": list(protocol.clock.page_needs)},
        "steps": step_count(protocol),
        "trial_time_s": trial_s * len(protocol.conditions),
    }
