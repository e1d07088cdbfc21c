"""The protocol as data: pydantic models of a protocol file and its rules.

Every model is frozen and forbids unknown keys. Rules that involve several fields
report the exact field (``conditions[2].label``), so a loader can point at the
line of the file (see :mod:`study_protocol.loading`).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from enum import Enum
from typing import Annotated, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, StrictStr, ValidationError, model_validator
from pydantic_core import InitErrorDetails, PydanticCustomError

from study_protocol.blinding import REVEALING_NAMES, look_alike_words, map_name, revealed_name
from study_protocol.errors import ProtocolError
from study_protocol.words import SUBTASKS, Subtask

ConditionKind = Literal["mode_switching", "action_map"]
TrialKind = Literal["training", "test"]
InstrumentId = Literal["nasa_tlx", "likert"]
CounterbalancingMethod = Literal["latin_square", "random"]

_SNAKE = re.compile(r"[a-z][a-z0-9]*(?:_[a-z0-9]+)*")
_MAX_ID = 40
#: the largest seed: the database stores it as a signed 64-bit integer (BIGINT)
MAX_SEED = 2 ** 63 - 1


class Frozen(BaseModel):
    """Base of the package's models: immutable, unknown keys are errors."""

    model_config = ConfigDict(frozen=True, extra="forbid")


def rule_error(message: str) -> PydanticCustomError:
    """A validation error whose message is exactly ``message`` (no "Value error, ")."""
    return PydanticCustomError("protocol_rule", "{detail}", {"detail": message})


def raise_rule_errors(title: str, errors: list[tuple[tuple[str | int, ...], str, object]]) -> None:
    """Raise one ValidationError holding ``(loc, message, input)`` errors, if there are any.

    Raised inside a model validator, pydantic keeps each ``loc`` (prefixed by the
    model's own location), so the error points at the offending field.
    """
    if errors:
        details = [InitErrorDetails(type=rule_error(msg), loc=loc, input=value) for loc, msg, value in errors]
        raise ValidationError.from_exception_data(title, details)


def _check_identifier(value: str) -> str:
    if len(value) > _MAX_ID or not _SNAKE.fullmatch(value):
        raise rule_error(
            f"{value!r} is not a snake_case identifier (lower-case letters, digits and single "
            f"underscores, starting with a letter, at most {_MAX_ID} characters)")
    return value


def _check_map_reference(value: str) -> str:
    if not value.strip():
        raise rule_error("a map reference must not be empty")
    if value.startswith(("/", "\\", "~")) or re.match(r"[A-Za-z]:[\\/]", value):
        raise rule_error(f"{value!r} is an absolute path; give a path relative to the protocol file "
                         "or a map name, so the protocol works on any machine")
    return value


def _check_seed(value: int) -> int:
    if value > MAX_SEED:
        raise rule_error(f"a seed is at most {MAX_SEED} (2**63 - 1: it is stored as a 64-bit integer)")
    return value


def _check_label(value: str) -> str:
    if not value.strip():
        raise rule_error("a label must not be empty")
    if value != value.strip():
        raise rule_error(f"{value!r} has leading or trailing spaces")
    return value


Identifier = Annotated[StrictStr, AfterValidator(_check_identifier)]
"""A snake_case identifier such as ``ae_loss``."""


class Condition(Frozen):
    """One way of teleoperating the robot, used for a block of trials.

    ``map`` is a path relative to the protocol file or a map name (``maps/noah``);
    it is required for ``action_map`` and forbidden for ``mode_switching``.
    ``speed_gain`` scales the commanded velocity (dimensionless, > 0). ``label``
    is what the participant sees (single-blind: it never names the map).
    """

    id: Identifier
    kind: ConditionKind
    map: Annotated[StrictStr, AfterValidator(_check_map_reference)] | None = None
    speed_gain: float = Field(1.0, gt=0, allow_inf_nan=False, strict=True)
    label: Annotated[StrictStr, Field(max_length=60), AfterValidator(_check_label)]

    @model_validator(mode="after")
    def _map_fits_kind(self) -> Condition:
        if self.kind == "action_map" and self.map is None:
            raise_rule_errors("Condition", [(
                ("map",), "required for an action_map condition (a path relative to the protocol "
                          "file, or a map name)", None)])
        if self.kind == "mode_switching" and self.map is not None:
            raise_rule_errors("Condition", [(
                ("map",), "not allowed for a mode_switching condition (it uses no action map)", self.map)])
        return self


class TrialSpec(Frozen):
    """One trial of a condition: ``training`` or ``test``, ``duration_s`` seconds long."""

    kind: TrialKind
    duration_s: float = Field(gt=0, le=3600, allow_inf_nan=False, strict=True)


class ClockRules(Frozen):
    """When a trial's clock runs. The participant's page is ready when it is open,
    visible and has what ``page_needs`` lists: ``view`` (the 3-D view shows the scene)
    and ``input`` (a controller works: a gamepad seen, or keys used); a lab whose
    participants watch a real robot needs no view. ``wait_for_page``: the clock starts
    only once the page is ready, so no trial time passes before the participant can
    act. ``pause_when_page_away``: it pauses while the page is not ready (hidden,
    reloading, view or controller lost, connection lost) and goes on when it is."""

    wait_for_page: bool = Field(True, strict=True)
    pause_when_page_away: bool = Field(True, strict=True)
    page_needs: tuple[Literal["view", "input"], ...] = ("view", "input")

    @model_validator(mode="after")
    def _distinct(self) -> ClockRules:
        raise_rule_errors("ClockRules", _duplicates("page_needs", self.page_needs))
        return self


