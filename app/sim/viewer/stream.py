"""Body poses of a MuJoCo world streamed to a viser server.

:class:`SceneStream` adds the merged body meshes once, one frame node per body, as its
:class:`~app.sim.viewer.style.ViewStyle` says, and :meth:`SceneStream.push` sends the poses
of the bodies that moved as one frame that clients apply together. Each body's node hangs
from its nearest drawn ancestor in MuJoCo's body tree and is posed relative to it, so a
moving arm sends one rotation per joint, not a position and a rotation per link.
Pose updates take a fast path (:class:`PoseWriter`) where the installed viser allows.
Node names come from the model's bodies only: the study is single-blind.
The measurements behind both: docs/performance.md, "app/sim/viewer/stream.py".
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Iterator
from typing import Any, Protocol

import mujoco
import numpy as np
import viser

from app.sim.viewer.meshes import (
    VISUAL_GROUPS,
    BodyMesh,
    body_meshes,
    cluster,
    visual_bounds,
)
from app.sim.viewer.quaternions import multiply
from app.sim.viewer.style import PARTICIPANT, ViewStyle

ROOT = "/world"
POSITION_TOL = 1e-4  # m: a body that moved less is not sent again (a pixel is about 2 mm)
QUAT_TOL = 1e-4  # per quaternion component (about 2e-4 rad)


class PoseSource(Protocol):
    """What the viewer needs of a world: its compiled model and live data (after mj_forward,
    mj_step or mj_kinematics, so ``data.xpos`` (nbody, 3) [m], ``data.xquat`` (nbody, 4) and
    ``data.xmat`` (nbody, 9) are current)."""

    model: mujoco.MjModel
    data: mujoco.MjData


def rgb255(rgba: tuple[float, ...]) -> tuple[int, int, int]:
    return tuple(int(round(255 * min(max(c, 0.0), 1.0))) for c in rgba[:3])  # type: ignore[return-value]


#: what the fast path uses of viser's broadcast buffer (viser 1.1: infra/_async_message_buffer.py)
_BUFFER_PARTS = ("atomic_start", "atomic_counter", "buffer_lock", "event_loop", "message_event", "flush_event")


class PoseWriter:
    """Sets a frame's position or orientation as its handle would, without the handle's
    per-call comparison and casting (see the module docstring), and sends a frame of them
    with one wake-up of viser's event loop (:meth:`frame`). ``fast``: the viser internals
    were found; otherwise it assigns through the public setters and uses
    ``server.atomic()`` and ``server.flush()``."""

    def __init__(self, server: viser.ViserServer) -> None:
        self._server = server
        try:
            from viser import _messages

            self._queue = server.scene._queue_scene_message
            self._position, self._orientation = _messages.SetPositionMessage, _messages.SetOrientationMessage
            self._buffer = server._websock_server._broadcast_buffer
            missing = [a for a in _BUFFER_PARTS if not hasattr(self._buffer, a)]
            if missing:
                raise AttributeError(f"viser's message buffer lacks {missing}")
            self.fast = True
        except (ImportError, AttributeError):
            self.fast = False

    @contextlib.contextmanager
    def frame(self) -> Iterator[None]:
        """A block whose messages clients apply together, sent as soon as it ends.

        ``server.atomic()`` then ``server.flush()`` wake viser's event loop twice (the end of
        the block, then the flush), each a thread switch that takes the GIL from the
        caller; the fast path ends the block without a wake-up and wakes the loop once for
        both."""
        if not self.fast:
            with self._server.atomic():
                yield
            self._server.flush()  # after the atomic block, never inside it
            return
        buffer = self._buffer
        buffer.atomic_start()
        try:
            yield
        finally:
            with buffer.buffer_lock:
                buffer.atomic_counter -= 1
                ended = buffer.atomic_counter == 0
            if ended:
                try:
                    buffer.event_loop.call_soon_threadsafe(self._wake, buffer)
                except RuntimeError:  # the server stopped: nothing to wake
                    pass

    @staticmethod
    def _wake(buffer: Any) -> None:
        """On viser's event loop: a new window is ready, send it now."""
        buffer.message_event.set()
        buffer.flush_event.set()

    def _impl(self, handle: viser.FrameHandle):
        impl = getattr(handle, "_impl", None)
        ok = (impl is not None and isinstance(getattr(impl, "position", None), np.ndarray)
              and isinstance(getattr(impl, "wxyz", None), np.ndarray) and isinstance(getattr(impl, "name", None), str))
        return impl if ok else None

    def check(self, handle: viser.FrameHandle) -> None:
        """Use the setters from now on if this handle lacks the expected state."""
        if self.fast and self._impl(handle) is None:
            self.fast = False

    def position(self, handle: viser.FrameHandle, value: np.ndarray) -> None:
        if not self.fast:
            handle.position = value
            return
        impl = handle._impl
        impl.position[:] = value
        self._queue(self._position(impl.name, (float(value[0]), float(value[1]), float(value[2]))))

    def wxyz(self, handle: viser.FrameHandle, value: np.ndarray) -> None:
        if not self.fast:
            handle.wxyz = value
            return
        impl = handle._impl
        impl.wxyz[:] = value
        self._queue(self._orientation(impl.name, (float(value[0]), float(value[1]), float(value[2]),
                                                  float(value[3]))))


