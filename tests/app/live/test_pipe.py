"""The worker pipe's messages (app.live.pipe): what an input channel writes crosses as typed
updates that leave the worker's input state as a channel in one process would, and a
message with an unknown field or a non-finite number cannot be made."""

from __future__ import annotations

import json
import math
import pickle

import pytest
from pydantic import ValidationError

from app.live.channel import InputChannel, InputState
from app.live.pipe import INPUT_UPDATES, RemoteInputState, Request, SetInput


def frames() -> list[str | bytes]:
    press = {"gripper": 1, "reset": 0, "mode": 2}
    return [json.dumps({"type": "input", "seq": 1, "t": 1.0, "axes": [0.5, -2.0], "buttons": press}),
            json.dumps({"type": "ping", "t": 2.0, "rtt_ms": 18.5}),
            json.dumps({"type": "page", "view": True, "input": "gamepad", "render_fps": 30.0}),
            json.dumps({"type": "visibility", "hidden": True}),
            json.dumps({"type": "input", "seq": 2, "t": 3.0, "axes": [0.25, 0.75],
                        "buttons": {"gripper": 3, "reset": 1, "mode": 2}, "enable": True}),
            b"\xff not json"]


def drive(state) -> None:
    channel = InputChannel(state)
    for raw in frames():
        channel.receive(raw)


def test_a_remote_state_s_updates_leave_the_worker_s_state_as_a_direct_channel_would():
    direct, worker = InputState(clock=lambda: 5.0), InputState(clock=lambda: 5.0)
    sent: list = []
    remote = RemoteInputState(sent.append)
    remote.clock = lambda: 5.0
    drive(direct)
    drive(remote)
    assert sent and all(isinstance(m, INPUT_UPDATES) for m in sent)
    for message in pickle.loads(pickle.dumps(sent)):  # as the pipe carries them
        message.apply_to(worker)
    a, b = direct.take(6.0), worker.take(6.0)
    assert (a.stick, a.presses, a.hidden, a.rtt_ms, a.page, a.refused_total, a.enable) == \
           (b.stick, b.presses, b.hidden, b.rtt_ms, b.page, b.refused_total, b.enable)
    assert [(e.code, e.message) for e in a.errors] == [(e.code, e.message) for e in b.errors]
    assert b.stick == (0.0, 0.0) and b.presses == {"gripper": 3, "reset": 1, "mode": 2}  # refused last: centred
    assert b.page is not None and b.page.render_fps == 30.0 and b.errors[0].code == "bad_encoding"


def test_pipe_messages_refuse_unknown_fields_and_non_finite_numbers():
    with pytest.raises(ValidationError, match="finite"):
        SetInput(stick=(math.nan, 0.0), presses={}, at=1.0)
    with pytest.raises(ValidationError, match="Extra inputs"):
        SetInput(stick=(0.0, 0.0), presses={}, at=1.0, source=3)
    with pytest.raises(ValidationError, match="command"):
        Request(rid=1, command="explode")
