"""A participant's 3-D view stays cheap to render: what the server asks the browser to draw.

In chromium's software WebGL a frame of viser's default scene (shadow cascades, an
environment map, the Panda's full meshes) took seconds; a participant's view must not
bring any of that back (app/sim/viewer/style.py, docs/performance.md "bench client"). The browser's
part (no antialiasing, half the pixels) is checked in tests/app/live/test_view_render.py.
"""

from __future__ import annotations

import asyncio
import threading
from typing import Any

import numpy as np
import pytest
import viser

from app.sim.viewer import meshes as M
from app.sim.viewer.stream import SceneStream
from app.sim.viewer.style import PARTICIPANT, VISER_DEFAULT
from app.sim.viewer.wire import watch
from app.sim.world import World


def _volume(v: np.ndarray, f: np.ndarray) -> float:
    a, b, c = (np.asarray(v, dtype=np.float64)[f[:, i]] for i in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6)


def test_vertex_clustering_keeps_the_shape_and_winding_of_a_big_mesh():
    v, f = M.capsule(0.05, 0.1, segments=96, rings=48)  # 0.3 m long, ~18k faces
    part = M.MeshPart(v.astype(np.float32), f.astype(np.int32), (1.0, 1.0, 1.0, 1.0))
    small = M.cluster(part, 0.005)
    assert len(small.faces) < 0.3 * len(part.faces)
    assert small.faces.max() < len(small.vertices) and small.faces.min() >= 0
    # the same body: its extent within a cell, its volume within a few percent, faces still outward
    np.testing.assert_allclose(small.vertices.min(axis=0), part.vertices.min(axis=0), atol=0.005)
    np.testing.assert_allclose(small.vertices.max(axis=0), part.vertices.max(axis=0), atol=0.005)
    assert _volume(small.vertices, small.faces) == pytest.approx(_volume(part.vertices, part.faces), rel=0.05)
    assert small.rgba == part.rgba


def test_small_parts_and_a_zero_cell_are_left_as_they_are():
    v, f = M.box(np.array([0.01, 0.01, 0.02]))  # a finger pad's size
    part = M.MeshPart(v.astype(np.float32), f.astype(np.int32), (0.2, 0.2, 0.2, 1.0))
    assert M.cluster(part, 0.005, min_faces=2000) is part
    assert M.cluster(part, 0.0) is part


class _Messages:
    """Every message a watching client receives (the interface of wire.FrameLog's add)."""

    def __init__(self) -> None:
        self.messages: list[dict[str, Any]] = []

    def add(self, messages: list[dict[str, Any]], t: float) -> None:
        self.messages.extend(messages)


def _scene_as_a_client_gets_it(world: World, style) -> tuple[SceneStream, list[dict[str, Any]]]:
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        stream = SceneStream(server, world, **({} if style is None else {"style": style}))
        log = _Messages()  # connects after the scene was built, as a participant's view does
        thread = threading.Thread(target=lambda: asyncio.run(watch(f"ws://127.0.0.1:{server.get_port()}",
                                                                     2.0, log)), daemon=True)
        thread.start()
        thread.join(15)
    finally:
        server.stop()
    return stream, log.messages


@pytest.fixture(scope="module")
def world() -> World:
    return World()


def test_a_participants_view_has_no_shadows_no_environment_map_and_simplified_arm(world):
    stream, messages = _scene_as_a_client_gets_it(world, None)  # the default: a participant's view
    assert stream.style == PARTICIPANT
    by_type: dict[str, list[dict[str, Any]]] = {}
    for m in messages:
        by_type.setdefault(m["type"], []).append(m)
    # the default light casts no shadow (three more passes of every mesh per frame) ...
    assert [(m["enabled"], m["cast_shadow"]) for m in by_type["EnableLightsMessage"]] == [(True, False)]
    # ... no image-based lighting (viser's default "city" map) ...
    (env,) = by_type["EnvironmentMapMessage"]
    assert env["hdri_data"] is None
    assert [m["props"]["intensity"] for m in by_type["AmbientLightMessage"]] == [PARTICIPANT.ambient]
    # ... and no mesh casts or receives one
    meshes = by_type["MeshMessage"]
    assert len(meshes) == sum(len(b.parts) for b in stream.bodies) >= 40
    assert not [m["name"] for m in meshes if m["props"]["cast_shadow"] or m["props"]["receive_shadow"]]
    # the Panda's links simplified (144k triangles in the model), what a person grasps with untouched
    full = {b.name: b for b in M.body_meshes(world.model)}
    sent = {b.name: b for b in stream.bodies}
    assert sum(b.face_count for b in sent.values()) < 0.5 * sum(b.face_count for b in full.values())
    for name in ("left_finger", "right_finger", "cup", "container", "bin"):
        assert sent[name].face_count == full[name].face_count, name
    assert sent["link5"].face_count < 0.5 * full["link5"].face_count


def test_viser_default_style_is_the_expensive_one_it_replaces(world):
    _, messages = _scene_as_a_client_gets_it(world, VISER_DEFAULT)
    lights = [m for m in messages if m["type"] == "EnableLightsMessage"]
    assert [m["cast_shadow"] for m in lights] == [True]
    assert not [m for m in messages if m["type"] == "EnvironmentMapMessage"]  # viser's own default map
    assert all(m["props"]["cast_shadow"] for m in messages if m["type"] == "MeshMessage")
