"""Outcome categories of a trial (the paper's Fig. 8)."""

import itertools

import pytest

from study_protocol import OUTCOMES, classify_outcome


@pytest.mark.parametrize("grab,pour,dispose,expected", [
    (True, True, True, "full"),
    (True, False, True, "no_pour"),
    (True, True, False, "partial"),
    (True, False, False, "partial"),
    (False, True, False, "partial"),
    (False, False, True, "partial"),
    (False, False, False, "none"),
])
def test_categories(grab, pour, dispose, expected):
    assert classify_outcome(grab, pour, dispose) == expected


def test_every_combination_has_a_known_category():
    seen = {classify_outcome(*c) for c in itertools.product((False, True), repeat=3)}
    assert seen == set(OUTCOMES)
