"""What a viser client sees on the websocket: the subprotocol and the frame format.

Used by tests and benchmarks to watch a stream as a browser would, and by a relay
that must keep the subprotocol. A server -> client frame (viser 1.x) is one binary
websocket message::

    [8 bytes] size of the msgpack payload, little-endian uint64
    [8 bytes] size of its zstd compression, little-endian uint64
    [N bytes] zstd-compressed msgpack {"messages": [...], "timestampSec", "binaryBufferLengths"}
    [...]     raw binary buffers (mesh arrays), 8-byte aligned

Each message is a dict with a ``type`` (e.g. ``SetPositionMessage``) and its fields.
"""

from __future__ import annotations

import asyncio
import time
from dataclasses import dataclass, field
from typing import Any, Protocol, TypeVar

import msgspec
import numpy as np
import viser
import websockets
import zstandard

from app.sim.viewer.quaternions import multiply, rotate

#: the subprotocol viser's server accepts: its own version, or it closes the connection
SUBPROTOCOL = f"viser-v{viser.__version__}"
POSE_MESSAGES = frozenset({"SetPositionMessage", "SetOrientationMessage"})


def decode_frame(raw: bytes) -> list[dict[str, Any]]:
    """The messages of one server -> client frame."""
    if len(raw) < 16:
        raise ValueError(f"a viser frame has a 16-byte header, got {len(raw)} bytes")
    size = int.from_bytes(raw[:8], "little")
    compressed = int.from_bytes(raw[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(raw[16:16 + compressed], max_output_size=size)
    return list(msgspec.msgpack.decode(inner)["messages"])


@dataclass
class FrameLog:
    """What a watching client received: per frame, its arrival time [s, time.monotonic(),
    the same clock in every process] and
    the number of pose messages in it; the message types, the scene node names, the
    nodes that got pose updates after the replay of the scene's state at connection
    (``ReplayDoneMessage``), and every string in any message (labels, text)."""

    arrivals: list[float] = field(default_factory=list)
    pose_counts: list[int] = field(default_factory=list)
    types: set[str] = field(default_factory=set)
    node_names: set[str] = field(default_factory=set)
    posed_names: set[str] = field(default_factory=set)
    strings: set[str] = field(default_factory=set)
    live: bool = False  # the replay of the existing scene is over
    replay_done_at: float | None = None

    def add(self, messages: list[dict[str, Any]], t: float) -> None:
        self.arrivals.append(t)
        self.pose_counts.append(sum(m.get("type") in POSE_MESSAGES for m in messages))
        for m in messages:
            self.types.add(str(m.get("type")))
            name = m.get("name")
            if isinstance(name, str):
                self.node_names.add(name)
                if self.live and m.get("type") in POSE_MESSAGES:
                    self.posed_names.add(name)
            _collect_strings(m, self.strings)
            if m.get("type") == "ReplayDoneMessage":
                self.live, self.replay_done_at = True, t

    @property
    def posed_leaves(self) -> set[str]:
        """The last parts of :attr:`posed_names` (``link7`` for ``/world/link0/.../link7``)."""
        return {name.rpartition("/")[2] for name in self.posed_names}

    def pose_frames_per_s(self, start: float, end: float) -> float:
        """Frames carrying pose updates that arrived in [start, end] (time.monotonic()), per second."""
        n = sum(1 for t, k in zip(self.arrivals, self.pose_counts) if k and start <= t <= end)
        return n / max(end - start, 1e-9)


@dataclass
class PoseTable:
    """The latest pose of each scene node a client was sent: ``positions`` name -> (3,) [m]
    and ``orientations`` name -> (4,) quaternion (w, x, y, z), relative to the node's parent
    (``/world`` has no pose of its own; a body hangs from its drawn ancestors, so the hand
    is ``/world/link0/.../link7/hand``). :meth:`pose` composes them into the pose the page
    shows. ``updated`` [s, monotonic]: arrival of the last update."""

    positions: dict[str, np.ndarray] = field(default_factory=dict)
    orientations: dict[str, np.ndarray] = field(default_factory=dict)
    updated: float | None = None
    frames: set[str] = field(default_factory=set)  # frame nodes created (posed at viser's default until sent)

    def add(self, messages: list[dict[str, Any]], t: float) -> None:
        for m in messages:
            kind = m.get("type")
            if kind == "FrameMessage" and isinstance(m.get("name"), str):
                self.frames.add(m["name"])
            elif kind == "SetPositionMessage":
                self.positions[m["name"]] = np.asarray(m["position"], dtype=np.float64)
                self.updated = t
            elif kind == "SetOrientationMessage":
                self.orientations[m["name"]] = np.asarray(m["wxyz"], dtype=np.float64)
                self.updated = t

    def pose(self, name: str) -> tuple[np.ndarray, np.ndarray] | None:
        """(position (3,) [m], wxyz (4,)) of a node in the world, composed through its
        ancestors, or None before the node was created or sent a pose. ``name``: its path, or
        ``{root}/{body}`` for a body nested deeper (``/world/hand``). A node or an ancestor
        sent only one half of its pose keeps viser's default for the other (at the origin,
        unrotated), as the page does."""
        path = self.resolve(name)
        if path is None:
            return None
        position, wxyz = np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])
        parts = path.strip("/").split("/")
        for k in range(len(parts), 0, -1):  # from the node up: world = parent * relative
            node = "/" + "/".join(parts[:k])
            rel_p, rel_q = self.positions.get(node, np.zeros(3)), self.orientations.get(node)
            position = rel_p + (rotate(rel_q, position) if rel_q is not None else position)
            wxyz = multiply(rel_q, wxyz) if rel_q is not None else wxyz
        return position, wxyz

    def resolve(self, name: str) -> str | None:
        """The path of the node ``name`` names: itself if it is known, else the one
        node under the same root whose last part is the same (None: none or several)."""
        if name in self.positions or name in self.orientations or name in self.frames:
            return name
        root, _, leaf = name.rpartition("/")
        found = {n for n in (*self.positions, *self.orientations, *self.frames)
                 if n.startswith(root + "/") and n.rpartition("/")[2] == leaf}
        return found.pop() if len(found) == 1 else None


