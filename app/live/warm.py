"""Session workers started ahead of need: a participant's page that connects takes a
ready worker at once instead of waiting seconds for one to spawn and build its world.

The pool keeps ``size`` idle workers (each about 280 MB resident); one taken is replaced
in the background. A worker that died while idle is dropped, never handed out.
"""

from __future__ import annotations

import logging
import threading
from collections import deque
from collections.abc import Callable

from app.live.worker import WorkerSessionRuntime

log = logging.getLogger(__name__)

RETRY_AFTER_S = 5.0  # after a worker failed to start, before the next try [s]


class WarmWorkers:
    """``start()`` makes one idle worker (no reports bound yet); :meth:`take` hands one out."""

    def __init__(self, size: int, start: Callable[[], WorkerSessionRuntime]) -> None:
        self.size, self._start = size, start
        self._ready: deque[WorkerSessionRuntime] = deque()
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._closed = threading.Event()
        self._thread: threading.Thread | None = None
        if size > 0:
            self._thread = threading.Thread(target=self._fill, name="live-warm-workers", daemon=True)
            self._thread.start()

    def take(self) -> WorkerSessionRuntime | None:
        """A ready, living worker (the caller binds its reports), or None when none is ready."""
        with self._lock:
            while self._ready:
                worker = self._ready.popleft()
                if worker.alive:
                    self._wake.set()
                    return worker
                log.warning("an idle live session worker had stopped; dropping it")
        self._wake.set()
        return None

    @property
    def ready(self) -> int:
        """Idle workers now."""
        with self._lock:
            return len(self._ready)

    def _fill(self) -> None:
        while not self._closed.is_set():
            self._wake.clear()
            with self._lock:
                missing = self.size - len(self._ready)
            if missing <= 0:
                self._wake.wait()
                continue
            try:
                worker = self._start()
            except Exception:  # noqa: BLE001 - a session then starts its own worker, as without a pool
                log.exception("could not start an idle live session worker; trying again in %.0f s", RETRY_AFTER_S)
                self._closed.wait(RETRY_AFTER_S)
                continue
            with self._lock:
                if not self._closed.is_set():
                    self._ready.append(worker)
                    continue
            worker.close()

    def close(self) -> None:
        """Stop filling and close the idle workers (those handed out are their sessions')."""
        self._closed.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout=60.0)
        with self._lock:
            idle = list(self._ready)
            self._ready.clear()
        for worker in idle:
            worker.close()