class SceneStream:
    """The world's visual geometry on a viser server, and its per-frame pose updates.

    ``server``: a running :class:`viser.ViserServer`; ``source``: anything with ``model``
    and ``data`` (:class:`PoseSource`), read on every :meth:`push` from the caller's thread.
    A body's node is ``{root}/{ancestor}/.../{body}`` through its drawn ancestors, posed
    relative to the nearest (``parents``); the poses a client composes are the world's.
    """

    def __init__(self, server: viser.ViserServer, source: PoseSource, *, root: str = ROOT,
                 groups: tuple[int, ...] = VISUAL_GROUPS, set_camera: bool = True,
                 style: ViewStyle = PARTICIPANT) -> None:
        self.server, self.source, self.root, self.style = server, source, root, style
        m, d = source.model, source.data
        # the meshes as sent: big ones simplified if the style says so (the Panda's links)
        bodies = [simplified(b, style) for b in body_meshes(m, groups)]
        #: body id -> the nearest drawn ancestor's id (0, the world body: the root)
        self.parents = drawn_parents(m, {b.body_id for b in bodies})
        depth = {b.body_id: chain_depth(self.parents, b.body_id) for b in bodies}
        self.bodies: list[BodyMesh] = sorted(bodies, key=lambda b: depth[b.body_id])  # parents first
        self._names: dict[int, str] = {}
        for body in self.bodies:
            parent = self.parents[body.body_id]
            self._names[body.body_id] = f"{self._names[parent] if parent else root}/{body.name}"
        ids = np.array([b.body_id for b in self.bodies], dtype=np.int64)
        pos, quat = relative_poses(d, ids, np.array([self.parents[i] for i in ids], dtype=np.int64))
        self.handles: dict[int, viser.FrameHandle] = {}
        with server.atomic():
            style.apply(server)
            for k, body in enumerate(self.bodies):
                self.handles[body.body_id] = self._add_body(body, pos[k], quat[k])
        server.flush()
        moving = [b for b in self.bodies if not b.static]
        self.moving_ids = np.array([b.body_id for b in moving], dtype=np.int64)  # (M,) body ids sent by push()
        self._moving_parents = np.array([self.parents[b.body_id] for b in moving], dtype=np.int64)  # (M,)
        self._moving_handles = [self.handles[b.body_id] for b in moving]
        self.writer = PoseWriter(server)
        for handle in self._moving_handles:
            self.writer.check(handle)
        self._sent_pos, self._sent_quat = relative_poses(d, self.moving_ids, self._moving_parents)  # (M, 3), (M, 4)
        # an error of a pose relative to its parent carries to every node below it: the
        # tolerances are shared along the deepest chain, so a composed pose stays within them
        deepest = max((depth[b.body_id] for b in moving), default=1)
        nested = self._moving_parents != 0
        self._pos_tol = np.where(nested, POSITION_TOL / deepest, POSITION_TOL)  # (M,) [m]
        self._quat_tol = np.where(nested, QUAT_TOL / deepest, QUAT_TOL)  # (M,)
        # bodies whose rotation cannot be seen (the spheres of the contents) never send it
        self._shows_turn = np.array([not b.symmetric for b in moving], dtype=bool)
        if set_camera:
            frame_task(server, *visual_bounds(m, d, groups))

    def node_name(self, body: BodyMesh) -> str:
        return self._names[body.body_id]

    @property
    def node_names(self) -> list[str]:
        """Every scene node this stream added (frames and their meshes)."""
        return [self.node_name(b) for b in self.bodies] + [
            f"{self.node_name(b)}/part{i}" for b in self.bodies for i in range(len(b.parts))]

    def _add_body(self, body: BodyMesh, pos: np.ndarray, quat: np.ndarray) -> viser.FrameHandle:
        scene = self.server.scene
        name = self.node_name(body)
        frame = scene.add_frame(name, show_axes=False, position=tuple(pos), wxyz=tuple(quat))
        for i, part in enumerate(body.parts):
            alpha = part.rgba[3]
            casts = self.style.shadows and (self.style.shadow_casters is None
                                            or body.name in self.style.shadow_casters)
            scene.add_mesh_simple(f"{name}/part{i}", part.vertices, part.faces, color=rgb255(part.rgba),
                                  opacity=None if alpha >= 1.0 else alpha, material=self.style.material,
                                  flat_shading=self.style.flat_shading, cast_shadow=casts,
                                  receive_shadow=self.style.shadows and (self.style.shadow_casters is None
                                                                         or body.static))
        return frame

    def push(self) -> int:
        """Send the poses that changed since the last push as one atomic frame; returns
        how many bodies were updated (0: nothing sent, no flush)."""
        pos, quat = relative_poses(self.source.data, self.moving_ids, self._moving_parents)
        moved = np.abs(pos - self._sent_pos).max(axis=1) > self._pos_tol
        turned = (np.abs(quat - self._sent_quat).max(axis=1) > self._quat_tol) & self._shows_turn
        changed = np.flatnonzero(moved | turned)
        if len(changed) == 0:
            return 0
        writer = self.writer
        with writer.frame():
            for i in changed:
                handle = self._moving_handles[i]
                if moved[i]:
                    writer.position(handle, pos[i])
                if turned[i]:
                    writer.wxyz(handle, quat[i])
        self._sent_pos[moved] = pos[moved]
        self._sent_quat[turned] = quat[turned]
        return len(changed)


