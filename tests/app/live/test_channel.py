"""One participant connection's input, without a world: what is stored for the loop, what
is refused, the press counters across messages, the flood limit, and closing."""

from __future__ import annotations

import json
import math

import pytest

from app.live.channel import InputChannel, InputState
from app.live.errors import SessionClosedError
from tests.app.live.conftest import input_frame


class Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture
def clock() -> Clock:
    return Clock()


@pytest.fixture
def state(clock) -> InputState:
    return InputState(clock=clock)


def test_input_is_stored_with_its_arrival_time_and_presses_are_counted(state, clock):
    channel = InputChannel(state)
    assert channel.receive(input_frame(1, (0.5, -0.2), gripper=1)) == []
    clock.now += 0.1
    snap = state.take(clock.now)
    assert snap.stick == (0.5, -0.2) and snap.age_s == pytest.approx(0.1)
    assert snap.presses == {"gripper": 1, "reset": 0, "mode": 0}
    assert state.take(clock.now).presses["gripper"] == 0  # drained
    channel.receive(input_frame(2, (0.5, -0.2), gripper=1))  # same counter: no new press
    channel.receive(input_frame(3, (0.5, -0.2), gripper=3, reset=1))  # two presses since
    assert state.take(clock.now).presses == {"gripper": 2, "reset": 1, "mode": 0}


def test_the_enabling_button_is_held_with_the_stick_and_let_go_with_it(state, clock):
    channel = InputChannel(state)
    channel.receive(input_frame(1, (0.5, 0.0)))
    assert state.take(clock.now).enable is False  # a page without the button: not held
    channel.receive(input_frame(2, (0.5, 0.0), enable=True))
    assert state.take(clock.now).enable is True
    assert state.take(clock.now).enable is True  # held, not a press: it stays until let go
    channel.receive(input_frame(3, (0.5, 0.0)).replace('"t": 1000.0', '"t": -1'))  # refused
    assert state.take(clock.now).enable is False
    channel.receive(input_frame(4, (0.5, 0.0), enable=True))
    channel.close()
    assert state.take(clock.now).enable is False
    replies = InputChannel(InputState(clock=clock)).receive(input_frame(1, enable=1))
    assert replies == [{"type": "error", "code": "bad_field", "message": "enable must be true or false"}]


def test_nothing_received_is_infinitely_old(state, clock):
    assert state.take(clock.now).age_s == math.inf


def test_an_invalid_message_is_not_applied_and_centres_the_stick(state, clock):
    channel = InputChannel(state)
    channel.receive(input_frame(1, (0.8, 0.8)))
    replies = channel.receive(input_frame(2, (0.8, 0.8)).replace("0.8]", "NaN]"))
    assert replies == [{"type": "error", "code": "bad_json", "message": "NaN is not allowed: numbers must be finite"}]
    snap = state.take(clock.now)
    assert snap.stick == (0.0, 0.0) and [e.code for e in snap.errors] == ["bad_json"]
    assert snap.refused_total == 1


def test_a_counter_that_goes_down_is_refused_and_presses_nothing(state, clock):
    channel = InputChannel(state)
    channel.receive(input_frame(1, gripper=2))
    state.take(clock.now)
    (reply,) = channel.receive(input_frame(2, (0.5, 0.5), gripper=1))
    assert reply["code"] == "bad_counter"
    snap = state.take(clock.now)
    assert snap.presses["gripper"] == 0 and snap.stick == (0.0, 0.0)


def test_older_sequence_numbers_are_ignored(state, clock):
    channel = InputChannel(state)
    channel.receive(input_frame(5, (0.3, 0.0)))
    channel.receive(input_frame(4, (-0.9, 0.0), gripper=1))
    snap = state.take(clock.now)
    assert snap.stick == (0.3, 0.0) and snap.presses["gripper"] == 0


def test_each_connection_counts_its_own_presses(state, clock):
    first = InputChannel(state)
    first.receive(input_frame(1, gripper=2))
    first.close()
    second = InputChannel(state)  # a reconnect: its counters start again at 0
    second.receive(input_frame(1, gripper=1))
    assert state.take(clock.now).presses["gripper"] == 3


def test_ping_answers_with_a_pong_and_keeps_the_reported_round_trip(state, clock):
    channel = InputChannel(state)
    assert channel.receive(json.dumps({"type": "ping", "t": 77.5, "rtt_ms": 21.0})) == [{"type": "pong", "t": 77.5}]
    assert state.take(clock.now).rtt_ms == 21.0


def test_a_hidden_page_is_recorded(state, clock):
    channel = InputChannel(state)
    channel.receive('{"type": "visibility", "hidden": true}')
    assert state.take(clock.now).hidden
    channel.receive('{"type": "visibility", "hidden": false}')
    assert not state.take(clock.now).hidden


def test_a_flood_is_dropped_with_one_warning(state, clock):
    channel = InputChannel(state, max_messages_per_s=240)
    replies = [r for i in range(400) for r in channel.receive(input_frame(i + 1, (0.1, 0.0)))]
    assert replies == [{"type": "error", "code": "rate_limited", "message":
                        "more than 240 messages per second: excess messages are dropped until the rate falls"}]
    snap = state.take(clock.now)
    assert snap.dropped_total == 160 and snap.refused_total == 0
    clock.now += 1.0
    assert channel.receive(input_frame(1000, (0.7, 0.0))) == []  # accepted again once the rate falls
    assert state.take(clock.now).stick == (0.7, 0.0)


def test_closing_centres_the_stick_and_refuses_more_input(state, clock):
    channel = InputChannel(state)
    channel.receive(input_frame(1, (0.9, 0.0)))
    channel.close()
    snap = state.take(clock.now)
    assert snap.stick == (0.0, 0.0) and snap.age_s == math.inf
    with pytest.raises(SessionClosedError, match="this input connection was closed"):
        channel.receive(input_frame(2, (0.9, 0.0)))
    state.closed = True
    with pytest.raises(SessionClosedError, match="this live session has ended"):
        InputChannel(state).receive(input_frame(1))
