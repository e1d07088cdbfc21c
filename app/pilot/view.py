"""The participant's 3-D view, watched by a script: a viser client in a thread that keeps the
latest pose of every scene node (:class:`~app.sim.viewer.wire.PoseTable`), which is all a
person at the browser sees of the robot."""

from __future__ import annotations

import threading
import time

import websockets
from websockets.sync.client import connect

from app.sim.viewer.wire import SUBPROTOCOL, PoseTable, decode_frame


class SceneWatcher:
    """Connects to ``url`` (``ws://host/viser/{key}``, the view path without its slash) and
    decodes every frame until :meth:`close`."""

    def __init__(self, url: str, open_timeout_s: float = 30.0) -> None:
        self.url = url
        self._table = PoseTable()
        self._lock = threading.Lock()
        self._ws = connect(url, subprotocols=[websockets.Subprotocol(SUBPROTOCOL)], max_size=None,
                           compression=None, open_timeout=open_timeout_s)
        self.frames = 0
        self._thread = threading.Thread(target=self._read, name="scene-watcher", daemon=True)
        self._thread.start()

    def _read(self) -> None:
        try:
            for raw in self._ws:
                if isinstance(raw, bytes):
                    messages = decode_frame(raw)
                    with self._lock:
                        self._table.add(messages, time.monotonic())
                        self.frames += 1
        except (websockets.ConnectionClosed, OSError, ValueError):
            pass

    def table(self) -> PoseTable:
        """A copy of the latest poses."""
        with self._lock:  # the arrays are replaced on update, never changed: a shallow copy will do
            t = self._table
            return PoseTable(dict(t.positions), dict(t.orientations), t.updated, set(t.frames))

    def close(self) -> None:
        try:
            self._ws.close()
        except Exception:  # noqa: BLE001 - already gone
            pass
        self._thread.join(5.0)
