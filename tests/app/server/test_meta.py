"""GET /api/meta: the words the pages take from the server instead of copying them, the same
as the server's own, with no login; and no page script writes the subtasks out again."""

from __future__ import annotations

import json
from pathlib import Path

from app.live.input import parse_message
from study_protocol import SUBTASKS
from tests.app.server.test_access import app_client  # noqa: F401 (fixture)

STATIC_JS = Path(__file__).resolve().parents[3] / "frontend" / "static" / "js"


def test_the_meta_route_gives_the_server_s_words_without_a_login(app_client):  # noqa: F811
    _, client = app_client
    response = client.get("/api/meta")
    assert response.status_code == 200
    meta = response.json()
    assert [s["id"] for s in meta["subtasks"]] == ["grab", "pour", "dispose"] == list(SUBTASKS)
    assert all(s["text"] for s in meta["subtasks"])
    assert meta["max_recording_s"] == 600
    messages = meta["messages"]
    assert messages["client"] == ["input", "ping", "visibility", "page"]
    assert messages["server"] == ["pong", "error", "status", "control"]
    # the buttons and input kinds served are the ones the server's parser takes
    counters = dict.fromkeys(messages["buttons"], 1)
    frame = {"type": "input", "seq": 1, "t": 1.0, "axes": [0, 0], "buttons": counters}
    assert parse_message(json.dumps(frame)).buttons.model_dump() == counters
    for kind in messages["input_kinds"]:
        assert parse_message(json.dumps({"type": "page", "view": True, "input": kind})).input == kind


def test_no_page_script_lists_the_subtasks_itself():
    for path in STATIC_JS.rglob("*.js"):
        text = path.read_text(encoding="utf-8")
        assert '"grab", "pour", "dispose"' not in text and "Grab the cup" not in text, path.name
