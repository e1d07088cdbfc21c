"""A trial's outcome category from its subtasks (the paper's Fig. 8).

- ``full``: grab, pour and dispose all happened;
- ``no_pour``: the cup was grabbed and disposed of, but the pour was missed;
- ``partial``: some subtasks, but neither of the above;
- ``none``: no subtask.
"""

from __future__ import annotations

from typing import Literal

Outcome = Literal["full", "no_pour", "partial", "none"]
OUTCOMES: tuple[Outcome, ...] = ("full", "no_pour", "partial", "none")


def classify_outcome(grab: bool, pour: bool, dispose: bool) -> Outcome:
    """The outcome category of a trial from which subtasks it completed (the arguments
    in :data:`study_protocol.words.SUBTASKS` order)."""
    if grab and pour and dispose:
        return "full"
    if grab and dispose:
        return "no_pour"
    if grab or pour or dispose:
        return "partial"
    return "none"
