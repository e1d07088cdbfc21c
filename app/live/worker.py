"""A live session in a worker process of its own, with the interface of :class:`SessionRuntime`.

One server process cannot run many sessions at 60 Hz (each tick holds the interpreter lock
for milliseconds), so :class:`WorkerSessionRuntime` runs the whole session (world, loop,
viser server) in a child process started with ``spawn`` (or, on a cluster, in a Ray
actor: :mod:`app.live.ray_worker`) and talks to it over one duplex connection
(:mod:`app.live.pipe`): accepted input and commands in; samples, events, trial ends
and status out, in order. A worker that dies or hangs is closed and replaced at the next
connection, and nothing the server does waits on the pipe.
More: docs/design.md, "app/live/worker.py".
"""

from __future__ import annotations

import dataclasses
import itertools
import logging
import multiprocessing
import queue
import select
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any, Protocol

from app.live.channel import InputChannel
from app.live.conditions import Condition, ControllerFactory
from app.live.errors import ConditionError, SessionClosedError
from app.live.heap import freeze_long_lived
from app.live.pipe import (
    INPUT_UPDATES,
    Batch,
    Close,
    Event,
    Failed,
    FromWorker,
    Ready,
    RemoteInputState,
    Reply,
    Request,
    StartTrial,
    ToWorker,
    TrialEnd,
)
from app.live.runtime import EventCallback, RuntimeConfig, SessionRuntime, TrialEndCallback
from app.live.session import LiveSession
from app.live.sinks import SampleSink
from app.live.threads import realtime_here
from app.live.trial import SUBTASKS, ClockPolicy, TrialClock, TrialSummary
from app.robot.errors import RobotUnavailableError
from app.sample import Sample
from models.memory import return_freed_memory

log = logging.getLogger(__name__)

BATCH_PERIOD_S = 0.05  # how often the worker sends its samples and status [s]
# a worker that sends nothing for this long (its batches come every BATCH_PERIOD_S)
# is hung: it is killed, and handled as one that died [s]
HANG_TIMEOUT_S = 5.0
SEND_QUEUE = 256  # messages waiting for the worker: about 4 s of 60 Hz input
START_TIMEOUT_S = 60.0  # importing, building the world and its meshes take about 2 s
REPLY_TIMEOUT_S = 5.0
STATS_MAX_AGE_S = 1.0  # recent_stats: older statistics are asked for again (in the background)


class WorkerProcess(Protocol):
    """What the runtime needs of its worker, wherever it runs (as ``multiprocessing.Process``)."""

    @property
    def pid(self) -> int | None: ...

    @property
    def exitcode(self) -> int | None: ...

    @property
    def view_host(self) -> str:
        """Where the worker's viser server listens."""
        ...

    @property
    def node_id(self) -> str | None:
        """The Ray node it runs on (None: this machine)."""
        ...

    def is_alive(self) -> bool: ...

    def join(self, timeout: float | None = None) -> None: ...

    def kill(self) -> None: ...


#: starts a worker running :func:`worker_main`: (config, name, preload_maps) -> (its end of
#: the duplex connection, the worker)
Launcher = Callable[[RuntimeConfig, str, list[str]], tuple[Connection, WorkerProcess]]


class _LocalProcess:
    """A worker in a child process of this server."""

    view_host = "127.0.0.1"
    node_id = None

    def __init__(self, process: multiprocessing.process.BaseProcess) -> None:
        self._process = process

    @property
    def pid(self) -> int | None:
        return self._process.pid

    @property
    def exitcode(self) -> int | None:
        return self._process.exitcode

    def is_alive(self) -> bool:
        return self._process.is_alive()

    def join(self, timeout: float | None = None) -> None:
        self._process.join(timeout)

    def kill(self) -> None:
        self._process.kill()


