"""Questionnaire instruments: their items, wording and scales, and response validation.

Identifiers follow docs/design.md section 5: ``nasa_tlx`` (items ``mental``, ``physical``,
``temporal``, ``performance``, ``effort``, ``frustration``; 0 to 100 in steps of 5)
and ``likert`` (items ``intuitive``, ``precise``, ``smoothness``, ``undo``,
``control``; 1 = strongly disagree to 7 = strongly agree).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping

from pydantic import Field

from study_protocol.errors import ResponseError
from study_protocol.schema import Frozen


class Item(Frozen):
    """One question: ``text`` is what the participant reads, the anchors label the scale ends."""

    id: str
    title: str
    text: str
    low_anchor: str
    high_anchor: str


class Instrument(Frozen):
    """A questionnaire whose items share one scale: ``minimum`` to ``maximum`` in steps of ``step``."""

    id: str
    title: str
    instructions: str
    items: tuple[Item, ...] = Field(min_length=1)
    minimum: int
    maximum: int
    step: int = Field(gt=0)

    @property
    def item_ids(self) -> tuple[str, ...]:
        """The item ids, in the order they are asked."""
        return tuple(i.id for i in self.items)

    @property
    def scale(self) -> tuple[int, ...]:
        """Every allowed value, lowest first."""
        return tuple(range(self.minimum, self.maximum + 1, self.step))

    def item(self, item_id: str) -> Item:
        """The item ``item_id``; ResponseError if the instrument has none."""
        for i in self.items:
            if i.id == item_id:
                return i
        raise ResponseError(self.id, [(item_id, f"unknown item; items: {', '.join(self.item_ids)}")])


def _tlx(item_id: str, title: str, text: str, low: str = "Very Low", high: str = "Very High") -> Item:
    return Item(id=item_id, title=title, text=text, low_anchor=low, high_anchor=high)


NASA_TLX = Instrument(
    id="nasa_tlx",
    title="NASA Task Load Index",
    instructions="Rate the task you just did with this method on each scale below.",
    items=(
        _tlx("mental", "Mental Demand", "How mentally demanding was the task?"),
        _tlx("physical", "Physical Demand", "How physically demanding was the task?"),
        _tlx("temporal", "Temporal Demand", "How hurried or rushed was the pace of the task?"),
        _tlx("performance", "Performance",
             "How successful were you in accomplishing what you were asked to do?", "Perfect", "Failure"),
        _tlx("effort", "Effort", "How hard did you have to work to accomplish your level of performance?"),
        _tlx("frustration", "Frustration",
             "How insecure, discouraged, irritated, stressed, and annoyed were you?"),
    ),
    minimum=0, maximum=100, step=5,
)


def _likert(item_id: str, title: str, text: str) -> Item:
    return Item(id=item_id, title=title, text=text,
                low_anchor="1 = strongly disagree", high_anchor="7 = strongly agree")


LIKERT = Instrument(
    id="likert",
    title="Your experience with this method",
    instructions="How much do you agree with each statement about the method you just used?",
    items=(
        _likert("intuitive", "Intuitive",
                "The robot moved the way I intended when I moved the joystick."),
        _likert("precise", "Precise", "I could place the robot precisely where I wanted it."),
        _likert("smoothness", "Smoothness", "The robot moved smoothly, without jerks or sudden changes."),
        _likert("undo", "Undo",
                "When the robot moved the wrong way, I could easily undo or correct the motion."),
        _likert("control", "Control", "I felt in control of the robot."),
    ),
    minimum=1, maximum=7, step=1,
)

INSTRUMENTS: dict[str, Instrument] = {i.id: i for i in (NASA_TLX, LIKERT)}


def known_instruments() -> tuple[str, ...]:
    """The instrument ids: ``nasa_tlx``, ``likert``."""
    return tuple(INSTRUMENTS)


def get_instrument(instrument_id: str) -> Instrument:
    """The instrument ``instrument_id``; ResponseError listing the known ids if there is none."""
    try:
        return INSTRUMENTS[instrument_id]
    except (KeyError, TypeError):
        raise ResponseError(str(instrument_id), [("", "unknown instrument; instruments: "
                                                  + ", ".join(INSTRUMENTS))]) from None


_SHOWN = 40  # characters of a value shown in a message; a longer one is cut


def shown(value: object) -> str:
    """``repr(value)``, cut to a few dozen characters: an answer may be an integer of
    thousands of digits (which ``repr`` refuses past 4300) or a long string."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10 ** _SHOWN:
        digits = math.floor(math.log10(abs(value))) + 1
        return f"{'a negative' if value < 0 else 'an'} integer of {digits} digits"
    text = repr(value)
    return text if len(text) <= _SHOWN else f"{text[:_SHOWN]}... ({len(text)} characters)"


def describe_value(value: object) -> str:
    """A value and its type in words, for messages: ``a boolean (true)``, ``a string ('5')``."""
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return f"a boolean ({str(value).lower()})"
    if isinstance(value, str):
        return f"a string ({shown(value)})"
    return f"{type(value).__name__} ({shown(value)})"


def check_value(value: object, minimum: int, maximum: int, step: int) -> tuple[int | None, str | None]:
    """``(value as int, None)`` if ``value`` is on the scale, else ``(None, why not)``.

    Integers and whole floats are numbers; booleans and strings are not. An integer of
    any size is compared exactly (never converted to a float, which would overflow).
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return None, f"expected a number, got {describe_value(value)}"
    if not isinstance(value, int) and not math.isfinite(value):
        return None, f"expected a finite number, got {value!r}"
    scale = f"{minimum} to {maximum}" + (f" in steps of {step}" if step != 1 else "")
    # typeshed's numbers.Real declares neither the comparison with an int nor __int__ (every Real
    # has both), hence the ignores below
    if value < minimum or value > maximum:  # type: ignore[operator]
        return None, f"{shown(value)} is out of range ({scale})"
    if value != int(value) or (int(value) - minimum) % step:  # type: ignore[call-overload]
        return None, f"{shown(value)} is not on the scale ({scale})"
    return int(value), None  # type: ignore[call-overload]


def validate_response(instrument: str | Instrument, answers: Mapping[str, object]) -> dict[str, int]:
    """Check a response to ``instrument`` and return ``{item: value}`` in item order.

    Raises ResponseError naming every missing item, unknown item, value that is
    not a number (booleans are not numbers), out of range or off the scale's step.
    """
    inst = instrument if isinstance(instrument, Instrument) else get_instrument(instrument)
    if not isinstance(answers, Mapping):
        raise ResponseError(inst.id, [("", f"expected a mapping of item to value, got "
                                       f"{describe_value(answers)}")])
    problems: list[tuple[str, str]] = []
    values: dict[str, int] = {}
    for item_id in inst.item_ids:
        if item_id not in answers:
            problems.append((item_id, "missing"))
            continue
        value, why = check_value(answers[item_id], inst.minimum, inst.maximum, inst.step)
        if why is not None:
            problems.append((item_id, why))
        else:
            values[item_id] = value  # type: ignore[assignment]
    for key in answers:
        if key not in inst.item_ids:
            problems.append((str(key), f"unknown item; items: {', '.join(inst.item_ids)}"))
    if problems:
        raise ResponseError(inst.id, problems)
    return values