def drawn_parents(model: mujoco.MjModel, drawn: set[int]) -> dict[int, int]:
    """For each body in ``drawn``: its nearest ancestor in ``drawn``, or 0 (the world body)."""
    out = {}
    for body in drawn:
        parent = int(model.body_parentid[body])
        while parent != 0 and parent not in drawn:
            parent = int(model.body_parentid[parent])
        out[body] = parent
    return out


def chain_depth(parents: dict[int, int], body: int) -> int:
    """How many nodes from the root down to ``body``, itself included (1: hangs from the root)."""
    depth = 1
    while (body := parents[body]) != 0:
        depth += 1
    return depth


def relative_poses(data: mujoco.MjData, ids: np.ndarray, parents: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Poses of bodies ``ids`` (M,) in the frames of bodies ``parents`` (M,), from ``data.xpos``,
    ``xquat`` and ``xmat``: positions (M, 3) [m] and quaternions (M, 4) (w, x, y, z). Body 0,
    the world, is at the origin unrotated, so a body whose parent is 0 gets its world pose.
    Matrix products, not elementwise quaternion algebra: a few numpy calls at each frame."""
    offsets = data.xpos[ids] - data.xpos[parents]  # (M, 3) in the world
    positions = np.matmul(offsets[:, None, :], data.xmat[parents].reshape(-1, 3, 3))[:, 0, :]  # R_parent^T d
    inverse = data.xquat[parents] * _CONJUGATE
    left = (inverse @ _HAMILTON).reshape(-1, 4, 4)  # (M, 4, 4): q -> inverse q
    return positions, np.matmul(left, data.xquat[ids][:, :, None])[:, :, 0]


_CONJUGATE = np.array([1.0, -1.0, -1.0, -1.0])
#: (4, 16): a @ _HAMILTON, reshaped (4, 4), is the matrix of q -> a q
_HAMILTON = np.stack([multiply(np.eye(4)[[j]].repeat(4, 0), np.eye(4)).T for j in range(4)]).reshape(4, 16)


def simplified(body: BodyMesh, style: ViewStyle) -> BodyMesh:
    """``body`` with its parts simplified as ``style`` says (:func:`app.sim.viewer.meshes.cluster`)."""
    if style.simplify_cell <= 0:
        return body
    parts = tuple(cluster(p, style.simplify_cell, style.simplify_min_faces) for p in body.parts)
    return dataclasses.replace(body, parts=parts)


def frame_task(server: viser.ViserServer, lower: np.ndarray, upper: np.ndarray,
               direction: tuple[float, float, float] = (1.0, -0.6, 0.8), margin: float = 1.05) -> None:
    """Initial camera of new clients: looking at the centre of the box ``lower``..``upper``
    (3,) [m] from ``direction``, far enough that the box's bounding sphere fits the view."""
    centre = (np.asarray(lower) + np.asarray(upper)) / 2
    radius = float(np.linalg.norm(np.asarray(upper) - np.asarray(lower)) / 2)
    cam = server.initial_camera
    half_fov = cam.fov / 2  # vertical field of view [rad]
    distance = margin * max(radius, 0.1) / np.tan(half_fov)
    unit = np.asarray(direction, dtype=np.float64) / np.linalg.norm(direction)
    cam.look_at = tuple(centre)
    cam.position = tuple(centre + distance * unit)
    cam.up = (0.0, 0.0, 1.0)


def hide_gui(server: viser.ViserServer) -> None:
    """No GUI on a participant's page: no logo, no share button, the panel minimised."""
    gui = server.gui
    gui.configure_theme(show_logo=False, show_share_button=False)
    try:
        gui.main_panel.minimize()
    except AttributeError:  # older viser: no main panel handle
        pass