def launch_local(config: RuntimeConfig, name: str, preload_maps: list[str]) -> tuple[Connection, WorkerProcess]:
    """The worker in a child process of this server, over a pipe."""
    ctx = multiprocessing.get_context("spawn")  # never fork a server's threads
    conn, child = ctx.Pipe(duplex=True)
    # a spawned child starts with this process's environment (MENAGERIE_ROOT...)
    process = ctx.Process(target=worker_main, args=(child, config, name, preload_maps), name=f"live-{name}",
                          daemon=True)
    process.start()
    child.close()
    return conn, _LocalProcess(process)


class WorkerSessionRuntime(LiveSession):
    """A :class:`SessionRuntime` in a worker process, a child or a Ray actor (see the module docstring). The
    constructor returns once the worker's world and viser server run; RuntimeError
    (with the worker's reason) if it cannot start."""

    def __init__(self, *, sink: SampleSink | None = None, on_event: EventCallback | None = None,
                 on_trial_end: TrialEndCallback | None = None, config: RuntimeConfig = RuntimeConfig(),
                 name: str = "session", preload_maps: Sequence[str | Path] = (),
                 start_timeout_s: float = START_TIMEOUT_S, launcher: Launcher | None = None) -> None:
        """preload_maps: map folders the worker loads before it reports ready, so that no
        trial waits for a map to load (about 1 s for the first: the models package).
        launcher: where the worker runs (default :func:`launch_local`, a child process;
        :class:`app.live.ray_worker.RayWorkers`, an actor on a Ray cluster's node)."""
        self.config, self.name = config, name
        self._sink, self._on_event, self._on_trial_end = sink, on_event, on_trial_end
        self.last_summary: TrialSummary | None = None
        self._send_lock = threading.Lock()
        self._outgoing: queue.Queue[ToWorker | None] = queue.Queue(maxsize=SEND_QUEUE)
        self._queued = 0  # messages in the queue or in the writer's hands, under _send_lock
        self.input_dropped = 0  # input calls dropped because the worker did not take them
        self._pending: dict[int, Future] = {}
        self._ids = itertools.count(1)
        self._closed = False
        self._stats_lock = threading.Lock()
        self._stats: dict[str, Any] = {}  # the worker's last statistics (recent_stats)
        self._stats_at = -float("inf")
        self._stats_asked: Future | None = None
        self._dead = False
        self._running_trial: int | None = None  # as far as the server has heard
        self._heard: dict[str, Any] = {"resets": 0, "gripper_toggles": 0, "subtasks": dict.fromkeys(SUBTASKS)}
        self._status: dict[str, Any] = {"t_left": None, "subtasks": dict.fromkeys(SUBTASKS), "mode": None,
                                        "latency_ms": None, "running": False, "paused": False, "clock": None,
                                        "last_end": None, "waiting_for": [], "arm": None}
        self._conn, self._process = (launcher or launch_local)(config, name, [str(p) for p in preload_maps])
        self.view_host = self._process.view_host
        self._room = select.poll()
        self._room.register(self._conn.fileno(), select.POLLOUT)
        self.input = RemoteInputState(self._send)
        try:
            if not self._conn.poll(start_timeout_s):
                raise RuntimeError(f"the live session worker did not start within {start_timeout_s:.0f} s")
            hello = self._conn.recv()
        except (EOFError, OSError) as exc:
            self._kill()
            raise RuntimeError(f"the live session worker exited while starting (exit code "
                               f"{self._process.exitcode})") from exc
        except BaseException:
            self._kill()
            raise
        if not isinstance(hello, Ready):
            self._kill()
            reason = hello.reason if isinstance(hello, Failed) else repr(hello)
            if isinstance(hello, Failed) and hello.robot_unavailable:
                raise RobotUnavailableError(reason.removeprefix("RobotUnavailableError: "))
            raise RuntimeError(f"the live session worker could not start: {reason}")
        self._port: int = hello.port
        assert self._process.pid is not None  # started above
        self.pid: int = self._process.pid
        self._reader = threading.Thread(target=self._read, name=f"live-{name}-reader", daemon=True)
        self._reader.start()
        self._writer = threading.Thread(target=self._write, name=f"live-{name}-writer", daemon=True)
        self._writer.start()

    def bind(self, *, sink: SampleSink | None, on_event: EventCallback | None,
             on_trial_end: TrialEndCallback | None, name: str) -> None:
        """Give an idle worker (:mod:`app.live.warm`, started with no reports) the session
        it now serves: where its samples, events and trial ends go. Before its first trial."""
        self._sink, self._on_event, self._on_trial_end, self.name = sink, on_event, on_trial_end, name

    # --- the interface of SessionRuntime --------------------------------------------------
    @property
    def port(self) -> int:
        return self._port

    @property
    def alive(self) -> bool:
        """False once the runtime closed or its worker died."""
        return not self._closed and not self._dead

    def open_input(self) -> InputChannel:
        if not self.alive:
            raise SessionClosedError("this live session has ended")
        return InputChannel(self.input, self.config.max_messages_per_s, self.config.max_presses)

    def start_trial(self, trial_id: int, duration_s: float, condition: Condition,
                    clock: ClockPolicy = ClockPolicy()) -> Future:
        """As :meth:`SessionRuntime.start_trial`; a map goes by its folder (``map_path``),
        which the worker loads (once per worker). ConditionError from the worker comes
        through the future."""
        TrialClock(duration_s, 0.0)  # validates the duration before anything is sent
        if condition.map_path is not None:
            condition = dataclasses.replace(condition, action_map=None)
        elif condition.action_map is not None:
            raise ConditionError("a live session in a worker process needs the map's folder (map_path), "
                                 "not a loaded map")
        future = self._request(lambda rid: StartTrial(rid=rid, trial_id=int(trial_id), duration_s=float(duration_s),
                                                      condition=condition, clock=clock))
        future.add_done_callback(lambda f: self._started(f, int(trial_id), float(duration_s)))
        return future

    def _started(self, future: Future, trial_id: int, duration_s: float) -> None:
        """The worker's reply can come before the batch with its ``trial_start`` event; a
        worker lost in between still has its trial reported."""
        ended = self.last_summary is not None and self.last_summary.trial_id == trial_id
        if future.exception() is None and self._running_trial != trial_id and not ended:
            self._hear("trial_start", {"trial_id": trial_id, "duration_s": duration_s})

    def status(self) -> dict[str, Any]:
        out = dict(self._status)
        out["subtasks"] = dict(out["subtasks"])
        return out

    def stats(self) -> dict[str, Any]:
        """The worker's loop statistics (as :meth:`SessionRuntime.stats`) and its pid;
        SessionClosedError if it is gone, TimeoutError if it does not answer."""
        stats = self._command("stats").result(REPLY_TIMEOUT_S)
        return {**stats, **self._where()}

    def _where(self) -> dict[str, Any]:
        """The worker's pid, and the Ray node it runs on (None: this machine)."""
        return {"worker_pid": self.pid, "worker_node": self._process.node_id}

    def recent_stats(self) -> dict[str, Any]:
        """The last statistics the worker sent (only its pid before the first), asking for
        fresh ones in the background when they are older than STATS_MAX_AGE_S: a page
        polling every live session never waits on a worker."""
        asked: Future | None = None
        with self._stats_lock:
            if self._stats_asked is None and time.monotonic() - self._stats_at > STATS_MAX_AGE_S:
                asked = self._stats_asked = self._command("stats")
            cached = self._stats
        if asked is not None:
            asked.add_done_callback(self._stats_arrived)
        return {**cached, **self._where()}

    def _stats_arrived(self, future: Future) -> None:
        with self._stats_lock:
            self._stats_asked = None
            if future.exception() is None:
                self._stats, self._stats_at = future.result(), time.monotonic()

    def joint_positions(self) -> Any:
        """The arm's joint positions now (7,) [rad], from the worker."""
        return self._command("joint_positions").result(REPLY_TIMEOUT_S)

    def close(self) -> None:
        """Stop the worker (a running trial ends as ``aborted`` and is reported first)."""
        with self._send_lock:
            if self._closed:
                return
            self._closed = True
            self.input.closed = True
        # through the writer, after any input it holds; None is the writer's end
        self._enqueue(Close(), timeout_s=1.0)
        self._enqueue(None, timeout_s=1.0)
        self._reader.join(timeout=10.0)  # the worker's last batch, then its end of the pipe closes
        self._process.join(timeout=5.0)
        if self._process.is_alive():
            log.error("live session worker %s did not stop; killing it", self.name)
            self._kill()
        self._fail_pending()

    # --- the pipe ---------------------------------------------------------------------------
    def _send(self, message: ToWorker) -> None:
        """Send a message to the worker without waiting. Input the worker has not taken
        (a full queue: it is not reading) is dropped; anything else raises
        SessionClosedError, as does a stopped worker."""
        if self._dead:
            raise SessionClosedError("the live session's worker has stopped")
        if self._post(message):
            return
        if isinstance(message, INPUT_UPDATES):
            self.input_dropped += 1
            if self.input_dropped == 1:
                log.warning("live session worker %s is not taking input; dropping it", self.name)
            return
        raise SessionClosedError("the live session's worker is not responding")

    def _post(self, message: ToWorker) -> bool:
        """Send at once when nothing is queued and the socket has room (the usual case: no
        thread hop, so input reaches the loop with the least delay), else queue it for the
        writer thread; False if the queue is full."""
        with self._send_lock:  # never held across a send that could block
            if self._queued == 0 and self._has_room():
                try:
                    self._conn.send(message)
                    return True
                except (OSError, ValueError) as exc:
                    raise SessionClosedError("the live session's worker has stopped") from exc
            try:
                self._outgoing.put_nowait(message)
                self._queued += 1
                return True
            except queue.Full:
                return False

    def _enqueue(self, message: ToWorker | None, timeout_s: float) -> bool:
        """Queue a message for the writer, waiting up to ``timeout_s`` [s] for room;
        False if there was none (the writer is stuck on a worker that stopped reading)."""
        with self._send_lock:
            self._queued += 1  # before the put, so that the writer's decrement follows it
        try:
            self._outgoing.put(message, timeout=timeout_s)
            return True
        except queue.Full:
            with self._send_lock:
                self._queued -= 1
            return False

    def _has_room(self) -> bool:
        # a Unix socket polls writable while at most a quarter of its send buffer (about
        # 200 kB) is in use, so one message, at most a few kB, is taken without blocking
        try:
            return bool(self._room.poll(0))
        except (OSError, ValueError):
            return False

    def _write(self) -> None:
        """The writer thread: sends what was queued, in order; the only sender that may
        block on the socket (a worker that stopped reading)."""
        while (message := self._outgoing.get()) is not None:
            try:
                self._conn.send(message)
            except (OSError, ValueError):  # the worker is gone; the reader handles that
                return
            with self._send_lock:
                self._queued -= 1

    def _command(self, kind: str, payload: Any = None) -> Future:
        return self._request(lambda rid: Request(rid=rid, command=kind, argument=payload))

    def _request(self, make: Callable[[int], Request | StartTrial]) -> Future:
        """Send the request ``make(rid)``; its future resolves with the worker's reply."""
        future: Future = Future()
        rid = next(self._ids)
        self._pending[rid] = future
        try:
            if self._closed:
                raise SessionClosedError("this live session has ended")
            self._send(make(rid))
        except SessionClosedError as exc:
            self._pending.pop(rid, None)
            future.set_exception(exc)
        return future

    def _read(self) -> None:
        """The server's reader of the worker's messages, until the worker closes its end."""
        try:
            while True:
                if not self._conn.poll(HANG_TIMEOUT_S):
                    if self._closed:
                        continue  # close() is waiting for the worker's last batch
                    log.error("live session worker %s (pid %s) sent nothing for %.0f s; killing it",
                              self.name, self.pid, HANG_TIMEOUT_S)
                    self._process.kill()
                    break
                message: FromWorker = self._conn.recv()
                if isinstance(message, Batch):
                    self._deliver(message.items)
                    self._status = message.status
                elif isinstance(message, Reply):
                    future = self._pending.pop(message.rid, None)
                    if future is not None:
                        if message.error is not None:
                            future.set_exception(message.error)
                        else:
                            future.set_result(message.value)
        except (EOFError, OSError):
            pass
        except Exception:  # noqa: BLE001 - a broken message: the worker is unusable
            log.exception("live session worker %s sent a broken message", self.name)
        self._dead = True
        self._enqueue(None, timeout_s=0.0)  # ends the writer (stuck in a send, the dead socket ends it)
        if not self._closed:
            log.error("live session worker %s (pid %s) stopped unexpectedly (exit code %s)", self.name,
                      self.pid, self._process.exitcode)
            self._report_lost_trial()
        self._fail_pending()
        self._status = {**self._status, "running": False, "paused": False, "t_left": None}

    def _deliver(self, items: Sequence[tuple[int, Sample] | Event | TrialEnd]) -> None:
        for item in items:
            try:
                if isinstance(item, Event):
                    self._hear(item.event, item.payload)
                    if self._on_event is not None:
                        self._on_event(item.event, item.payload)
                elif isinstance(item, TrialEnd):
                    self.last_summary, self._running_trial = item.summary, None
                    if self._on_trial_end is not None:
                        self._on_trial_end(item.summary)
                elif self._sink is not None:  # (trial_id, sample)
                    self._sink.append(*item)
            except Exception:  # noqa: BLE001 - as the loop's callbacks: logged, never fatal
                log.exception("live session %s: handling the worker's %s failed", self.name, type(item).__name__)

    def _hear(self, kind: str, payload: dict[str, Any]) -> None:
        """Keep what a lost worker's trial end would need."""
        if kind == "trial_start":
            self._running_trial = payload["trial_id"]
            self._heard = {"resets": 0, "gripper_toggles": 0, "subtasks": dict.fromkeys(SUBTASKS),
                           "duration_s": payload["duration_s"]}
        elif kind == "reset":
            self._heard["resets"] = payload["count"]
        elif kind == "gripper":
            self._heard["gripper_toggles"] += 1
        elif kind == "subtask":
            self._heard["subtasks"][payload["name"]] = payload["t"]

    def _report_lost_trial(self) -> None:
        if self._running_trial is None:
            return
        h = self._heard
        summary = TrialSummary(trial_id=self._running_trial, reason="aborted", duration_s=h.get("duration_s", 0.0),
                               elapsed_s=0.0, resets=h["resets"], gripper_toggles=h["gripper_toggles"],
                               mode_switches=0, subtasks=dict(h["subtasks"]), samples=0)
        lost = Event(event="worker_lost", payload={"trial_id": self._running_trial})
        self._deliver([lost, TrialEnd(summary=summary)])

    def _fail_pending(self) -> None:
        while self._pending:
            _, future = self._pending.popitem()
            if not future.done():
                future.set_exception(SessionClosedError("the live session's worker has stopped"))

    def _kill(self) -> None:
        self._dead = True
        if self._process.is_alive():
            self._process.kill()
        self._process.join(timeout=5.0)


