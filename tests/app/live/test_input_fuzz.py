"""Property tests of the participant WebSocket's parser and channel (hypothesis): whatever a
client sends, only :class:`InputError` comes out, accepted axes are finite and in [-1, 1],
and a refused frame never moves the stick (it centres it, nothing else)."""

from __future__ import annotations

import json
import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.live.channel import InputChannel, InputState
from app.live.errors import InputError
from app.live.input import MAX_COUNT, MAX_SEQ, InputMessage, PingMessage, VisibilityMessage, parse_message

FUZZ = settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# integers past a double's range (about 1.8e308): JSON holds them, float() of them overflows
past_float = (st.integers(min_value=2 ** 1024, max_value=10 ** 400)
              | st.integers(min_value=-10 ** 400, max_value=-2 ** 1024))
scalars = (st.none() | st.booleans() | st.integers(min_value=-2 ** 70, max_value=2 ** 70) | past_float
           | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=20))
json_values = st.recursive(scalars, lambda inner: st.lists(inner, max_size=4)
                           | st.dictionaries(st.text(max_size=10), inner, max_size=4), max_leaves=12)
numbers = (st.integers(min_value=-2 ** 60, max_value=2 ** 60) | past_float
           | st.floats(allow_nan=True, allow_infinity=True))
axes = st.lists(numbers | st.booleans() | st.text(max_size=3), min_size=0, max_size=3)
buttons = st.dictionaries(st.sampled_from(["gripper", "reset", "mode", "jump"]),
                          numbers | st.booleans() | st.none(), max_size=4)


@st.composite
def near_valid(draw) -> str | bytes:
    """An input, ping or visibility message with some fields replaced, dropped or added."""
    kind = draw(st.sampled_from(["input", "ping", "visibility"]))
    msg: dict = {"input": {"type": "input", "seq": 1, "t": 10.0, "axes": [0.1, -0.2],
                           "buttons": {"gripper": 0, "reset": 0, "mode": 0}},
                 "ping": {"type": "ping", "t": 10.0, "rtt_ms": 12.0},
                 "visibility": {"type": "visibility", "hidden": False}}[kind]
    for key in draw(st.lists(st.sampled_from(sorted(msg) + ["extra"]), max_size=3, unique=True)):
        action = draw(st.sampled_from(["replace", "drop"]))
        if action == "drop":
            msg.pop(key, None)
        elif key == "axes":
            msg[key] = draw(axes)
        elif key == "buttons":
            msg[key] = draw(buttons)
        elif key in ("seq", "t", "rtt_ms"):
            msg[key] = draw(numbers | json_values)
        else:
            msg[key] = draw(json_values)
    text = json.dumps(msg)  # NaN and Infinity become the bare literals JSON forbids
    return text + " " * draw(st.integers(0, 2)) if not draw(st.booleans()) else text.encode()


any_axes = st.lists(numbers, min_size=2, max_size=2).map(lambda a: json.dumps(
    {"type": "input", "seq": 3, "t": 1.0, "axes": a, "buttons": {"gripper": 0, "reset": 0, "mode": 0}}))
frames = (near_valid() | any_axes | json_values.map(json.dumps) | st.text(max_size=300) | st.binary(max_size=300)
          | st.integers(4000, 6000).map(lambda n: json.dumps({"type": "ping", "t": 1, "pad": "x" * n})))


def _check_message(message) -> None:
    if isinstance(message, InputMessage):
        assert len(message.axes) == 2 and all(isinstance(a, float) and math.isfinite(a) for a in message.axes)
        assert all(isinstance(a, float) and math.isfinite(a) and -1.0 <= a <= 1.0 for a in message.stick)
        assert isinstance(message.seq, int) and 0 <= message.seq <= MAX_SEQ
        for name in ("gripper", "reset", "mode"):
            value = getattr(message.buttons, name)
            assert isinstance(value, int) and not isinstance(value, bool) and 0 <= value <= MAX_COUNT
        assert math.isfinite(message.t)
    elif isinstance(message, PingMessage):
        assert math.isfinite(message.t) and (message.rtt_ms is None or math.isfinite(message.rtt_ms))
    else:
        assert isinstance(message, VisibilityMessage) and isinstance(message.hidden, bool)


@FUZZ
@given(frames)
def test_the_parser_raises_nothing_but_input_error_and_accepts_only_sane_values(raw):
    try:
        message = parse_message(raw)
    except InputError as error:
        assert error.code and error.message
        return
    _check_message(message)


@FUZZ
@given(frames)
def test_a_refused_frame_never_moves_the_stick(raw):
    state = InputState(clock=lambda: 50.0)
    channel = InputChannel(state)
    channel.receive(json.dumps({"type": "input", "seq": 0, "t": 1.0, "axes": [0.3, -0.2],
                                "buttons": {"gripper": 0, "reset": 0, "mode": 0}}))
    state.take(50.0)
    replies = channel.receive(raw)  # never raises
    json.dumps(replies)  # every reply can be sent as it is
    snap = state.take(50.0)
    assert all(math.isfinite(a) and -1.0 <= a <= 1.0 for a in snap.stick)
    try:
        message = parse_message(raw)
    except InputError:
        assert snap.stick == (0.0, 0.0) and not any(snap.presses.values())  # centred, nothing pressed
        assert replies and replies[0]["type"] == "error"
        return
    if isinstance(message, InputMessage) and message.seq > 0:
        assert snap.stick == message.stick
    elif isinstance(message, InputMessage):
        assert snap.stick == (0.3, -0.2)  # an old sequence number: ignored
    else:
        assert snap.stick == (0.3, -0.2)  # ping, visibility: the stick holds
