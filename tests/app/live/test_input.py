"""Validation of the participant's messages: one case per kind of malformed traffic, with
the error a client gets back; and the press counters and the flood limit."""

from __future__ import annotations

import json

import pytest

from app.live.errors import InputError
from app.live.input import (
    MAX_FRAME_BYTES,
    NO_PRESSES,
    ButtonCounts,
    InputMessage,
    PingMessage,
    RateLimiter,
    VisibilityMessage,
    parse_message,
    pong,
    press_delta,
)


def frame(**fields) -> str:
    base = {"type": "input", "seq": 1, "t": 12.5, "axes": [0.25, -0.5],
            "buttons": {"gripper": 0, "reset": 0, "mode": 0}}
    base.update(fields)
    return json.dumps({k: v for k, v in base.items() if v is not ...})


def refused(raw) -> InputError:
    with pytest.raises(InputError) as info:
        parse_message(raw)
    message = info.value.to_message()
    assert message == {"type": "error", "code": info.value.code, "message": info.value.message}
    return info.value


def test_a_valid_input_message():
    m = parse_message(frame(buttons={"gripper": 2, "reset": 0, "mode": 1}))
    assert m == InputMessage(seq=1, t=12.5, axes=(0.25, -0.5), buttons=ButtonCounts(gripper=2, reset=0, mode=1))
    assert not m.clamped
    assert parse_message(frame().encode()) == parse_message(frame())  # UTF-8 binary frames too


def test_ping_and_visibility():
    ping = parse_message('{"type": "ping", "t": 5, "rtt_ms": 18.5}')
    assert ping == PingMessage(t=5.0, rtt_ms=18.5) and pong(ping) == {"type": "pong", "t": 5.0}
    assert parse_message('{"type": "ping", "t": 5}') == PingMessage(t=5.0)
    assert parse_message('{"type": "visibility", "hidden": true}') == VisibilityMessage(hidden=True)
    assert refused('{"type": "visibility", "hidden": 1}').message == "hidden must be true or false"
    assert refused('{"type": "ping", "t": 5, "rtt_ms": -1}').message == "rtt_ms must be a finite number in [0, 60000]"


@pytest.mark.parametrize("raw, code, text", [
    ("hello", "bad_json", "not valid JSON: Expecting value at character 0"),
    ('{"type": "input", "seq": 1', "bad_json", "not valid JSON: Expecting ',' delimiter at character 26"),
    ("[" * 3000, "bad_json", "not valid JSON: nested too deeply"),
    (b"\xff\xfe{}", "bad_encoding", "binary message is not UTF-8 text (byte 0)"),
    ("[1, 2]", "not_object", "message must be a JSON object, got list"),
])
def test_not_json(raw, code, text):
    error = refused(raw)
    assert (error.code, error.message) == (code, text)


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity"])
def test_nan_and_infinity_literals_are_refused(literal):
    # Python's json reads these non-standard literals as floats unless told not to
    error = refused(frame().replace("0.25", literal))
    assert (error.code, error.message) == ("bad_json", f"{literal} is not allowed: numbers must be finite")


def test_a_number_too_large_for_a_float_is_not_finite():
    error = refused(frame().replace("-0.5", "1e999"))  # JSON allows it; Python reads it as inf
    assert (error.code, error.message) == ("bad_field", "axes[1] must be a finite number in [-1, 1]")


@pytest.mark.parametrize("where", ["axes[0]", "t", "seq", "buttons.reset", "rtt_ms", "render_fps"])
def test_an_integer_past_a_double_s_range_is_refused_with_an_error_reply(where):
    huge = "1" + "0" * 400  # JSON allows it; float() of it overflows
    raw = {"axes[0]": frame().replace("0.25", huge), "t": frame().replace("12.5", huge),
           "seq": frame().replace('"seq": 1', f'"seq": {huge}'),
           "buttons.reset": frame().replace('"reset": 0', f'"reset": -{huge}'),
           "rtt_ms": f'{{"type": "ping", "t": 5, "rtt_ms": {huge}}}',
           "render_fps": f'{{"type": "page", "view": true, "input": "gamepad", "render_fps": {huge}}}'}[where]
    error = refused(raw)
    assert error.code == "bad_json"
    assert error.message.startswith("the integer 100000000000... (401 digits) is too large") or \
        error.message.startswith("the integer -100000000000... (401 digits) is too large"), error.message
    assert len(json.dumps(error.to_message())) < 200
    assert parse_message(frame(seq=2 ** 53)).seq == 2 ** 53  # large, in range: still fine


@pytest.mark.parametrize("fields, text", [
    ({"seq": 10 ** 30}, "seq must be an integer in [0, 9007199254740992]"),
    ({"seq": 1e30}, "seq must be an integer in [0, 9007199254740992]"),
    ({"t": 1e20}, "t must be a finite number in [0, 1e+15]"),
    ({"buttons": {"gripper": 2 ** 40, "reset": 0, "mode": 0}},
     "buttons.gripper must be an integer in [0, 2147483647]"),
])
def test_huge_numbers(fields, text):
    error = refused(frame(**fields))
    assert (error.code, error.message) == ("bad_field", text)