def _collect_strings(value: Any, out: set[str]) -> None:
    if isinstance(value, str):
        out.add(value)
    elif isinstance(value, dict):
        for v in value.values():
            _collect_strings(v, out)
    elif isinstance(value, (list, tuple)):
        for v in value:
            _collect_strings(v, out)


class FrameSink(Protocol):
    """What :func:`watch` records into (a :class:`FrameLog`, a :class:`PoseTable`, ...)."""

    def add(self, messages: list[dict[str, Any]], t: float) -> None: ...


SinkT = TypeVar("SinkT", bound=FrameSink)


async def watch(url: str, seconds: float, log: SinkT, ready: asyncio.Event | None = None) -> SinkT:
    """Connect to ``url`` (``ws://127.0.0.1:PORT``) as a viser client and record frames
    for ``seconds`` [s]."""
    async with websockets.connect(url, subprotocols=[websockets.Subprotocol(SUBPROTOCOL)],
                                  max_size=None, compression=None, open_timeout=10) as ws:
        if ready is not None:
            ready.set()
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            try:
                raw = await asyncio.wait_for(ws.recv(), timeout=left)
            except (TimeoutError, websockets.ConnectionClosed):
                break
            if isinstance(raw, bytes):
                log.add(decode_frame(raw), time.monotonic())
    return log


def main(argv: list[str] | None = None) -> int:
    """``python -m app.sim.viewer.wire URL SECONDS``: watch a stream from a process of its
    own (so its decoding does not compete with the server for the GIL); prints one JSON
    line once it is connected, and one with the arrivals and pose counts when done."""
    import json
    import sys

    url, seconds = (argv or sys.argv[1:])[:2]
    log = FrameLog()
    ready = asyncio.Event()

    async def run() -> None:
        task = asyncio.create_task(watch(url, float(seconds), log, ready))
        await ready.wait()
        print(json.dumps({"connected": True}), flush=True)
        await task

    asyncio.run(run())
    print(json.dumps({"arrivals": log.arrivals, "pose_counts": log.pose_counts,
                      "replay_done_at": log.replay_done_at}), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
