"""Fixtures of the live-session tests: an in-memory sample sink, an event log, a stick
feeder that plays the participant's page, a runtime on a manual clock that the tests step
tick by tick, and a real uvicorn server on a free port."""

from __future__ import annotations

import itertools
import json
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
import pytest

from app.live.clock import ManualClock
from app.live.errors import SessionClosedError
from app.live.runtime import SessionRuntime
from app.pilot.page_input import FrameClock
from app.sample import Sample


class ListSink:
    """The trivial sample sink: keeps every (trial_id, sample) in a list."""

    def __init__(self) -> None:
        self.samples: list[tuple[int, Sample]] = []

    def append(self, trial_id: int, sample: Sample) -> None:
        self.samples.append((trial_id, sample))

    def of_trial(self, trial_id: int) -> list[Sample]:
        return [s for t, s in list(self.samples) if t == trial_id]


class EventLog:
    """Records ``on_event`` and ``on_trial_end`` calls with their arrival time [s, monotonic]."""

    def __init__(self) -> None:
        self.events: list[tuple[str, dict[str, Any], float]] = []
        self.summaries: list[Any] = []
        self._changed = threading.Condition()

    def on_event(self, kind: str, payload: dict[str, Any]) -> None:
        with self._changed:
            self.events.append((kind, payload, time.monotonic()))
            self._changed.notify_all()

    def on_trial_end(self, summary: Any) -> None:
        with self._changed:
            self.summaries.append(summary)
            self._changed.notify_all()

    def kinds(self) -> list[str]:
        return [k for k, _, _ in self.events]

    def of(self, kind: str) -> list[dict[str, Any]]:
        return [p for k, p, _ in self.events if k == kind]

    def wait_for(self, kind: str, count: int = 1, timeout: float = 5.0) -> list[dict[str, Any]]:
        with self._changed:
            assert self._changed.wait_for(lambda: len(self.of(kind)) >= count, timeout), \
                f"no {count} {kind!r} event(s) within {timeout} s; got {self.kinds()}"
            return self.of(kind)

    def wait_summary(self, timeout: float = 5.0) -> Any:
        with self._changed:
            assert self._changed.wait_for(lambda: self.summaries, timeout), "the trial did not end"
            return self.summaries[-1]

    def clear(self) -> None:
        with self._changed:
            self.events.clear()
            self.summaries.clear()


def input_frame(seq: int, axes=(0.0, 0.0), gripper: int = 0, reset: int = 0, mode: int = 0,
                t: float = 1000.0, enable: object = None) -> str:
    """A page's input frame, written out by hand: ``axes`` may hold anything (tests send bad
    values that :func:`app.pilot.page_input.input_frame` would not write); ``enable``: None
    leaves the enabling button out, as a page without one does (anything else is sent as
    it is, a bad value too)."""
    frame = {"type": "input", "seq": seq, "t": t, "axes": list(axes),
             "buttons": {"gripper": gripper, "reset": reset, "mode": mode}}
    if enable is not None:
        frame["enable"] = enable
    return json.dumps(frame)


