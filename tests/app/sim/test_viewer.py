"""The viser view: mesh conversion (no server), the pose stream on a real server watched by a
real websocket client, the page controls' queue, and ``teleop-study sim view``."""

from __future__ import annotations

import asyncio
import re
import subprocess
import sys
import threading
import time

import mujoco
import numpy as np
import pytest
import viser
from websockets.sync import client as ws_sync

from app.sim.controllers import ActionMapControl, ModeSwitching
from app.sim.viewer import meshes as M
from app.sim.viewer.loop import open_viewer
from app.sim.viewer.stream import POSITION_TOL, SceneStream
from app.sim.viewer.wire import POSE_MESSAGES, SUBPROTOCOL, FrameLog, PoseTable, decode_frame, watch
from app.sim.world import World
from tests.conftest import REPO

SMALL = """
<mujoco>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="1 1 1" rgb2="0 0 0" width="8" height="8"/>
    <material name="floor" texture="grid" rgba="1 0.5 1 1"/>
    <material name="blue" rgba="0 0 1 1"/>
  </asset>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 0.1" material="floor"/>
    <body name="base" pos="0.1 0 0"><geom type="box" size="0.1 0.1 0.1" rgba="0 1 0 1"/></body>
    <body name="arm" pos="0.3 0.2 0.5" euler="10 20 30">
      <freejoint/>
      <geom name="a_box" type="box" size="0.1 0.2 0.3" pos="0.05 0 0" euler="0 0 30" rgba="1 0 0 1"/>
      <geom name="a_sphere" type="sphere" size="0.05" pos="0 0 0.2" rgba="1 0 0 1"/>
      <geom name="a_capsule" type="capsule" size="0.02 0.1" material="blue" rgba="0.5 0.5 0.5 1"/>
      <geom name="a_collision" type="box" size="0.5 0.5 0.5" group="3"/>
      <geom name="a_hidden" type="box" size="0.5 0.5 0.5" rgba="1 1 1 0"/>
      <site name="tip" size="0.01"/>
    </body>
    <body name="ball" pos="0 0 1"><freejoint/><geom type="sphere" size="0.01" rgba="1 1 0 1"/></body>
  </worldbody>
</mujoco>
"""
# Every id and paper name of the action maps: none may reach the page (single-blind).
BLIND_WORDS = {"scl", "ae", "ae_loss", "noah", "noah_loss", "aeloss", "noahloss", "hypernetwork", "autoencoder"}


def _volume(v: np.ndarray, f: np.ndarray) -> float:
    """Signed volume of a closed triangle mesh: positive when the faces wind outward."""
    a, b, c = (np.asarray(v, dtype=np.float64)[f[:, i]] for i in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6)


def test_primitives_are_closed_outward_meshes_of_the_right_size():
    v, f = M.box(np.array([0.1, 0.2, 0.3]))
    assert v.shape == (24, 3) and f.shape == (12, 3)  # 4 vertices per side: sharp edges
    assert _volume(v, f) == pytest.approx(8 * 0.1 * 0.2 * 0.3)
    assert _volume(*M.capsule(0.1, 0.0)) == pytest.approx(4 / 3 * np.pi * 0.1 ** 3, rel=0.03)
    assert _volume(*M.capsule(0.1, 0.2)) == pytest.approx(4 / 3 * np.pi * 0.1 ** 3 + np.pi * 0.1 ** 2 * 0.4,
                                                          rel=0.03)
    assert _volume(*M.cylinder(0.1, 0.2)) == pytest.approx(np.pi * 0.1 ** 2 * 0.4, rel=0.03)
    v, f = M.capsule(0.1, 0.0)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 0.1)  # every vertex on the sphere


@pytest.fixture(scope="module")
def small():
    model = mujoco.MjModel.from_xml_string(SMALL)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def test_body_meshes_merge_visual_geoms_per_colour_in_the_body_frame(small):
    model, data = small
    bodies = {b.name: b for b in M.body_meshes(model)}
    assert set(bodies) == {"world", "base", "arm", "ball"}
    arm = bodies["arm"]
    # red box + red sphere merged; the capsule's material wins over its default rgba;
    # the group-3 collision box and the transparent box are left out
    assert [p.rgba for p in arm.parts] == [(1.0, 0.0, 0.0, 1.0), (0.0, 0.0, 1.0, 1.0)]
    box_v, _ = M.box(model.geom_size[model.geom("a_box").id])
    sphere_v, _ = M.capsule(0.05, 0.0)
    assert len(arm.parts[0].vertices) == len(box_v) + len(sphere_v)
    assert arm.vertex_count == len(box_v) + len(sphere_v) + len(M.capsule(0.02, 0.1)[0])
    # placing the body-frame vertices with the body pose gives the geoms where MuJoCo has them
    b = model.body("arm").id
    placed = M.transform(arm.parts[0].vertices, data.xpos[b], data.xquat[b])
    expected = []
    for name, local in (("a_box", box_v), ("a_sphere", sphere_v)):
        g = model.geom(name).id
        expected.append(local @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g])
    np.testing.assert_allclose(placed, np.concatenate(expected), atol=1e-6)
    assert arm.parts[0].faces.max() == len(arm.parts[0].vertices) - 1


