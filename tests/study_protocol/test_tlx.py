"""NASA-TLX scores: raw score and the 15 pairwise comparisons."""

from __future__ import annotations

from collections import Counter

import pytest

from study_protocol import (
    NASA_TLX,
    TLX_PAIR_IDS,
    TLX_PAIRS,
    ResponseError,
    pair_id,
    tlx_raw_score,
    tlx_weighted_score,
    tlx_weights,
)

RATINGS = dict(mental=80, physical=10, temporal=50, performance=25, effort=70, frustration=35)


def first_of_each_pair():
    return {pair_id(a, b): a for a, b in TLX_PAIRS}


def test_the_fifteen_pairs():
    assert len(TLX_PAIRS) == 15 and len({frozenset(p) for p in TLX_PAIRS}) == 15
    assert Counter(x for p in TLX_PAIRS for x in p) == dict.fromkeys(NASA_TLX.item_ids, 5)
    assert TLX_PAIR_IDS[0] == "mental_vs_physical" and len(set(TLX_PAIR_IDS)) == 15


def test_raw_score_is_the_mean_of_the_six():
    assert tlx_raw_score(RATINGS) == pytest.approx(270 / 6)
    with pytest.raises(ResponseError, match="nasa_tlx.mental: 81 is not on the scale"):
        tlx_raw_score({**RATINGS, "mental": 81})


def test_weights_count_how_often_each_subscale_was_chosen():
    weights = tlx_weights(first_of_each_pair())
    assert weights == dict(mental=5, physical=4, temporal=3, performance=2, effort=1, frustration=0)
    assert sum(weights.values()) == 15


def test_weighted_score():
    weights = dict(mental=5, physical=4, temporal=3, performance=2, effort=1, frustration=0)
    expected = (5 * 80 + 4 * 10 + 3 * 50 + 2 * 25 + 1 * 70) / 15
    assert tlx_weighted_score(RATINGS, weights) == pytest.approx(expected)
    assert tlx_weighted_score(dict.fromkeys(NASA_TLX.item_ids, 40), weights) == pytest.approx(40)


def test_bad_choices_name_the_pair():
    choices = first_of_each_pair()
    choices["mental_vs_physical"] = "effort"
    choices["temporal_vs_effort"] = True
    del choices["effort_vs_frustration"]
    choices["mental_vs_mental"] = "mental"
    with pytest.raises(ResponseError) as info:
        tlx_weights(choices)
    found = dict(info.value.problems)
    assert found["mental_vs_physical"] == "choose 'mental' or 'physical', got a string ('effort')"
    assert "got a boolean" in found["temporal_vs_effort"]
    assert found["effort_vs_frustration"] == "missing"
    assert "unknown pair" in found["mental_vs_mental"]
    assert str(info.value).startswith("invalid nasa_tlx_pairs response: nasa_tlx_pairs.mental_vs_physical")


@pytest.mark.parametrize("change, fragment", [
    ({"mental": 4}, "the weights sum to 14, not 15"),
    ({"mental": 6, "physical": 3}, "mental: 6 is out of range (0 to 5)"),
    ({"mental": True}, "mental: expected a number, got a boolean"),
    ({"mental": 4.5}, "mental: 4.5 is not on the scale"),
    ({"stress": 0}, "stress: unknown subscale"),
])
def test_bad_weights(change, fragment):
    weights = {**dict(mental=5, physical=4, temporal=3, performance=2, effort=1, frustration=0), **change}
    with pytest.raises(ResponseError, match="invalid nasa_tlx_weights response") as info:
        tlx_weighted_score(RATINGS, weights)
    assert fragment in str(info.value)