# --- the worker process -------------------------------------------------------------------
class _Outbox:
    """The worker's side: what the loop reports, kept in order until the next batch. The
    loop thread only puts a tuple or a model in a queue; the batch is made by the pusher."""

    def __init__(self) -> None:
        self.items: queue.SimpleQueue[tuple[int, Sample] | Event | TrialEnd] = queue.SimpleQueue()
        self.urgent = threading.Event()

    def append(self, trial_id: int, sample: Sample) -> None:  # the SampleSink of the worker's runtime
        self.items.put((trial_id, sample))

    def event(self, kind: str, payload: dict[str, Any]) -> None:
        self.items.put(Event(event=kind, payload=payload))
        self.urgent.set()

    def trial_end(self, summary: TrialSummary) -> None:
        self.items.put(TrialEnd(summary=summary))
        self.urgent.set()

    def batch(self, status: dict[str, Any]) -> Batch:
        """Everything queued so far, with ``status``."""
        out = []
        while True:
            try:
                out.append(self.items.get_nowait())
            except queue.Empty:
                return Batch(items=out, status=status)


def worker_main(conn: Connection, config: RuntimeConfig, name: str, preload_maps: list[str]) -> None:
    """The worker process: one :class:`SessionRuntime`, driven by the server's messages."""
    outbox = _Outbox()
    send_lock = threading.Lock()

    def send(message: FromWorker) -> None:
        with send_lock:
            conn.send(message)

    try:
        controllers = ControllerFactory(compiled_maps=config.compiled_maps)
        for path in preload_maps:
            controllers.load(path)
        runtime = SessionRuntime(sink=outbox, on_event=outbox.event, on_trial_end=outbox.trial_end,
                                 config=config, name=name, controllers=controllers)
    except BaseException as exc:  # noqa: BLE001 - told to the server, which raises it
        conn.send(Failed(reason=f"{type(exc).__name__}: {exc}",
                         robot_unavailable=isinstance(exc, RobotUnavailableError)))
        return
    freeze_long_lived()  # the world, viewer and maps live as long as the worker (app.live.heap)
    return_freed_memory()  # what compiling the model and its meshes freed (about 70 MB) to the kernel
    send(Ready(port=runtime.port))
    stop = threading.Event()

    def push() -> None:
        while not stop.is_set():
            outbox.urgent.wait(BATCH_PERIOD_S)
            outbox.urgent.clear()
            batch = outbox.batch(runtime.status())  # outside the try: a bad item is a bug, and loud
            try:
                send(batch)
            except (OSError, ValueError):  # the server is gone; the main thread sees it too
                return

    pusher = threading.Thread(target=push, name="live-outbox", daemon=True)
    pusher.start()
    if config.realtime_priority is not None:  # this thread hands the input to the loop
        realtime_here(config.realtime_priority, f"the input reader of live session {name}")
    try:
        while True:
            try:
                message = conn.recv()
            except (EOFError, OSError):  # the server is gone
                break
            if isinstance(message, Close):
                break
            if isinstance(message, INPUT_UPDATES):
                message.apply_to(runtime.input)
            elif isinstance(message, Request | StartTrial):
                _answer(runtime, send, message)
    finally:
        runtime.close()
        stop.set()
        pusher.join(timeout=5.0)
        batch = outbox.batch(runtime.status())
        try:
            send(batch)
        except (OSError, ValueError):
            pass
        conn.close()


def _answer(runtime: SessionRuntime, send: Callable[[FromWorker], None], request: Request | StartTrial) -> None:
    """Run one request; its reply is sent when the loop has done it."""
    def reply(error: BaseException | None, value: Any = None) -> None:
        try:
            send(Reply(rid=request.rid, error=error, value=value))
        except (OSError, ValueError):
            pass

    try:
        if isinstance(request, StartTrial):
            future = runtime.start_trial(request.trial_id, request.duration_s, request.condition, request.clock)
        elif request.command == "stats":  # read-only: answered at once
            reply(None, runtime.stats())
            return
        elif request.command == "joint_positions":
            reply(None, runtime.joint_positions())
            return
        else:
            future = (runtime.mark(request.argument or "") if request.command == "mark" else
                      {"pause": runtime.pause, "resume": runtime.resume, "abort": runtime.abort,
                       "recover": runtime.recover}[request.command]())
    except Exception as exc:  # noqa: BLE001 - goes back to the caller's future
        reply(exc)
        return
    future.add_done_callback(lambda f: reply(f.exception()))
