"""Reading protocol files: bundled names, paths, and errors of the file itself (YAML, I/O)."""

from __future__ import annotations

import time
from importlib import resources

import pytest

from study_protocol import (
    Protocol,
    ProtocolError,
    ProtocolFileError,
    bundled_protocols,
    load_protocol,
    parse_protocol,
    protocol_from_dict,
    step_count,
)

from .helpers import BASE, edit, line_of


def only_issue(text: str, source: str = "protocol.yaml"):
    with pytest.raises(ProtocolFileError) as info:
        parse_protocol(text, source)
    assert len(info.value.issues) == 1, str(info.value)
    return info.value.issues[0]


def test_bundled_protocols_are_listed_and_load_by_name():
    assert {"default", "short"} <= set(bundled_protocols())
    for name in bundled_protocols():
        assert isinstance(load_protocol(name), Protocol)
        assert load_protocol(name).name == name


def test_bundled_name_and_its_file_give_the_same_protocol():
    with resources.as_file(resources.files("study_protocol") / "protocols" / "short.yaml") as path:
        assert load_protocol(path) == load_protocol(str(path)) == load_protocol("short")


def test_load_a_file_by_path_and_name_it_in_errors(tmp_path):
    good = tmp_path / "study.yaml"
    good.write_text(BASE, encoding="utf-8")
    assert load_protocol(good).name == "test"
    bad = tmp_path / "bad.yaml"
    text = edit(BASE, "duration_s: 20", "duration_s: -1")
    bad.write_text(text, encoding="utf-8")
    with pytest.raises(ProtocolFileError) as info:
        load_protocol(bad)
    line = line_of(text, "duration_s: -1")
    assert str(info.value) == f"{bad} line {line}, trials[1].duration_s: Input should be greater than 0"


def test_a_missing_file_lists_the_bundled_protocols(tmp_path):
    with pytest.raises(ProtocolFileError,
                       match=r"nope\.yaml: no such protocol file; bundled protocols: default, short"):
        load_protocol(tmp_path / "nope.yaml")
    with pytest.raises(ProtocolFileError, match="no such protocol file"):
        load_protocol("defualt")


def test_a_folder_or_binary_file_is_refused(tmp_path):
    with pytest.raises(ProtocolFileError, match="is a folder"):
        load_protocol(tmp_path)
    binary = tmp_path / "p.yaml"
    binary.write_bytes(b"\xff\xfe\x00name")
    with pytest.raises(ProtocolFileError, match="is not UTF-8 text"):
        load_protocol(binary)


@pytest.mark.parametrize("text", ["", "# only a comment\n", "---\n"])
def test_an_empty_file(text):
    issue = only_issue(text)
    assert issue.line == 1 and "the file is empty" in issue.message
    assert str(issue).startswith("protocol.yaml line 1: ")


@pytest.mark.parametrize("text, got", [
    ("- a\n- b\n", "a list"), ("just words\n", "a string"), ("3\n", "a number")])
def test_the_top_level_is_a_mapping(text, got):
    issue = only_issue(text)
    assert issue.line == 1
    assert f"expected a mapping of protocol keys (conditions, trials, ...), got {got}" in issue.message


def test_a_yaml_syntax_error_gives_its_line():
    text = edit(BASE, "    label: Method B\n", "    label: Method B\n   bad: indent\n")
    issue = only_issue(text)
    assert issue.message.startswith("not valid YAML: ")
    assert issue.line == line_of(text, "bad: indent")


def test_an_unclosed_list_is_a_yaml_error():
    issue = only_issue(edit(BASE, "[noah, scl]", "[noah, scl"))
    assert "not valid YAML" in issue.message and issue.line is not None


def test_a_repeated_key_is_an_error_not_silently_the_last():
    text = edit(BASE, "    speed_gain: 1.5\n", "    speed_gain: 1.5\n    speed_gain: 2.5\n")
    issue = only_issue(text)
    assert issue.line == line_of(text, "speed_gain: 2.5")
    assert "key 'speed_gain' appears twice in the same mapping" in issue.message


