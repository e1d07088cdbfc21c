"""The words the study's parts share: the server, the analysis and the pages (served to
them by ``GET /api/meta``) take them from here instead of writing them out again.

- :class:`Subtask`: the cup task's subtasks, in the order they are done (design section
  1.3), each fired once per trial with its trial time; a trial's row has ``<name>_s``;
- :data:`SUBTASK_TEXT`: what each asks of the participant, as the trial screen says it.

The other shared words live beside their rules: outcomes in :mod:`study_protocol.outcomes`,
trial and condition kinds in :mod:`study_protocol.schema`.
"""

from __future__ import annotations

from enum import StrEnum


class Subtask(StrEnum):
    """A subtask of the cup task; a ``str`` (``Subtask.grab == "grab"``), so it keys JSON
    objects, table columns and dicts as its name does."""

    grab = "grab"
    pour = "pour"
    dispose = "dispose"


#: the subtasks in the order of the task
SUBTASKS: tuple[Subtask, ...] = tuple(Subtask)

SUBTASK_TEXT: dict[Subtask, str] = {
    Subtask.grab: "Grab the cup",
    Subtask.pour: "Pour into the red container",
    Subtask.dispose: "Throw the cup into the green bin",
}