class Protocol(Frozen):
    """A whole study protocol.

    Each participant runs ``first`` (if given), then the ``counterbalanced``
    conditions in an order chosen by ``counterbalancing`` (``latin_square``:
    a Williams design, participant k gets row k mod rows; ``random``: a shuffle
    seeded by ``seed`` and k). Every condition runs the same ``trials`` in order,
    followed by the ``questionnaires``. ``outcomes`` are the subtasks scored per trial.
    ``clock`` says when a trial's clock runs (:class:`ClockRules`).
    """

    name: Annotated[StrictStr, Field(min_length=1, max_length=80)] = "protocol"
    description: StrictStr = ""
    conditions: tuple[Condition, ...] = Field(min_length=1)
    first: Identifier | None = None
    counterbalanced: tuple[Identifier, ...] = ()
    counterbalancing: CounterbalancingMethod = "latin_square"
    seed: Annotated[int, Field(ge=0, strict=True), AfterValidator(_check_seed)] = 0
    trials: tuple[TrialSpec, ...] = Field(min_length=1)
    questionnaires: tuple[InstrumentId, ...] = ("nasa_tlx", "likert")
    outcomes: tuple[Subtask, ...] = Field(SUBTASKS, min_length=1)
    clock: ClockRules = Field(default_factory=lambda: ClockRules())

    @model_validator(mode="after")
    def _rules(self) -> Protocol:
        raise_rule_errors("Protocol", _condition_errors(self.conditions) + _order_errors(self)
                          + _duplicates("questionnaires", self.questionnaires)
                          + _duplicates("outcomes", self.outcomes))
        return self

    @property
    def condition_ids(self) -> tuple[str, ...]:
        """The condition ids, in the order of the file."""
        return tuple(c.id for c in self.conditions)

    def condition(self, condition_id: str) -> Condition:
        """The condition with id ``condition_id``; ProtocolError if there is none."""
        for c in self.conditions:
            if c.id == condition_id:
                return c
        raise ProtocolError(f"the protocol has no condition {condition_id!r}; "
                            f"conditions: {', '.join(self.condition_ids)}")


_Errors = list[tuple[tuple[str | int, ...], str, object]]


def _duplicates(field: str, values: Sequence[object]) -> _Errors:
    seen: set[object] = set()
    errors: _Errors = []
    for i, v in enumerate(values):
        if v in seen:
            shown = v.value if isinstance(v, Enum) else v  # 'grab', not <Subtask.grab: 'grab'>
            errors.append(((field, i), f"{shown!r} is listed twice", v))
        seen.add(v)
    return errors


def _condition_errors(conditions: Sequence[Condition]) -> _Errors:
    errors: _Errors = []
    ids: set[str] = set()
    labels: dict[str, str] = {}
    # the variants' names, each map's name and each action map condition's id (a single
    # letter gives nothing away), compared by look-alikes (study_protocol.blinding)
    revealing = (REVEALING_NAMES + tuple(map_name(c.map) for c in conditions if c.map)
                 + tuple(c.id for c in conditions if c.kind == "action_map" and len(c.id) > 1))
    for i, c in enumerate(conditions):
        if c.id in ids:
            errors.append((("conditions", i, "id"), f"condition id {c.id!r} is used twice", c.id))
        ids.add(c.id)
        key = " ".join(look_alike_words(c.label))  # "Method A" and "Method А" (Cyrillic) look the same
        if key in labels:
            errors.append((("conditions", i, "label"), f"label {c.label!r} is also the label of "
                           f"condition {labels[key]!r}; participants could not tell them apart", c.label))
        labels.setdefault(key, c.id)
        name = revealed_name(c.label, revealing)
        if name is not None:
            errors.append((("conditions", i, "label"), f"label {c.label!r} names the map {name!r}; "
                           "participants must not see which map they use (single-blind)", c.label))
    return errors


def _order_errors(p: Protocol) -> _Errors:
    errors: _Errors = []
    ids = p.condition_ids
    known = ", ".join(ids)
    if p.first is not None and p.first not in ids:
        errors.append((("first",), f"{p.first!r} is not a condition id; conditions: {known}", p.first))
    seen: set[str] = set()
    for i, cid in enumerate(p.counterbalanced):
        if cid not in ids:
            errors.append((("counterbalanced", i), f"{cid!r} is not a condition id; conditions: {known}",
                           cid))
        elif cid == p.first:
            errors.append((("counterbalanced", i), f"{cid!r} is fixed first, so it cannot also be "
                           "counterbalanced", cid))
        elif cid in seen:
            errors.append((("counterbalanced", i), f"{cid!r} is listed twice", cid))
        seen.add(cid)
    missing = [cid for cid in ids if cid != p.first and cid not in seen]
    if missing:
        errors.append((("counterbalanced",), "every condition must be either first or counterbalanced; "
                       f"missing: {', '.join(missing)}", list(p.counterbalanced)))
    return errors
