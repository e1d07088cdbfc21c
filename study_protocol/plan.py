"""The session plan: the ordered steps one participant goes through.

Steps, with their stable ids:

- ``consent``
- per condition, at position p (1-based) of the participant's order:
  ``c{p}.trial{i}`` for each trial i (1-based, in protocol order), then
  ``c{p}.{instrument}`` for each questionnaire (``c1.nasa_tlx``, ``c1.likert``)
- ``final`` (the closing page)

A plan is rebuilt from the protocol and the stored assignment; the same inputs
always give the same steps and ids.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from study_protocol.counterbalance import Assignment, check_assignment
from study_protocol.errors import ProtocolError
from study_protocol.schema import Frozen, InstrumentId, Protocol, TrialKind

StepKind = Literal["consent", "trial", "questionnaire", "final"]


class Step(Frozen):
    """One step of a session.

    ``position`` is the 1-based place of the step's condition in the participant's
    order and ``trial_index`` the 1-based trial within that condition (the
    ``position`` and ``trial_index`` columns of the exports). ``condition_label``
    is what the participant may see; ``condition_id`` is for the experimenter.
    """

    id: str
    kind: StepKind
    position: int | None = None
    condition_id: str | None = None
    condition_label: str | None = None
    trial_index: int | None = None
    trial_kind: TrialKind | None = None
    duration_s: float | None = Field(None, gt=0)
    instrument: InstrumentId | None = None


class SessionPlan(Frozen):
    """The ordered steps of one participant's session, with the assignment they follow."""

    assignment: Assignment
    steps: tuple[Step, ...]

    @property
    def step_ids(self) -> tuple[str, ...]:
        """The ids of the steps, in order."""
        return tuple(s.id for s in self.steps)

    def index(self, step_id: str) -> int:
        """Position of ``step_id`` in :attr:`steps`; ProtocolError if the plan has no such step."""
        for i, s in enumerate(self.steps):
            if s.id == step_id:
                return i
        raise ProtocolError(f"the session plan has no step {step_id!r}; steps: {', '.join(self.step_ids)}")

    def step(self, step_id: str) -> Step:
        """The step with id ``step_id``; ProtocolError if the plan has no such step."""
        return self.steps[self.index(step_id)]

    def condition_steps(self, condition_id: str) -> tuple[Step, ...]:
        """The trials and questionnaires of one condition, in order."""
        return tuple(s for s in self.steps if s.condition_id == condition_id)


def step_count(protocol: Protocol) -> int:
    """How many steps a session of ``protocol`` has, whatever the order: consent, each
    condition's trials and questionnaires, and the end."""
    return 2 + len(protocol.conditions) * (len(protocol.trials) + len(protocol.questionnaires))


def build_plan(protocol: Protocol, assignment: Assignment) -> SessionPlan:
    """The steps of a session of ``protocol`` in the order of ``assignment``.

    Raises AssignmentError if the assignment does not fit the protocol.
    """
    check_assignment(protocol, assignment)
    steps = [Step(id="consent", kind="consent")]
    for position, condition_id in enumerate(assignment.order, start=1):
        condition = protocol.condition(condition_id)
        common = dict(position=position, condition_id=condition.id, condition_label=condition.label)
        for i, trial in enumerate(protocol.trials, start=1):
            steps.append(Step(id=f"c{position}.trial{i}", kind="trial", trial_index=i,
                              trial_kind=trial.kind, duration_s=trial.duration_s, **common))
        for instrument in protocol.questionnaires:
            steps.append(Step(id=f"c{position}.{instrument}", kind="questionnaire",
                              instrument=instrument, **common))
    steps.append(Step(id="final", kind="final"))
    return SessionPlan(assignment=assignment, steps=tuple(steps))
