"""Counterbalancing: which order of conditions each participant gets.

``latin_square`` uses a Williams design over the counterbalanced conditions:
for n conditions, n rows if n is even and 2n rows if n is odd (each row and its
reverse). Every condition appears in every position equally often, and every
ordered pair of neighbours equally often (once for even n, twice for odd n).
Participant k (0-based enrolment index) gets row ``k mod rows``. ``random``
shuffles the counterbalanced conditions with a generator seeded by the
protocol's seed and k, so the same seed and k always give the same order.
"""

from __future__ import annotations

import random
from collections.abc import Mapping, Sequence
from typing import Any

from pydantic import Field, ValidationError, model_validator

from study_protocol.errors import AssignmentError, ProtocolError
from study_protocol.schema import MAX_SEED, CounterbalancingMethod, Frozen, Identifier, Protocol, raise_rule_errors


def williams_square(n: int) -> tuple[tuple[int, ...], ...]:
    """Rows of a balanced Latin square (Williams design) over ``0 .. n-1``.

    Row 0 is ``0, 1, n-1, 2, n-2, ...``; row r adds r (mod n) to each entry; for odd
    n the reversed rows follow. ``n = 0`` and ``n = 1`` give a single row.
    """
    if not isinstance(n, int) or isinstance(n, bool) or n < 0:
        raise ProtocolError(f"a Latin square needs a whole number of conditions >= 0, got {n!r}")
    if n <= 1:
        return (tuple(range(n)),)
    first, low, high = [0], 1, n - 1
    while len(first) < n:
        first.append(low)
        low += 1
        if len(first) < n:
            first.append(high)
            high -= 1
    rows = [tuple((x + r) % n for x in first) for r in range(n)]
    if n % 2:
        rows += [row[::-1] for row in rows]
    return tuple(rows)


def latin_square_orders(protocol: Protocol) -> tuple[tuple[str, ...], ...]:
    """Every full order of condition ids (the fixed first one included) the Latin square gives."""
    rest = protocol.counterbalanced
    head = (protocol.first,) if protocol.first is not None else ()
    return tuple(head + tuple(rest[i] for i in row) for row in williams_square(len(rest)))


class Assignment(Frozen):
    """The order of conditions one participant runs, and how it was chosen.

    ``order`` holds every condition id, the fixed first one included. ``row`` is the
    Latin-square row (for ``latin_square``); ``seed`` the protocol seed (for ``random``).
    """

    participant_index: int = Field(ge=0, strict=True)
    order: tuple[Identifier, ...] = Field(min_length=1)
    method: CounterbalancingMethod
    row: int | None = Field(None, ge=0, strict=True)
    seed: int | None = Field(None, ge=0, le=MAX_SEED, strict=True)

    @model_validator(mode="after")
    def _consistent(self) -> Assignment:
        errors: list[tuple[tuple[str | int, ...], str, object]] = []
        if len(set(self.order)) != len(self.order):
            errors.append((("order",), "a condition appears twice", list(self.order)))
        if self.method == "latin_square" and (self.row is None or self.seed is not None):
            errors.append((("row",), "a latin_square assignment has a row and no seed", self.row))
        if self.method == "random" and (self.seed is None or self.row is not None):
            errors.append((("seed",), "a random assignment has a seed and no row", self.seed))
        raise_rule_errors("Assignment", errors)
        return self

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able dict; :meth:`from_dict` reads it back."""
        return self.model_dump(mode="json")

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Assignment:
        """Read a dict made by :meth:`to_dict`; AssignmentError if it is not one."""
        if not isinstance(data, Mapping):
            raise AssignmentError(f"an assignment must be a mapping, got {type(data).__name__}")
        try:
            return cls.model_validate(data)
        except ValidationError as exc:
            raise AssignmentError("invalid assignment: " + "; ".join(
                f"{'.'.join(map(str, e['loc'])) or 'assignment'}: {e['msg']}"
                for e in exc.errors(include_url=False))) from None


def assign(protocol: Protocol, participant_index: int) -> Assignment:
    """The order of conditions for the participant enrolled ``participant_index``-th (0-based)."""
    if not isinstance(participant_index, int) or isinstance(participant_index, bool) or participant_index < 0:
        raise AssignmentError(f"participant_index must be a whole number >= 0, got {participant_index!r}")
    k = participant_index
    if protocol.counterbalancing == "latin_square":
        orders = latin_square_orders(protocol)
        row = k % len(orders)
        return Assignment(participant_index=k, order=orders[row], method="latin_square", row=row)
    rest = list(protocol.counterbalanced)
    random.Random(f"teleop-study:{protocol.seed}:{k}").shuffle(rest)
    head = (protocol.first,) if protocol.first is not None else ()
    return Assignment(participant_index=k, order=head + tuple(rest), method="random", seed=protocol.seed)


def check_assignment(protocol: Protocol, assignment: Assignment) -> None:
    """Raise AssignmentError unless ``assignment`` runs every condition of ``protocol`` once,
    with the fixed first condition first."""
    order: Sequence[str] = assignment.order
    if sorted(order) != sorted(protocol.condition_ids):
        raise AssignmentError(f"the assignment order {', '.join(order)} does not match the protocol's "
                              f"conditions {', '.join(protocol.condition_ids)}")
    if protocol.first is not None and order[0] != protocol.first:
        raise AssignmentError(f"the assignment starts with {order[0]!r}, but the protocol fixes "
                              f"{protocol.first!r} first")