class StickFeeder:
    """Plays the participant's page: an input frame every ``period`` [s] through ``channel``
    with the axes ``stick(elapsed)`` gives; ``buttons`` counters can be changed meanwhile.
    Sequence numbers keep increasing across feeders, so one channel can serve several."""

    _seq = itertools.count(1)

    def __init__(self, channel, stick: Callable[[float], tuple[float, float]], period: float = 1 / 60) -> None:
        self.channel, self.stick, self.period = channel, stick, period
        self.buttons = {"gripper": 0, "reset": 0, "mode": 0}
        self.replies: list[dict[str, Any]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        clock = FrameClock(1.0 / self.period)  # absolute deadlines, as a display's frames
        while not self._stop.is_set():
            try:
                self.replies += self.channel.receive(input_frame(next(self._seq), self.stick(clock.elapsed()),
                                                                 **self.buttons))
            except SessionClosedError:  # the connection closed: a page whose socket is gone sends nothing
                return
            self._stop.wait(clock.wait_s())

    def __enter__(self) -> StickFeeder:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(5)


class SteppedPage:
    """Plays the participant's page on a runtime that the test steps (see
    :class:`~app.live.clock.ManualClock`): before each tick, the input frame the page would
    send at that time; ``buttons`` counters can be changed between ticks."""

    def __init__(self, runtime: SessionRuntime) -> None:
        self.runtime = runtime
        self.channel = runtime.open_input()
        self.buttons = {"gripper": 0, "reset": 0, "mode": 0}
        self._seq = itertools.count(1)

    def send(self, stick: tuple[float, float] = (0.0, 0.0)) -> list[dict[str, Any]]:
        """One input frame now; returns the replies."""
        return self.channel.receive(input_frame(next(self._seq), stick, **self.buttons))

    def run(self, ticks: int, stick: tuple[float, float] | None = (0.0, 0.0)) -> None:
        """``ticks`` control steps, the page sending ``stick`` before each (None: silent)."""
        for _ in range(ticks):
            if stick is not None:
                self.send(stick)
            self.runtime.step()

    def close(self) -> None:
        self.channel.close()


def wait_until(predicate: Callable[[], bool], timeout: float = 5.0, what: str = "condition") -> None:
    end = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < end, f"{what} not reached within {timeout} s"
        time.sleep(0.005)


def ee_positions(samples: list[Sample]) -> np.ndarray:
    """(N, 3) end-effector positions of samples [m]."""
    return np.array([s.ee_pos for s in samples]).reshape(-1, 3)


@contextmanager
def serve(app) -> Iterator[int]:
    """Run ``app`` on a real uvicorn server on a free loopback port; yields the port."""
    import uvicorn

    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=0, log_level="warning", lifespan="off",
                                           ws_per_message_deflate=False))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    wait_until(lambda: server.started, 10, "uvicorn start")
    try:
        yield server.servers[0].sockets[0].getsockname()[1]
    finally:
        server.should_exit = True
        thread.join(10)


@pytest.fixture(scope="session")
def noah_map(synthetic_splits):
    """A briefly trained NOAH map (one epoch on synthetic tuples), deployed."""
    from models.deploy import deploy
    from models.training import TrainConfig, train_ensemble

    return deploy(train_ensemble("noah", [synthetic_splits], [0], TrainConfig(epochs=1), progress=False)[0])


@pytest.fixture(scope="module")
def live():
    """A real runtime shared by a test module, with its sample sink and event log."""
    sink, log = ListSink(), EventLog()
    runtime = SessionRuntime(sink=sink, on_event=log.on_event, on_trial_end=log.on_trial_end, name="test")
    yield runtime, sink, log
    runtime.close()


@pytest.fixture
def rt(live):
    """The module's runtime, its samples and events cleared, no trial left running after the test."""
    runtime, sink, log = live
    sink.samples.clear()
    log.clear()
    yield runtime
    if runtime.status()["running"]:
        runtime.abort().result(2)


@pytest.fixture(scope="module")
def stepped():
    """A real runtime on a manual clock (no loop thread: the test runs its ticks), shared by a
    test module, with its clock, sample sink and event log."""
    clock, sink, log = ManualClock(), ListSink(), EventLog()
    runtime = SessionRuntime(sink=sink, on_event=log.on_event, on_trial_end=log.on_trial_end, name="stepped",
                             clock=clock)
    yield runtime, clock, sink, log
    runtime.close()


@pytest.fixture
def srt(stepped):
    """The module's stepped runtime, its samples and events cleared, no trial left running."""
    runtime, _, sink, log = stepped
    sink.samples.clear()
    log.clear()
    yield runtime
    if runtime.status()["running"]:
        runtime.abort()
        runtime.step()


@pytest.fixture
def page(srt):
    """The participant's page on the stepped runtime, closed (stick centred) after the test."""
    player = SteppedPage(srt)
    yield player
    player.close()
