"""Two connections on one link: the newest controls, the other is told and ignored; control
comes back when the newest closes. Seats alone, then with the channels they switch."""

from __future__ import annotations

import pytest

from app.live.channel import InputChannel, InputState
from app.live.control import ControlSeats, control_message
from tests.app.live.conftest import input_frame


class Clock:
    now = 100.0

    def __call__(self) -> float:
        return self.now


def test_the_newest_connection_takes_control_and_the_other_is_told():
    seats, heard = ControlSeats(), []
    first = seats.join(7, lambda active: heard.append(("first", active)))
    assert first.active and heard == []  # alone: nothing to tell
    second = seats.join(7, lambda active: heard.append(("second", active)))
    assert second.active and not first.active and heard == [("first", False)]
    other = seats.join(8, lambda active: heard.append(("other", active)))  # another participant: unaffected
    assert other.active and heard == [("first", False)]
    seats.leave(second)
    assert first.active and heard == [("first", False), ("first", True)]
    seats.leave(second)  # twice: no effect
    seats.leave(first)
    assert seats.count(7) == 0 and seats.count(8) == 1


def test_an_inactive_tab_closing_changes_nothing():
    seats, heard = ControlSeats(), []
    first = seats.join(1, lambda a: heard.append(("first", a)))
    second = seats.join(1, lambda a: heard.append(("second", a)))
    seats.leave(first)
    assert second.active and heard == [("first", False)]


def test_the_message_says_what_happened():
    off = control_message(False)
    assert off["type"] == "control" and off["active"] is False and "another tab" in off["message"]
    assert control_message(True)["active"] is True


@pytest.fixture
def tabs():
    state = InputState(clock=Clock())
    seats = ControlSeats()
    a, b = InputChannel(state), InputChannel(state)
    switch = lambda channel: (lambda active: (channel.activate if active else channel.deactivate)())  # noqa: E731
    seat_a = seats.join(1, switch(a))
    a.receive(input_frame(1, (0.5, 0.5)))
    seat_b = seats.join(1, switch(b))
    return state, seats, a, b, seat_a, seat_b


def test_the_inactive_tab_neither_moves_nor_stops_the_robot(tabs):
    state, _, a, b, _, _ = tabs
    assert state.take(100.0).stick == (0.0, 0.0)  # handed over: centred until the new tab sends
    b.receive(input_frame(1, (0.2, -0.3)))
    assert a.receive(input_frame(2, (1.0, 1.0), gripper=3)) == []  # ignored
    assert a.receive("not json") == []  # not even refused: the shared stick is not zeroed
    assert a.receive('{"type": "visibility", "hidden": true}') == []
    snap = state.take(100.0)
    assert snap.stick == (0.2, -0.3) and snap.presses["gripper"] == 0 and not snap.hidden and snap.errors == ()
    assert a.receive('{"type": "ping", "t": 5}') == [{"type": "pong", "t": 5.0}]  # it still sees its latency


def test_control_comes_back_without_replaying_the_presses_made_meanwhile(tabs):
    state, seats, a, b, _, seat_b = tabs
    b.receive(input_frame(1, (0.2, 0.0)))
    a.receive(input_frame(5, (0.0, 0.0), gripper=2))  # pressed while inactive: ignored
    b.close()
    seats.leave(seat_b)
    assert a.active
    a.receive(input_frame(6, (0.4, 0.1), gripper=2))  # the same counters: no new press
    snap = state.take(100.0)
    assert snap.stick == (0.4, 0.1) and snap.presses["gripper"] == 0
    a.receive(input_frame(7, (0.4, 0.1), gripper=3))
    assert state.take(100.0).presses["gripper"] == 1
