"""Each protocol rule, one by one, with the field and line its error names."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from study_protocol import Condition, Protocol, ProtocolError, ProtocolFileError, parse_protocol

from .helpers import BASE, edit, line_of


def issues_of(text: str):
    """The issues a bad protocol text raises."""
    with pytest.raises(ProtocolFileError) as info:
        parse_protocol(text, "protocol.yaml")
    return info.value.issues


def issue_of(text: str, field: str | None = None):
    """The issue for ``field`` (or the only issue) a bad protocol text raises."""
    issues = issues_of(text)
    if field is None:
        assert len(issues) == 1, "\n".join(map(str, issues))
        return issues[0]
    found = [i for i in issues if i.field == field]
    assert len(found) == 1, "\n".join(map(str, issues))
    return found[0]


def assert_issue(text: str, field: str, fragment: str, line: int) -> None:
    issue = issue_of(text, field)
    assert issue.line == line, str(issue)
    assert fragment in issue.message
    assert str(issue).startswith(f"protocol.yaml line {line}, {field}: ")


def test_the_base_file_is_valid():
    p = parse_protocol(BASE, "protocol.yaml")
    assert p.condition_ids == ("ms", "noah", "scl")
    assert p.condition("noah").speed_gain == 1.5 and p.condition("scl").speed_gain == 1.0
    assert p.counterbalancing == "latin_square" and p.seed == 0  # defaults


def test_message_gives_file_line_field_and_pydantic_reason():
    text = edit(BASE, "    map: maps/scl\n", "    map: maps/scl\n    speed_gain: 0\n")
    with pytest.raises(ProtocolError) as info:
        parse_protocol(text, "protocol.yaml")
    assert str(info.value) == (
        "protocol.yaml line 14, conditions[2].speed_gain: Input should be greater than 0")


@pytest.mark.parametrize("bad", ["Noah", "ae-loss", "2ae", "ae__loss", "_ae", "ae_", "a" * 41])
def test_condition_id_must_be_snake_case(bad):
    text = edit(BASE, "id: noah", f"id: {bad}")
    assert_issue(text, "conditions[1].id", "not a snake_case identifier", line_of(text, f"id: {bad}"))


def test_condition_id_must_be_a_string():
    text = edit(BASE, "id: noah", "id: 12")
    assert_issue(text, "conditions[1].id", "valid string", line_of(text, "id: 12"))


def test_condition_ids_are_unique():
    text = edit(BASE, "id: scl", "id: noah")
    assert_issue(text, "conditions[2].id", "condition id 'noah' is used twice", line_of(text, "id: noah", 2))
    assert_issue(text, "counterbalanced[1]", "'scl' is not a condition id", line_of(text, "counterbalanced"))


def test_condition_kind_is_one_of_two():
    text = edit(BASE, "kind: mode_switching", "kind: joystick")
    assert_issue(text, "conditions[0].kind", "'mode_switching' or 'action_map'", line_of(text, "joystick"))


def test_action_map_needs_a_map_reported_at_its_condition():
    text = edit(BASE, "    map: maps/scl\n", "")
    assert_issue(text, "conditions[2].map", "required for an action_map condition", line_of(text, "id: scl"))


def test_mode_switching_takes_no_map():
    text = edit(BASE, "    kind: mode_switching\n", "    kind: mode_switching\n    map: maps/ms\n")
    assert_issue(text, "conditions[0].map", "not allowed for a mode_switching", line_of(text, "maps/ms"))


@pytest.mark.parametrize("ref", ["/maps/noah", "'C:\\maps\\noah'", "~/maps/noah"])
def test_map_reference_is_relative(ref):
    text = edit(BASE, "map: maps/noah", f"map: {ref}")
    assert_issue(text, "conditions[1].map", "absolute path", line_of(text, "map: "))


def test_map_reference_may_be_a_name_or_go_up_a_folder():
    p = parse_protocol(edit(edit(BASE, "map: maps/noah", "map: study_noah"), "maps/scl", "../maps/scl"))
    assert p.condition("noah").map == "study_noah" and p.condition("scl").map == "../maps/scl"


def test_map_reference_is_not_empty():
    text = edit(BASE, "map: maps/noah", 'map: " "')
    assert_issue(text, "conditions[1].map", "must not be empty", line_of(text, 'map: " "'))


@pytest.mark.parametrize("value, fragment", [
    ("0", "greater than 0"), ("-1.5", "greater than 0"), ("fast", "valid number"),
    ("true", "valid number"), (".inf", "finite number"), ("[1]", "valid number"),
])
def test_speed_gain_is_a_positive_number(value, fragment):
    text = edit(BASE, "speed_gain: 1.5", f"speed_gain: {value}")
    assert_issue(text, "conditions[1].speed_gain", fragment, line_of(text, "speed_gain"))


def test_label_is_required():
    text = edit(BASE, "    label: Method C\n", "")
    assert_issue(text, "conditions[2].label", "required, but missing", line_of(text, "id: scl"))


@pytest.mark.parametrize("value, fragment", [
    ('""', "must not be empty"), ('" Method C"', "leading or trailing spaces"),
    ("Method " + "C" * 60, "at most 60 characters"), ("3", "valid string"),
])
def test_label_is_a_short_trimmed_text(value, fragment):
    text = edit(BASE, "label: Method C", f"label: {value}")
    assert_issue(text, "conditions[2].label", fragment, line_of(text, f"label: {value}"))


@pytest.mark.parametrize("label", ["Method B", "method  b", "METHOD B"])
def test_labels_are_unique_ignoring_case_and_spacing(label):
    text = edit(BASE, "label: Method C", f"label: {label}")
    assert_issue(text, "conditions[2].label", "is also the label of condition 'noah'; participants could not "
                 "tell them apart", line_of(text, f"label: {label}", 2 if label == "Method B" else 1))


@pytest.mark.parametrize("label, name", [
    ("Method NOAH", "noah"), ("scl", "scl"), ("The AE (Loss) one", "ae_loss"),
    ("Linear method", "linear"), ("Method-noah-2", "noah"),
])
def test_labels_do_not_name_a_map(label, name):
    text = edit(BASE, "label: Method C", f"label: {label}")
    issue = issue_of(text)
    assert (issue.field, issue.line) == ("conditions[2].label", line_of(text, f"label: {label}"))
    assert f"names the map {name!r}" in issue.message and "single-blind" in issue.message


@pytest.mark.parametrize("label, name", [
    ("N O A H", "noah"), ("N.O.A.H", "noah"), ("n0ah", "noah"), ("Method NO AH", "noah"),
    ("\uff2e\uff2f\uff21\uff28", "noah"),  # full-width
    ("N\u041e\u0410\u041d", "noah"),  # Cyrillic O, A and H after a Latin N
    ("\u039d\u039f\u0391\u0397", "noah"),  # Greek capitals
    ("\U0001d40d\U0001d40e\U0001d400\U0001d407", "noah"),  # mathematical bold
    ("no\u200bah", "noah"),  # a zero-width space inside
    ("N\u00f6ah", "noah"), ("5CL", "scl"), ("Method \u0410\u0415", "ae"), ("A E (L o s s)", "ae_loss"),
    ("1inear", "linear"), ("Non-l1near", "nonlinear"),
])
def test_labels_do_not_name_a_map_by_a_look_alike(label, name):
    text = edit(BASE, "label: Method C", f'label: "{label}"')
    issue = issue_of(text)
    assert issue.field == "conditions[2].label"
    assert f"names the map {name!r}" in issue.message and "single-blind" in issue.message


def test_labels_do_not_name_an_action_map_condition_s_id():
    text = edit(edit(BASE, "id: scl", "id: fancy"), "[noah, scl]", "[noah, fancy]")
    issue = issue_of(edit(text, "label: Method C", "label: F A N C Y"))
    assert issue.field == "conditions[2].label" and "names the map 'fancy'" in issue.message


@pytest.mark.parametrize("label", ["Method \u0412", "\uff2d\uff45\uff54\uff48\uff4f\uff44 B"])
def test_labels_that_look_the_same_are_duplicates(label):
    # a Cyrillic Ve and full-width letters look like "Method B" (the label of noah)
    text = edit(BASE, "label: Method C", f'label: "{label}"')
    assert "is also the label of condition 'noah'" in issue_of(text, "conditions[2].label").message


def test_labels_do_not_name_a_custom_map_of_the_protocol():
    text = edit(edit(BASE, "maps/scl", "maps/fancy_v2.map"), "label: Method B", "label: Fancy v2")
    issue = issue_of(text)
    assert issue.field == "conditions[1].label" and "names the map 'fancy_v2'" in issue.message


@pytest.mark.parametrize("label", ["Method E", "Maestro", "Option 3", "Blue", "Caesar", "Method A, easy",
                                   "\u041c\u0435\u0442\u043e\u0434 \u0413"])
def test_neutral_labels_are_fine(label):
    # "Maestro" and "Caesar" hold the letters "ae" but not the word: names match whole words
    assert parse_protocol(edit(BASE, "label: Method C", f"label: {label}")).condition("scl").label == label


@pytest.mark.parametrize("where, key, allowed", [
    ("    label: Method B\n", "colour", "id, kind, map, speed_gain, label"),
    ("outcomes: [grab, pour, dispose]\n", "participants", "name, description, conditions, first"),
    ("    duration_s: 10\n", "reset", "kind, duration_s"),
])
def test_unknown_keys_are_errors_that_list_the_allowed_keys(where, key, allowed):
    indent = where[:len(where) - len(where.lstrip())]
    text = edit(BASE, where, f"{where}{indent}{key}: 1\n")
    issue = issue_of(text)
    assert issue.line == line_of(text, f"{key}: 1")
    assert issue.field.endswith(key) and "unknown key; allowed keys: " in issue.message
    assert allowed in issue.message


def test_conditions_are_required_and_not_empty():
    assert_issue(BASE.replace(BASE[BASE.index("conditions:"):BASE.index("first:")], ""),
                 "conditions", "required, but missing", 1)
    text = BASE.replace(BASE[BASE.index("conditions:"):BASE.index("first:")], "conditions: []\n")
    assert_issue(text, "conditions", "at least 1 item", line_of(text, "conditions: []"))


def test_a_condition_is_a_mapping():
    text = edit(BASE, "  - id: scl\n    kind: action_map\n    map: maps/scl\n    label: Method C\n",
                "  - scl\n")
    assert_issue(text, "conditions[2]", "expected a mapping of keys, got a string ('scl')",
                 line_of(text, "- scl"))


def test_first_names_a_condition():
    text = edit(BASE, "first: ms", "first: mode")
    assert_issue(text, "first", "'mode' is not a condition id; conditions: ms, noah, scl",
                 line_of(text, "first:"))
    assert_issue(text, "counterbalanced", "missing: ms", line_of(text, "counterbalanced:"))


def test_first_is_optional_then_all_are_counterbalanced():
    p = parse_protocol(edit(edit(BASE, "first: ms\n", ""), "[noah, scl]", "[ms, noah, scl]"))
    assert p.first is None and p.counterbalanced == ("ms", "noah", "scl")


@pytest.mark.parametrize("value, index, fragment", [
    ("[noah, scl, ms]", 2, "'ms' is fixed first, so it cannot also be counterbalanced"),
    ("[noah, scl, noah]", 2, "'noah' is listed twice"),
    ("[noah, scl, sccl]", 2, "'sccl' is not a condition id"),
])
def test_counterbalanced_entries(value, index, fragment):
    text = edit(BASE, "[noah, scl]", value)
    assert_issue(text, f"counterbalanced[{index}]", fragment, line_of(text, "counterbalanced:"))


def test_every_condition_is_first_or_counterbalanced():
    text = edit(BASE, "[noah, scl]", "[noah]")
    assert_issue(text, "counterbalanced", "missing: scl", line_of(text, "counterbalanced:"))


def test_counterbalancing_method():
    assert parse_protocol(BASE + "counterbalancing: random\n").counterbalancing == "random"
    text = BASE + "counterbalancing: latin\n"
    assert_issue(text, "counterbalancing", "'latin_square' or 'random'", line_of(text, "latin"))


@pytest.mark.parametrize("value, fragment", [
    ("-1", "greater than or equal to 0"), ("1.5", "valid integer"), ("abc", "valid integer"),
    ("true", "valid integer"),
])
def test_seed_is_a_whole_number(value, fragment):
    text = BASE + f"seed: {value}\n"
    assert_issue(text, "seed", fragment, line_of(text, "seed:"))


@pytest.mark.parametrize("value", [str(2 ** 63), str(2 ** 64), "1" + "0" * 400])
def test_seed_fits_the_database_s_64_bit_integer(value):
    text = BASE + f"seed: {value}\n"
    assert_issue(text, "seed", "a seed is at most 9223372036854775807", line_of(text, "seed:"))
    assert parse_protocol(BASE + f"seed: {2 ** 63 - 1}\n").seed == 2 ** 63 - 1


def test_trials_are_required_and_not_empty():
    text = BASE.replace(BASE[BASE.index("trials:"):BASE.index("questionnaires:")], "trials: []\n")
    assert_issue(text, "trials", "at least 1 item", line_of(text, "trials:"))


@pytest.mark.parametrize("old, new, field, fragment", [
    ("kind: test", "kind: practice", "trials[1].kind", "'training' or 'test'"),
    ("duration_s: 20", "duration_s: 0", "trials[1].duration_s", "greater than 0"),
    ("duration_s: 20", "duration_s: 4000", "trials[1].duration_s", "less than or equal to 3600"),
    ("duration_s: 20", "duration_s: '20'", "trials[1].duration_s", "valid number"),
])
def test_trial_kind_and_duration(old, new, field, fragment):
    text = edit(BASE, old, new)
    assert_issue(text, field, fragment, line_of(text, new))


def test_trial_duration_is_required():
    text = edit(BASE, "    duration_s: 20\n", "")
    assert_issue(text, "trials[1].duration_s", "required, but missing", line_of(text, "kind: test"))


@pytest.mark.parametrize("field, old, new, index, fragment", [
    ("questionnaires", "[nasa_tlx, likert]", "[nasa_tlx, sus]", 1, "'nasa_tlx' or 'likert'"),
    ("questionnaires", "[nasa_tlx, likert]", "[likert, likert]", 1, "'likert' is listed twice"),
    ("outcomes", "[grab, pour, dispose]", "[grab, wipe]", 1, "'grab', 'pour' or 'dispose'"),
    ("outcomes", "[grab, pour, dispose]", "[grab, pour, grab]", 2, "'grab' is listed twice"),
])
def test_questionnaires_and_outcomes(field, old, new, index, fragment):
    text = edit(BASE, old, new)
    assert_issue(text, f"{field}[{index}]", fragment, line_of(text, f"{field}:"))


def test_outcomes_are_not_empty_but_questionnaires_may_be():
    text = edit(BASE, "[grab, pour, dispose]", "[]")
    assert_issue(text, "outcomes", "at least 1 item", line_of(text, "outcomes:"))
    assert parse_protocol(edit(BASE, "[nasa_tlx, likert]", "[]")).questionnaires == ()


def test_several_problems_are_reported_each_on_its_line():
    text = edit(edit(BASE, "speed_gain: 1.5", "speed_gain: -1"), "duration_s: 10", "duration_s: -3")
    with pytest.raises(ProtocolFileError) as info:
        parse_protocol(text, "p.yaml")
    assert [(i.field, i.line) for i in info.value.issues] == [
        ("conditions[1].speed_gain", line_of(text, "speed_gain")),
        ("trials[0].duration_s", line_of(text, "duration_s: -3"))]
    assert str(info.value).count("\n") == 1


def test_models_are_frozen_and_forbid_unknown_fields():
    p = parse_protocol(BASE)
    with pytest.raises(ValidationError):
        p.seed = 3
    with pytest.raises(ValidationError):
        p.conditions[0].label = "Other"
    with pytest.raises(ValidationError, match="Extra inputs"):
        Condition(id="x", kind="mode_switching", label="X", colour="red")


def test_rules_hold_for_models_built_in_python_too():
    with pytest.raises(ValidationError, match="names the map 'noah'"):
        Protocol(conditions=[{"id": "noah", "kind": "action_map", "map": "maps/noah", "label": "NOAH"}],
                 counterbalanced=["noah"], trials=[{"kind": "test", "duration_s": 5}])


def test_unknown_condition_lookup_names_the_known_ones():
    with pytest.raises(ProtocolError, match="no condition 'ae'; conditions: ms, noah, scl"):
        parse_protocol(BASE).condition("ae")
