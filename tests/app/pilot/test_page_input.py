"""The page's input frames and their clock."""

from __future__ import annotations

import json
import time

import pytest

from app.live.input import parse_message
from app.pilot.page_input import FrameClock, input_frame, ws_base


def test_an_input_frame_is_what_the_server_accepts():
    message = parse_message(input_frame(7, (0.5, -1.0), {"gripper": 2}, t_ms=12.5))
    assert message.seq == 7 and tuple(message.axes) == (0.5, -1.0)
    assert json.loads(input_frame(0))["buttons"] == {"gripper": 0, "reset": 0, "mode": 0}


def test_the_clock_keeps_its_rate_whatever_the_send_costs_and_skips_a_backlog():
    clock = FrameClock(100.0)
    for _ in range(30):
        time.sleep(0.004)  # the send's own time is absorbed, not added to the period
        time.sleep(clock.wait_s())
    assert clock.elapsed() == pytest.approx(0.30, abs=0.03)
    time.sleep(0.05)  # a stall of five periods: the next frames do not burst to catch up
    assert clock.wait_s() == 0.0
    assert clock.wait_s() == pytest.approx(0.01, abs=0.003)


def test_ws_base():
    assert ws_base("http://127.0.0.1:8000/") == "ws://127.0.0.1:8000"
    assert ws_base("https://lab.example/") == "wss://lab.example"
