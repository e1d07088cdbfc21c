"""The replay hub: a replay whose page never takes its controls is closed, the oldest goes
when too many are open, and a closed replay's viser server no longer answers."""

from __future__ import annotations

import time

import httpx
import numpy as np
import pytest

from app.services.replays import ReplayHub
from app.sim.replay import ReplayTrack
from app.sim.world import World


@pytest.fixture(scope="module")
def track() -> ReplayTrack:
    world = World()
    n = 30
    cup_pos, cup_quat = world.body_pose("cup")
    return ReplayTrack(t=np.arange(n) / 60.0, stick=np.zeros((n, 2)), buttons=np.zeros(n, np.int64),
                       flags=np.zeros(n, np.int64), q=np.tile(world.joint_positions(), (n, 1)),
                       ee_pos=np.tile(world.ee_pose()[0], (n, 1)), cup_pos=np.tile(cup_pos, (n, 1)),
                       cup_quat=np.tile(cup_quat, (n, 1)))


def listening(port: int) -> bool:
    """The viser server on ``port`` answers HTTP (a bare TCP connection would make it log an error)."""
    try:
        httpx.get(f"http://127.0.0.1:{port}/", timeout=5.0)
    except httpx.TransportError:
        return False
    return True


def test_unattended_and_surplus_replays_are_closed(track):
    hub = ReplayHub(max_replays=2, connect_within_s=1.0)
    try:
        first = hub.open(1, track)
        port = hub.port_of_key(first.key)
        assert port is not None and listening(port)
        deadline = time.monotonic() + 10
        while hub.get(first.key) is not None:  # no page attached within 1 s: the watch closes it
            assert time.monotonic() < deadline, "the unattended replay was not closed"
            time.sleep(0.1)
        assert hub.port_of_key(first.key) is None and not listening(port)

        kept = []
        for k in (2, 3):  # each attached at once: opening the next can take over connect_within_s
            replay = hub.open(k, track)
            assert hub.attach(replay.key) is replay
            kept.append(replay)
        newest = hub.open(4, track)  # a third: the oldest of the two goes
        assert hub.open_keys == [kept[1].key, newest.key]
        hub.detach(kept[1].key)  # its page left
        assert hub.open_keys == [newest.key]
    finally:
        hub.close_all()
    assert hub.open_keys == []
