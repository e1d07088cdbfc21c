"""The pose stream's fast path (the handle state written and the messages queued directly)
against viser's own setters: the same poses reach a client, the same handle state is kept."""

from __future__ import annotations

import asyncio

import numpy as np
import pytest
import viser
import websockets

from app.sim.controllers import ModeSwitching
from app.sim.viewer.stream import POSITION_TOL, QUAT_TOL, PoseWriter, SceneStream
from app.sim.viewer.wire import SUBPROTOCOL, PoseTable, decode_frame
from app.sim.world import World


@pytest.fixture(scope="module")
def world() -> World:
    return World()


def _moved(world, ticks: int = 20) -> None:
    controller = ModeSwitching()
    for k in range(ticks):
        world.step(controller.joint_velocity(world, np.array([0.9, 0.4 * np.cos(k / 5)])))


async def _replay(port: int) -> PoseTable:
    """What a newly connected client is sent before ``ReplayDoneMessage``."""
    table = PoseTable()
    async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=[websockets.Subprotocol(SUBPROTOCOL)],
                                  max_size=None, compression=None) as ws:
        while True:
            frame = await asyncio.wait_for(ws.recv(), 10)
            assert isinstance(frame, bytes)  # viser sends binary frames
            messages = decode_frame(frame)
            table.add(messages, 0.0)
            if any(m.get("type") == "ReplayDoneMessage" for m in messages):
                return table


@pytest.mark.parametrize("fast", [True, False])
def test_both_paths_leave_the_same_scene_for_a_new_client(world, fast):
    world.reset_scene()
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        stream = SceneStream(server, world)
        assert stream.writer.fast, "the installed viser lacks what the fast path needs: push costs 3x more"
        stream.writer.fast = fast
        _moved(world)
        assert stream.push() > 0
        table = asyncio.run(_replay(server.get_port()))
    finally:
        server.stop()
    for name in ("hand", "link7", "left_finger"):
        body = world.model.body(name).id
        pos, wxyz = table.pose(f"/world/{name}")  # composed through the arm's links
        np.testing.assert_allclose(pos, world.data.xpos[body], atol=POSITION_TOL)
        np.testing.assert_allclose(wxyz, world.data.xquat[body], atol=QUAT_TOL)
        handle, node = stream.handles[body], table.resolve(f"/world/{name}")
        assert node is not None and node.count("/") > 2  # nested under the links
        np.testing.assert_allclose(handle.position, table.positions[node], atol=1e-9)  # the handle's state too
        if node in table.orientations:
            np.testing.assert_allclose(handle.wxyz, table.orientations[node], atol=1e-9)


def test_a_handle_without_the_expected_state_falls_back_to_the_setters():
    class Plain:
        position = np.zeros(3)
        wxyz = np.array([1.0, 0, 0, 0])

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        writer = PoseWriter(server)
        assert writer.fast
        writer.check(Plain())
        assert not writer.fast
        plain = Plain()
        writer.position(plain, np.array([1.0, 2.0, 3.0]))
        np.testing.assert_allclose(plain.position, [1.0, 2.0, 3.0])
    finally:
        server.stop()
