"""Idle session workers kept started: one that died while idle is never handed out."""

from __future__ import annotations

import os
import signal

from app.live.warm import WarmWorkers
from app.live.worker import WorkerSessionRuntime
from tests.app.live.conftest import wait_until


def test_an_idle_worker_that_died_is_dropped_and_replaced():
    pool = WarmWorkers(1, lambda: WorkerSessionRuntime(name="idle"))
    try:
        wait_until(lambda: pool.ready == 1, 60, "the idle worker")
        dead = pool._ready[0]
        os.kill(dead.pid, signal.SIGKILL)
        wait_until(lambda: not dead.alive, 10, "the worker's death noticed")
        assert pool.take() is None  # not handed out; the pool starts another
        wait_until(lambda: pool.ready == 1, 60, "its replacement")
        taken = pool.take()
        assert taken is not None and taken.alive and taken.pid != dead.pid
        taken.close()
    finally:
        pool.close()
    assert pool.ready == 0
