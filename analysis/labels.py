"""Names of the study's conditions for people, and the order they are shown in.

Condition ids are the protocol's (docs/design.md section 5: ``ms``, ``noah``,
``ae_loss``, ``scl`` and any other id a protocol defines).
"""

from __future__ import annotations

from collections.abc import Iterable

#: the paper's mappings, in the order its figures show them
PAPER_ORDER: tuple[str, ...] = ("ms", "noah", "ae_loss", "scl")

_LABELS = {
    "ms": "Mode switching",
    "noah": "NOAH",
    "noah_loss": "NOAH (Loss)",
    "ae": "AE",
    "ae_loss": "AE (Loss)",
    "scl": "SCL",
}


def condition_label(condition_id: str) -> str:
    """``"AE (Loss)"`` for ``ae_loss``; an unknown id is shown as it is."""
    return _LABELS.get(condition_id, condition_id)


def ordered_conditions(condition_ids: Iterable[str]) -> list[str]:
    """The distinct ids, the paper's mappings first in the paper's order, then the rest sorted."""
    ids = set(condition_ids)
    known = [c for c in PAPER_ORDER if c in ids]
    return known + sorted(ids - set(known))
