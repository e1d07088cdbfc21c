"""NASA-TLX scores: the raw score and the optional pairwise-comparison weighting.

Raw TLX is the mean of the six ratings. With weighting, the participant sees the
15 pairs of subscales and picks the one that contributed more to the workload;
a subscale's weight is how often it was picked (the weights sum to 15), and the
weighted score is ``sum(weight * rating) / 15``.
"""

from __future__ import annotations

from collections.abc import Mapping
from itertools import combinations

from study_protocol.errors import ResponseError
from study_protocol.instruments import NASA_TLX, check_value, describe_value, validate_response

#: The 15 pairs of subscales, each once, in item order.
TLX_PAIRS: tuple[tuple[str, str], ...] = tuple(combinations(NASA_TLX.item_ids, 2))
PAIRS_INSTRUMENT = "nasa_tlx_pairs"
_TOTAL = len(TLX_PAIRS)


def pair_id(a: str, b: str) -> str:
    """The key of a pairwise comparison: ``pair_id("mental", "physical") == "mental_vs_physical"``."""
    return f"{a}_vs_{b}"


TLX_PAIR_IDS: tuple[str, ...] = tuple(pair_id(a, b) for a, b in TLX_PAIRS)


def tlx_raw_score(ratings: Mapping[str, object]) -> float:
    """The raw NASA-TLX score: the mean of the six ratings (0 to 100)."""
    values = validate_response(NASA_TLX, ratings)
    return sum(values.values()) / len(values)


def tlx_weights(choices: Mapping[str, object]) -> dict[str, int]:
    """Subscale weights from the 15 choices ``{"mental_vs_physical": "mental", ...}``.

    Each weight is the number of pairs in which that subscale was chosen (0 to 5);
    they sum to 15. Raises ResponseError for a missing, unknown or impossible choice.
    """
    if not isinstance(choices, Mapping):
        raise ResponseError(PAIRS_INSTRUMENT, [("", f"expected a mapping of pair to choice, got "
                                                f"{describe_value(choices)}")])
    problems: list[tuple[str, str]] = []
    weights = dict.fromkeys(NASA_TLX.item_ids, 0)
    for (a, b), key in zip(TLX_PAIRS, TLX_PAIR_IDS):
        if key not in choices:
            problems.append((key, "missing"))
        elif not isinstance(choices[key], str) or choices[key] not in (a, b):
            problems.append((key, f"choose {a!r} or {b!r}, got {describe_value(choices[key])}"))
        else:
            weights[choices[key]] += 1  # type: ignore[index]
    for key in choices:
        if key not in TLX_PAIR_IDS:
            problems.append((str(key), "unknown pair; pairs are named like 'mental_vs_physical'"))
    if problems:
        raise ResponseError(PAIRS_INSTRUMENT, problems)
    return weights


def tlx_weighted_score(ratings: Mapping[str, object], weights: Mapping[str, object]) -> float:
    """The weighted NASA-TLX score ``sum(weight * rating) / 15`` (0 to 100).

    ``weights`` is what :func:`tlx_weights` returns: whole numbers 0 to 5 per
    subscale, summing to 15.
    """
    values = validate_response(NASA_TLX, ratings)
    problems: list[tuple[str, str]] = []
    checked: dict[str, int] = {}
    if not isinstance(weights, Mapping):
        raise ResponseError("nasa_tlx_weights", [("", f"expected a mapping of subscale to weight, got "
                                                  f"{describe_value(weights)}")])
    for item_id in NASA_TLX.item_ids:
        if item_id not in weights:
            problems.append((item_id, "missing"))
            continue
        value, why = check_value(weights[item_id], 0, len(NASA_TLX.items) - 1, 1)
        if why is not None:
            problems.append((item_id, why))
        else:
            checked[item_id] = value  # type: ignore[assignment]
    for key in weights:
        if key not in NASA_TLX.item_ids:
            problems.append((str(key), f"unknown subscale; subscales: {', '.join(NASA_TLX.item_ids)}"))
    if not problems and sum(checked.values()) != _TOTAL:
        problems.append(("", f"the weights sum to {sum(checked.values())}, not {_TOTAL}"))
    if problems:
        raise ResponseError("nasa_tlx_weights", problems)
    return sum(checked[k] * values[k] for k in values) / _TOTAL
