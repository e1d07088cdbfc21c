"""Live session workers as Ray actors, on whichever node of a cluster has room.

With ``TELEOP_STUDY_RAY_ADDRESS`` set, the hub starts each session's worker through
:class:`RayWorkers` instead of as a child process. The actor (:class:`SessionActor`)
runs the very same :func:`app.live.worker.worker_main` on its node and talks to the
server over a TCP connection of ``multiprocessing.connection`` (HMAC-authenticated
with a key made per session), which carries the same messages as the local pipe; its
viser server listens on the node's address, and the server's relay reaches it there.

Each actor takes one unit of the custom resource ``teleop_sessions``: a node started
with ``ray start --resources='{"teleop_sessions": 6}'`` runs at most six sessions.
A node lost mid-trial closes the connection (or stops its batches, caught by the
worker's hang timeout), which the runtime handles as a killed worker: the trial ends
as interrupted, is offered again, and the next session is placed by Ray on a node
that is up. Nothing imports this module unless the setting is given.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import secrets
import socket
import threading
from multiprocessing.connection import Client, Connection, Listener
from typing import Any

import ray
from ray.exceptions import GetTimeoutError

from app.live.runtime import RuntimeConfig
from app.live.worker import WorkerProcess, worker_main

log = logging.getLogger(__name__)

RESOURCE = "teleop_sessions"  # the custom resource a node offers per session it takes
PLACE_TIMEOUT_S = 30.0  # a session no node has room for fails after this [s]


# (ray's stubs know no max_concurrency, an actor option: one thread serves, one waits)
@ray.remote(num_cpus=0, resources={RESOURCE: 1}, max_restarts=0, max_concurrency=2)  # type: ignore[call-overload]
class SessionActor:
    """One live session's worker on a cluster node: :meth:`serve` opens a listener and
    runs the worker for the one server connection it accepts; :meth:`finished` returns
    when the worker has ended."""

    def __init__(self) -> None:
        self._done = threading.Event()

    def serve(self, config: RuntimeConfig, name: str, preload_maps: list[str],
              authkey: bytes) -> tuple[str, int, int, str]:
        """Listen on the node's address; returns (host, port, pid, node id) for the server."""
        host = ray.util.get_node_ip_address()
        listener = Listener((host, 0), authkey=authkey)
        config = dataclasses.replace(config, host=host)  # the viser server, for the relay to reach

        def run() -> None:
            try:
                conn = no_delay(listener.accept())
            except Exception:  # noqa: BLE001 - a client without the key, or the server gone
                log.exception("live session %s: the server's connection failed", name)
                self._done.set()
                return
            finally:
                listener.close()
            try:
                worker_main(conn, config, name, preload_maps)
            finally:
                self._done.set()

        threading.Thread(target=run, name=f"live-{name}", daemon=True).start()
        port = listener.address[1]
        return host, int(port), os.getpid(), ray.get_runtime_context().get_node_id()

    def finished(self) -> bool:
        self._done.wait()
        return True


def no_delay(conn: Connection) -> Connection:
    """Send each message at once (TCP_NODELAY): the input's small 60 Hz frames would
    otherwise wait behind Nagle's algorithm and the peer's delayed acknowledgement."""
    with socket.socket(fileno=os.dup(conn.fileno())) as s:  # the same socket, through a second descriptor
        s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return conn


class _ActorProcess:
    """A worker that is a :class:`SessionActor` (the :class:`WorkerProcess` interface)."""

    exitcode: int | None = None

    def __init__(self, actor: Any, host: str, pid: int, node_id: str) -> None:
        self.actor, self.view_host, self.pid, self.node_id = actor, host, pid, node_id
        self._finished = actor.finished.remote()
        self._killed = False

    def is_alive(self) -> bool:
        if self._killed:
            return False
        ready, _ = ray.wait([self._finished], timeout=0)
        return not ready

    def join(self, timeout: float | None = None) -> None:
        ready, _ = ray.wait([self._finished], timeout=timeout)
        if ready:
            self.kill()  # the worker ended: the actor gives its node's session slot back

    def kill(self) -> None:
        if not self._killed:
            self._killed = True
            try:
                ray.kill(self.actor, no_restart=True)
            except Exception:  # noqa: BLE001 - the actor, or its node, is gone already
                pass


class RayWorkers:
    """The launcher of live session workers on the Ray cluster at ``address``
    (``WorkerSessionRuntime(launcher=...)``); connects this process to it once."""

    def __init__(self, address: str, place_timeout_s: float = PLACE_TIMEOUT_S) -> None:
        self.address, self.place_timeout_s = address, place_timeout_s
        if not ray.is_initialized():
            ray.init(address=address, namespace="teleop-study", log_to_driver=False, configure_logging=False)

    def __call__(self, config: RuntimeConfig, name: str, preload_maps: list[str]) -> tuple[Connection, WorkerProcess]:
        authkey = secrets.token_bytes(32)
        actor = SessionActor.remote()  # type: ignore[attr-defined]  # ray.remote makes the class an actor class
        try:
            host, port, pid, node_id = ray.get(actor.serve.remote(config, name, preload_maps, authkey),
                                      timeout=self.place_timeout_s)
        except GetTimeoutError:
            ray.kill(actor, no_restart=True)
            raise RuntimeError(f"no node of the Ray cluster at {self.address} has room for another live session "
                               f"within {self.place_timeout_s:.0f} s (each takes one {RESOURCE!r} resource; "
                               "start nodes with more, or add nodes)") from None
        except Exception:
            ray.kill(actor, no_restart=True)
            raise
        try:
            conn = no_delay(Client((host, port), authkey=authkey))
        except Exception:
            ray.kill(actor, no_restart=True)
            raise
        return conn, _ActorProcess(actor, host, pid, node_id)
