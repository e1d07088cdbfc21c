"""Questionnaire instruments: identifiers, wording, scales and response validation."""

from __future__ import annotations

from typing import get_args

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from study_protocol import (
    INSTRUMENTS,
    LIKERT,
    NASA_TLX,
    ProtocolError,
    ResponseError,
    get_instrument,
    known_instruments,
    validate_response,
)
from study_protocol.schema import InstrumentId

TLX_ITEMS = ("mental", "physical", "temporal", "performance", "effort", "frustration")
LIKERT_ITEMS = ("intuitive", "precise", "smoothness", "undo", "control")


def tlx(**changes):
    answers = dict(mental=50, physical=20, temporal=35, performance=10, effort=60, frustration=0)
    answers.update(changes)
    return answers


def likert(**changes):
    answers = dict(intuitive=6, precise=5, smoothness=7, undo=3, control=4)
    answers.update(changes)
    return answers


def problems(instrument, answers):
    with pytest.raises(ResponseError) as info:
        validate_response(instrument, answers)
    assert isinstance(info.value, ProtocolError)
    return dict(info.value.problems), str(info.value)


def test_identifiers_are_those_of_the_exports():
    assert known_instruments() == ("nasa_tlx", "likert")
    assert NASA_TLX.item_ids == TLX_ITEMS and LIKERT.item_ids == LIKERT_ITEMS
    assert set(get_args(InstrumentId)) == set(INSTRUMENTS)


def test_scales():
    assert NASA_TLX.scale == tuple(range(0, 101, 5)) and len(NASA_TLX.scale) == 21
    assert LIKERT.scale == (1, 2, 3, 4, 5, 6, 7)


def test_nasa_tlx_wording_and_anchors():
    assert NASA_TLX.item("mental").text == "How mentally demanding was the task?"
    assert NASA_TLX.item("temporal").text == "How hurried or rushed was the pace of the task?"
    assert NASA_TLX.item("frustration").title == "Frustration"
    for item in NASA_TLX.items:
        expected = ("Perfect", "Failure") if item.id == "performance" else ("Very Low", "Very High")
        assert (item.low_anchor, item.high_anchor) == expected


def test_likert_statements_and_anchors():
    texts = [i.text for i in LIKERT.items]
    assert len(set(texts)) == 5 and all(t.endswith(".") for t in texts)
    assert "undo" in LIKERT.item("undo").text and "control" in LIKERT.item("control").text
    assert all(i.low_anchor == "1 = strongly disagree" and i.high_anchor == "7 = strongly agree"
               for i in LIKERT.items)


def test_a_valid_response_comes_back_as_ints_in_item_order():
    answers = dict(reversed(list(tlx(mental=55.0).items())))
    values = validate_response("nasa_tlx", answers)
    assert list(values) == list(TLX_ITEMS) and values["mental"] == 55 and type(values["mental"]) is int
    assert validate_response(LIKERT, likert()) == likert()


def test_scale_ends_are_allowed():
    assert validate_response("nasa_tlx", tlx(mental=0, effort=100))["effort"] == 100
    assert validate_response("likert", likert(undo=1, control=7))["undo"] == 1


@pytest.mark.parametrize("value, fragment", [
    (True, "expected a number, got a boolean (true)"), (False, "got a boolean (false)"),
    ("50", "expected a number, got a string ('50')"), (None, "got nothing (null)"), ([50], "got list"),
    (52, "52 is not on the scale (0 to 100 in steps of 5)"), (52.5, "52.5 is not on the scale"),
    (105, "105 is out of range (0 to 100 in steps of 5)"), (-5, "-5 is out of range"),
    (float("nan"), "expected a finite number, got nan"), (float("inf"), "finite number"),
])
def test_bad_tlx_values_name_the_item(value, fragment):
    found, message = problems("nasa_tlx", tlx(effort=value))
    assert list(found) == ["effort"] and fragment in found["effort"]
    assert f"nasa_tlx.effort: {found['effort']}" in message


@pytest.mark.parametrize("value, fragment", [
    (0, "0 is out of range (1 to 7)"), (8, "8 is out of range"), (3.5, "3.5 is not on the scale (1 to 7)"),
    (True, "boolean"), ("4", "string"),
])
def test_bad_likert_values_name_the_item(value, fragment):
    found, _ = problems("likert", likert(precise=value))
    assert list(found) == ["precise"] and fragment in found["precise"]


def test_missing_and_unknown_items_are_each_named():
    answers = tlx(fun=3)
    del answers["temporal"], answers["frustration"]
    found, message = problems("nasa_tlx", answers)
    assert found == {"temporal": "missing", "frustration": "missing",
                     "fun": "unknown item; items: mental, physical, temporal, performance, effort, "
                            "frustration"}
    assert message.startswith("invalid nasa_tlx response: nasa_tlx.temporal: missing; ")


def test_every_problem_is_reported_at_once():
    found, _ = problems("likert", {"intuitive": 9, "precise": "x", "smoothness": True, "undo": 2})
    assert set(found) == {"intuitive", "precise", "smoothness", "control"}


def test_an_empty_or_non_mapping_response():
    found, _ = problems("likert", {})
    assert found == dict.fromkeys(LIKERT_ITEMS, "missing")
    found, message = problems("likert", [1, 2, 3, 4, 5])
    assert "expected a mapping of item to value" in message


def test_unknown_instrument_lists_the_known_ones():
    with pytest.raises(ResponseError, match="sus: unknown instrument; instruments: nasa_tlx, likert"):
        validate_response("sus", {})
    with pytest.raises(ResponseError, match="unknown instrument"):
        get_instrument("SUS")
    with pytest.raises(ResponseError, match="likert.fun: unknown item"):
        LIKERT.item("fun")


@pytest.mark.parametrize("value, fragment", [
    (10 ** 400, "an integer of 401 digits is out of range (0 to 100 in steps of 5)"),
    (-10 ** 5000, "a negative integer of 5001 digits is out of range"),  # past repr's 4300 digits
    (2 ** 1024, "out of range"), ("x" * 500, "a string ('xxxx"),
], ids=["1e400", "-1e5000", "2**1024", "long string"])
def test_integers_past_float_range_and_long_values_are_refused_in_a_short_message(value, fragment):
    found, message = problems("nasa_tlx", tlx(mental=value))
    assert list(found) == ["mental"] and fragment in found["mental"] and len(found["mental"]) < 200


past_float = st.integers(min_value=2 ** 1024, max_value=10 ** 600) | st.integers(min_value=-10 ** 600,
                                                                                  max_value=-2 ** 1024)
any_value = (past_float | st.integers() | st.floats(allow_nan=True, allow_infinity=True) | st.booleans()
             | st.none() | st.text(max_size=50) | st.lists(st.integers(), max_size=3))


@settings(max_examples=300, deadline=None)
@given(instrument=st.sampled_from(["nasa_tlx", "likert"]),
       answers=st.dictionaries(st.sampled_from(TLX_ITEMS + LIKERT_ITEMS + ("other",)), any_value, max_size=12))
def test_any_response_is_accepted_or_refused_by_item_never_anything_else(instrument, answers):
    try:
        values = validate_response(instrument, answers)
    except ResponseError as error:
        assert error.problems and all(len(msg) < 300 for _, msg in error.problems)
        return
    inst = get_instrument(instrument)
    assert all(isinstance(v, int) and inst.minimum <= v <= inst.maximum for v in values.values())
