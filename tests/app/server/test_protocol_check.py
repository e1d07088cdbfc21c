"""``POST /api/admin/protocols/check``: a protocol's problems with their lines and fields, or
the preview of its plan, before a study is made of it (and nothing made by the check)."""

from __future__ import annotations

from importlib import resources

from tests.app.server.test_access import app_client, login  # noqa: F401 (fixture)

SHORT = resources.files("study_protocol").joinpath("protocols", "short.yaml").read_text()


def line_of(text: str, needle: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), start=1) if needle in line)


def check(client, **body):
    r = client.post("/api/admin/protocols/check", json=body)
    assert r.status_code == 200, r.text
    return r.json()


def test_a_good_protocol_gives_the_preview_of_its_plan(app_client):  # noqa: F811
    _, client = app_client
    login(client)
    result = check(client, protocol_yaml=SHORT)
    assert result["ok"] and result["errors"] == []
    plan = result["preview"]
    assert [(c["id"], c["kind"], c["label"], c["map"]) for c in plan["conditions"]] == [
        ("ms", "mode_switching", "Method A", None), ("noah", "action_map", "Method B", "maps/noah"),
        ("ae_loss", "action_map", "Method C", "maps/ae_loss"), ("scl", "action_map", "Method D", "maps/scl")]
    assert plan["first"] == "ms" and plan["counterbalanced"] == ["noah", "ae_loss", "scl"]
    assert plan["counterbalancing"] == "latin_square"
    assert plan["trials"] == [{"kind": "training", "duration_s": 4.0}, {"kind": "test", "duration_s": 6.0}]
    assert plan["questionnaires"] == ["nasa_tlx", "likert"]
    assert plan["clock"] == {"wait_for_page": True, "pause_when_page_away": True, "page_needs": ["view", "input"]}
    assert plan["steps"] == 18 and plan["trial_time_s"] == 40.0
    assert check(client, protocol="default")["preview"]["name"] == "default"
    assert len(client.get("/api/admin/studies").json()) == 1  # a check makes nothing


def test_errors_come_with_their_line_and_field(app_client):  # noqa: F811
    _, client = app_client
    login(client)
    text = SHORT.replace("kind: training", "kind: practice").replace("speed_gain: 1.0\n    label: Method C",
                                                                     "speed_gain: -2\n    label: Method C")
    result = check(client, protocol_yaml=text)
    assert not result["ok"] and result["preview"] is None
    found = {(e["line"], e["field"]) for e in result["errors"]}
    assert (line_of(text, "practice"), "trials[0].kind") in found
    assert (line_of(text, "speed_gain: -2"), "conditions[2].speed_gain") in found
    yaml_error = check(client, protocol_yaml=SHORT.replace("first: ms", "first: [ms"))["errors"]
    assert yaml_error[0]["line"] is not None and "not valid YAML" in yaml_error[0]["message"]


def test_every_map_that_fails_is_named_at_its_line(app_client):  # noqa: F811
    _, client = app_client
    login(client)
    text = SHORT.replace("map: maps/noah", "map: maps/no-such-map").replace("map: maps/scl", "map: ../../../etc")
    result = check(client, protocol_yaml=text)
    assert not result["ok"]
    by_field = {e["field"]: e for e in result["errors"]}
    assert set(by_field) == {"conditions[1].map", "conditions[3].map"}
    assert by_field["conditions[1].map"]["line"] == line_of(text, "maps/no-such-map")
    assert "noah" in by_field["conditions[1].map"]["message"]
    assert by_field["conditions[3].map"]["line"] == line_of(text, "../../../etc")
    assert "outside the server's map folder" in by_field["conditions[3].map"]["message"]


def test_the_step_limit_is_checked_and_the_request_needs_one_protocol(app_client):  # noqa: F811
    _, client = app_client
    login(client)
    trials = "trials:\n  - &t {kind: test, duration_s: 1}\n" + "  - *t\n" * 199
    text = SHORT[:SHORT.index("trials:")] + trials + "questionnaires: [nasa_tlx, likert]\n"
    [error] = check(client, protocol_yaml=text)["errors"]
    assert error["field"] == "trials" and "at most 300" in error["message"]
    assert error["line"] == line_of(text, "trials:")
    assert client.post("/api/admin/protocols/check", json={}).status_code == 422
    assert client.post("/api/admin/protocols/check", json={"protocol": "../x"}).status_code == 422