def test_textured_floor_becomes_a_finite_slab_just_below_the_plane(small):
    model, _ = small
    world = next(b for b in M.body_meshes(model) if b.name == "world")
    (floor,) = world.parts
    assert floor.rgba == pytest.approx((0.5, 0.25, 0.5, 1.0), abs=0.01)  # material x mean of the checker
    lo, hi = floor.vertices.min(axis=0), floor.vertices.max(axis=0)
    np.testing.assert_allclose(lo[:2], -M.PLANE_HALF)
    np.testing.assert_allclose(hi[:2], M.PLANE_HALF)
    assert hi[2] == pytest.approx(-M.PLANE_DROP) and lo[2] < hi[2]


def test_static_and_symmetric_bodies(small):
    model, _ = small
    bodies = {b.name: b for b in M.body_meshes(model)}
    assert bodies["world"].static and bodies["base"].static and not bodies["arm"].static
    assert bodies["ball"].symmetric and not bodies["arm"].symmetric


@pytest.fixture(scope="module")
def world() -> World:
    return World()


def test_the_panda_scene_draws_its_visual_geoms_only(world):
    m = world.model
    bodies = {b.name: b for b in M.body_meshes(m)}
    for name in ("link0", "link7", "hand", "left_finger", "right_finger", "cup", "container", "bin", "ball0"):
        assert name in bodies
    visual = [g for g in range(m.ngeom) if m.geom_group[g] < 3 and m.geom_rgba[g][3] > 0]
    meshes = [g for g in visual if m.geom_type[g] == M.GEOM.mjGEOM_MESH]
    assert all(m.geom_group[g] == 2 for g in meshes)  # Menagerie: visual meshes in group 2
    expected_faces = sum(int(m.mesh_facenum[m.geom_dataid[g]]) for g in meshes)
    robot = ("link", "hand", "left_finger", "right_finger")
    drawn_mesh_faces = sum(b.face_count for b in bodies.values() if b.name.startswith(robot))
    assert drawn_mesh_faces == expected_faces  # no group-3 collision mesh drawn twice
    assert bodies["link0"].static and not bodies["hand"].static and not bodies["cup"].static
    (cup,) = bodies["cup"].parts  # staves and bottom in one colour; the invisible shell is not drawn
    assert cup.rgba == pytest.approx((0.92, 0.92, 0.95, 1.0))


# --- the stream on a real server ----------------------------------------------------
def _watch_in_thread(port: int, seconds: float) -> tuple[threading.Thread, FrameLog, threading.Event]:
    log, connected = FrameLog(), threading.Event()

    async def main() -> None:
        ready = asyncio.Event()
        task = asyncio.create_task(watch(f"ws://127.0.0.1:{port}", seconds, log, ready))
        await ready.wait()
        connected.set()
        await task

    thread = threading.Thread(target=lambda: asyncio.run(main()), daemon=True)
    thread.start()
    return thread, log, connected


def _drive(loop, seconds: float, stick=(0.8, 0.5)) -> tuple[float, float]:
    """Run the viewer loop with the page's stick held; returns (start, end) [s, time.monotonic()]."""
    for axis, value in zip(loop.panel.axes, stick):
        axis.value = value
    start = time.monotonic()
    loop.run(seconds)
    return start, time.monotonic()


def _words(texts: set[str]) -> set[str]:
    return {w.lower() for text in texts for w in re.split(r"[^A-Za-z0-9_]+", text) if w}


def test_a_websocket_client_receives_pose_frames(world):
    world.reset_scene()
    server, loop = open_viewer(world, ModeSwitching(), port=0)
    try:
        thread, log, connected = _watch_in_thread(server.get_port(), seconds=2.0)
        assert connected.wait(10)
        start, end = _drive(loop, 1.5)
        thread.join(10)
    finally:
        server.stop()
    assert {"MeshMessage", "SetPositionMessage", "SetOrientationMessage"} <= log.types
    assert log.pose_frames_per_s(start, end) > 30  # 60 Hz pushes; the bench checks >= 55 on a quiet machine
    assert {"link1", "link4", "link7"} <= log.posed_leaves  # the arm moved, each link relative to the one before
    assert "hand" not in log.posed_leaves  # it rides on link7: the client composes its pose
    assert not {"container", "bin", "link0", "world"} & log.posed_leaves  # static
    assert {"/world/container/part0", "/world/cup/part0"} <= log.node_names  # meshes sent once, at connect


