"""A small valid protocol file, and helpers to break it one rule at a time."""

from __future__ import annotations

BASE = """\
name: test
conditions:
  - id: ms
    kind: mode_switching
    label: Method A
  - id: noah
    kind: action_map
    map: maps/noah
    speed_gain: 1.5
    label: Method B
  - id: scl
    kind: action_map
    map: maps/scl
    label: Method C
first: ms
counterbalanced: [noah, scl]
trials:
  - kind: training
    duration_s: 10
  - kind: test
    duration_s: 20
questionnaires: [nasa_tlx, likert]
outcomes: [grab, pour, dispose]
"""


def edit(text: str, old: str, new: str) -> str:
    """``text`` with the single occurrence of ``old`` replaced by ``new``."""
    assert text.count(old) == 1, f"{old!r} occurs {text.count(old)} times"
    return text.replace(old, new)


def line_of(text: str, fragment: str, occurrence: int = 1) -> int:
    """1-based line of the ``occurrence``-th line containing ``fragment``."""
    hits = [i for i, line in enumerate(text.splitlines(), start=1) if fragment in line]
    assert len(hits) >= occurrence, f"{fragment!r} is not in the text {occurrence} times"
    return hits[occurrence - 1]