@pytest.mark.parametrize("fields, text", [
    ({"axes": "0.5, 0.5"}, "axes must be a list of 2 numbers"),
    ({"axes": [0.5]}, "axes must be a list of 2 numbers"),
    ({"axes": [0.5, "0.5"]}, "axes[1] must be a finite number in [-1, 1]"),
    ({"axes": [None, 0.5]}, "axes[0] must be a finite number in [-1, 1]"),
    ({"seq": "7"}, "seq must be an integer in [0, 9007199254740992]"),
    ({"seq": 1.5}, "seq must be an integer in [0, 9007199254740992]"),
    ({"seq": -1}, "seq must be an integer in [0, 9007199254740992]"),
    ({"t": "now"}, "t must be a finite number in [0, 1e+15]"),
    ({"buttons": [0, 0, 0]}, 'buttons must be an object of press counters {"gripper": int, "reset": int, "mode": int}'),
    ({"buttons": {"gripper": 1.0, "reset": 0, "mode": 0}}, "buttons.gripper must be an integer in [0, 2147483647]"),
])
def test_wrong_types(fields, text):
    error = refused(frame(**fields))
    assert (error.code, error.message) == ("bad_field", text)


@pytest.mark.parametrize("fields, text", [
    ({"axes": [True, 0.0]}, "axes[0] must be a finite number in [-1, 1]"),
    ({"seq": True}, "seq must be an integer in [0, 9007199254740992]"),
    ({"t": False}, "t must be a finite number in [0, 1e+15]"),
    ({"buttons": {"gripper": True, "reset": 0, "mode": 0}}, "buttons.gripper must be an integer in [0, 2147483647]"),
])
def test_bools_are_not_numbers(fields, text):
    error = refused(frame(**fields))
    assert (error.code, error.message) == ("bad_field", text)


@pytest.mark.parametrize("fields, code, text", [
    ({"seq": ...}, "missing_field", "input message: seq is missing"),
    ({"axes": ...}, "missing_field", "input message: axes is missing"),
    ({"buttons": {"gripper": 0, "reset": 0}}, "missing_field", "buttons.mode is missing"),
    ({"extra": 1}, "unknown_field", "input message: unknown field 'extra'"),
    ({"buttons": {"gripper": 0, "reset": 0, "mode": 0, "fire": 1}}, "unknown_field",
     "buttons.fire is not a button; buttons are gripper, reset, mode"),
])
def test_missing_and_unknown_fields(fields, code, text):
    error = refused(frame(**fields))
    assert (error.code, error.message) == (code, text)


@pytest.mark.parametrize("raw, text", [
    ('{"type": "jump"}', "type must be one of input, ping, visibility, page; got 'jump'"),
    ('{"seq": 1}', "type must be one of input, ping, visibility, page; got missing"),
    ('{"type": 3}', "type must be one of input, ping, visibility, page; got 3"),
])
def test_unknown_types(raw, text):
    error = refused(raw)
    assert (error.code, error.message) == ("bad_type", text)


def test_oversized_frames_are_refused_unread():
    big = frame(pad="x" * MAX_FRAME_BYTES)
    error = refused(big)
    assert (error.code, error.message) == ("too_large", "message too large: more than 4096 bytes")
    assert refused(big.encode()).code == "too_large"
    wide = '{"type": "ping", "t": 1, "rtt_ms": 1, "x": "' + "\u00e9" * 2100 + '"}'  # < 4096 chars, > 4096 bytes
    assert len(wide) < MAX_FRAME_BYTES and refused(wide).code == "too_large"


def test_finite_axes_outside_the_range_are_clamped():
    m = parse_message(frame(axes=[2.5, -1e300]))
    assert m.stick == (1.0, -1.0) and m.clamped and m.axes == (2.5, -1e300)
    assert not parse_message(frame(axes=[1, -1])).clamped


def test_press_counters_give_presses_and_may_not_go_down():
    delta = press_delta(ButtonCounts(gripper=1, reset=0, mode=2), ButtonCounts(gripper=2, reset=0, mode=2))
    assert delta == {"gripper": 1, "reset": 0, "mode": 0}
    assert press_delta(NO_PRESSES, ButtonCounts(gripper=100, reset=0, mode=0), cap=4)["gripper"] == 4
    with pytest.raises(InputError) as info:
        press_delta(ButtonCounts(gripper=3, reset=0, mode=0), ButtonCounts(gripper=1, reset=0, mode=0))
    assert info.value.code == "bad_counter"
    assert info.value.message == ("buttons.gripper went down from 3 to 1: press counters only increase "
                                  "within a connection")


def test_a_flood_is_cut_to_the_rate_with_one_warning():
    limiter = RateLimiter(rate=240)
    verdicts = [limiter.admit(10.0) for _ in range(300)]  # 300 at once
    assert verdicts.count("ok") == 240 and verdicts.count("warn") == 1 and verdicts.count("drop") == 59
    steady = [limiter.admit(10.0 + (i + 1) / 200) for i in range(400)]  # then 200/s: under the rate
    assert steady.count("ok") >= 399
    again = [limiter.admit(12.5) for _ in range(300)]  # a second flood warns once more
    assert again.count("warn") == 1 and limiter.dropped == 59 + again.count("drop") + 1 + steady.count("drop") + 1