@pytest.mark.parametrize("fast", [True, False])
def test_a_push_reaches_a_client_at_once_in_one_frame_and_a_still_one_sends_nothing(world, fast):
    """What the client sees of :meth:`SceneStream.push`: every moved body in one frame (no
    half-moved arm), sent at once rather than at viser's next window, which is set to 10 s
    here so that only the push's own flush can send a frame after another; nothing for a frame where nothing
    moved. For the fast path and for viser's public one."""
    world.reset_scene()
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        stream = SceneStream(server, world)
        stream.writer.fast = stream.writer.fast and fast
        assert stream.writer.fast == fast
        with ws_sync.connect(f"ws://127.0.0.1:{server.get_port()}", subprotocols=[SUBPROTOCOL],
                             max_size=None, compression=None) as ws:
            table = PoseTable()  # the scene as sent at connect, then as the pushes change it
            replayed: list = []
            while not any(m.get("type") == "ReplayDoneMessage" for m in replayed):
                replayed = decode_frame(ws.recv(10))
                table.add(replayed, 0.0)
            server._websock_server._broadcast_buffer.window_duration_sec = 10.0
            controller = ModeSwitching()
            for _ in range(2):  # the second: viser waits for a window after the first frame it sent
                for _ in range(3):
                    world.step(controller.joint_velocity(world, np.array([1.0, 0.0])))
                pushed_at = time.monotonic()
                bodies = stream.push()
                assert bodies >= 3
                frame = decode_frame(ws.recv(5))
                assert time.monotonic() - pushed_at < 2.0
                assert len({m["name"] for m in frame if m.get("type") in POSE_MESSAGES}) == bodies  # one frame
                table.add(frame, 0.0)
            for name in ("link7", "hand"):
                body = world.model.body(name).id
                np.testing.assert_allclose(table.pose(f"/world/{name}")[0], world.data.xpos[body], atol=POSITION_TOL)
            assert stream.push() == 0
            with pytest.raises(TimeoutError):
                ws.recv(0.5)
    finally:
        server.stop()


@pytest.fixture(scope="module")
def noah_map(synthetic_splits):
    from models.deploy import deploy
    from models.training import TrainConfig, train_ensemble

    return deploy(train_ensemble("noah", [synthetic_splits], [0], TrainConfig(epochs=1), progress=False)[0])


def test_a_map_driven_page_names_no_map(world, noah_map):
    world.reset_scene()
    server, loop = open_viewer(world, ActionMapControl(noah_map), port=0)
    try:
        thread, log, connected = _watch_in_thread(server.get_port(), seconds=1.0)
        assert connected.wait(10)
        _drive(loop, 0.6)
        thread.join(10)
    finally:
        server.stop()
    assert "link7" in log.posed_leaves
    assert "Reset arm" in log.strings  # the page's labels are among the strings checked
    assert not _words(log.strings | log.node_names) & BLIND_WORDS


def test_page_requests_wait_for_the_loop(world):
    world.reset_scene()
    server, loop = open_viewer(world, ModeSwitching(), port=0)
    try:
        loop.panel.buttons["gripper"].value = True  # as a click on the page does
        loop.panel.buttons["next_mode"].value = True
        loop.panel.axes[0].value = 0.5
        assert not world.gripper_closed and loop.controller.mode == "translate_xy"  # only queued
        loop.tick()
        assert world.gripper_closed and loop.controller.mode == "translate_xz"
        np.testing.assert_array_equal(loop.stick, [0.5, 0.0])
        loop.panel.centre.value = True
        loop.panel.buttons["reset_scene"].value = True
        loop.tick()
        np.testing.assert_array_equal(loop.stick, [0.0, 0.0])
        assert not world.gripper_closed and world.time == pytest.approx(world.dt)
        assert "translate xz" in loop.panel.status.content and "grab: not yet" in loop.panel.status.content
    finally:
        server.stop()


def test_sim_view_runs_headless_and_exits_0():
    out = subprocess.run([sys.executable, "-m", "app.cli.main", "sim", "view", "--mode-switching",
                          "--seconds", "2", "--port", "0"], capture_output=True, text=True, cwd=REPO, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "open http://127.0.0.1:" in out.stdout and "control steps" in out.stdout