def test_several_documents_are_an_error():
    assert "not valid YAML" in only_issue(BASE + "---\nname: other\n").message


def test_anchors_and_merge_keys_work_and_errors_point_where_the_value_is_written():
    text = edit(BASE, "trials:\n  - kind: training\n    duration_s: 10\n  - kind: test\n    duration_s: 20\n",
                "trials:\n  - &t {kind: training, duration_s: 10}\n  - {<<: *t, kind: test}\n")
    p = parse_protocol(text)
    assert [(t.kind, t.duration_s) for t in p.trials] == [("training", 10), ("test", 10)]
    bad = edit(text, "duration_s: 10}", "duration_s: 0}")
    with pytest.raises(ProtocolFileError) as info:
        parse_protocol(bad)
    assert {i.field for i in info.value.issues} == {"trials[0].duration_s", "trials[1].duration_s"}
    assert {i.line for i in info.value.issues} == {line_of(bad, "duration_s: 0")}


def test_bad_items_are_not_also_reported_as_a_too_short_list():
    text = edit(BASE, "  - kind: test\n    duration_s: 20\n", "")
    issue = only_issue(edit(text, "duration_s: 10", "duration_s: -1"))
    assert issue.field == "trials[0].duration_s"


def test_a_protocol_round_trips_through_a_json_dict():
    p = load_protocol("default")
    assert protocol_from_dict(p.model_dump(mode="json")) == p


def test_errors_of_a_dict_name_the_field_without_a_line():
    data = load_protocol("short").model_dump(mode="json")
    data["conditions"][1]["speed_gain"] = 0
    with pytest.raises(ProtocolError) as info:
        protocol_from_dict(data, "stored protocol")
    assert str(info.value) == "stored protocol, conditions[1].speed_gain: Input should be greater than 0"


def test_every_file_error_is_a_protocol_error_and_a_value_error():
    assert issubclass(ProtocolFileError, ProtocolError) and issubclass(ProtocolError, ValueError)


# The deepest a file under the size limit can nest. PyYAML's scanner looks up to 1024
# characters ahead for a simple key, so the refusal costs about 0.2 s whatever the depth;
# the bound leaves room for a loaded CI machine (0.53 s was seen there).
@pytest.mark.parametrize("nested", ["[" * 90_000 + "]" * 90_000, "{a: " * 39_000 + "}" * 39_000,
                                    "\n" + "".join("  " * i + "- x:\n" for i in range(1, 40))])
def test_deep_nesting_is_refused_at_once_with_its_line(nested):
    text = BASE + "description: " + nested + "\n"
    started = time.perf_counter()
    issue = only_issue(text)
    assert time.perf_counter() - started < 2.0
    assert "nested more than 12 levels deep" in issue.message
    assert issue.line is not None and issue.line >= line_of(text, "description:")


def test_a_file_too_long_is_refused_before_it_is_parsed():
    issue = only_issue(BASE + "# " + "x" * 200_000 + "\n")
    assert "a protocol has at most 200,000" in issue.message


def test_a_cap_on_the_steps_of_a_session_names_the_trials_line():
    many = edit(BASE, "trials:\n", "trials:\n" + "  - {kind: test, duration_s: 1}\n" * 100)
    assert step_count(parse_protocol(many)) == 2 + 3 * (102 + 2)
    with pytest.raises(ProtocolFileError) as info:
        parse_protocol(many, "protocol.yaml", max_steps=300)
    issue, = info.value.issues
    assert (issue.field, issue.line) == ("trials", line_of(many, "trials:"))
    assert "has 314 steps (3 conditions x (102 trials + 2 questionnaires)" in issue.message
    assert "at most 300" in issue.message
    assert parse_protocol(BASE, max_steps=14).name == "test"  # 2 + 3 x (2 + 2): at the cap
