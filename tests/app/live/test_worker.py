"""A live session in a worker process: the same behaviour as in one process, and a dead
worker is noticed, reported and replaced."""

from __future__ import annotations

import math
import os
import signal
import time

import pytest

from app.live.conditions import Condition
from app.live.errors import ConditionError, SessionClosedError
from app.live.registry import LiveSessions
from app.live.worker import STATS_MAX_AGE_S, WorkerSessionRuntime
from tests.app.live.conftest import EventLog, ListSink, StickFeeder, input_frame, wait_until

MAP = "maps/noah"


@pytest.fixture(scope="module")
def worker():
    """One worker for the module's trials (starting one takes about 2 s)."""
    sink, log = ListSink(), EventLog()
    with WorkerSessionRuntime(sink=sink, on_event=log.on_event, on_trial_end=log.on_trial_end,
                              name="test") as rt:
        rt.test_sink, rt.test_log = sink, log
        yield rt


def test_a_trial_in_a_worker_delivers_its_samples_before_its_end(worker):
    sink, log = worker.test_sink, worker.test_log
    log.clear()
    worker.start_trial(11, 1.5, Condition.action_map_at(MAP)).result(10)
    assert worker.pid != os.getpid()
    channel = worker.open_input()
    with StickFeeder(channel, lambda t: (0.9, 0.0)):
        wait_until(lambda: worker.status()["running"], what="the status to show the trial")
        summary = log.wait_summary(timeout=10)
    channel.close()  # the page is gone: the stick is centred
    assert summary.trial_id == 11 and summary.reason == "completed"
    samples = sink.of_trial(11)
    # all of the trial's samples were in the sink when its end was reported
    assert len(samples) == summary.samples >= 0.8 * 60 * 1.5
    moved = max(abs(s.q - samples[0].q).max() for s in samples)
    assert moved > 0.01  # the stick drove the arm, through the map the worker loaded
    assert log.kinds()[0] == "trial_start" and "trial_end" in log.kinds()
    stats = worker.stats()
    # The rate over a few seconds of a 60 Hz loop: one stall of the VM of a few hundred ms
    # (a CI run saw 48 Hz) moves it this far; `bench live` measures the rate itself.
    assert stats["worker_pid"] == worker.pid and stats["rate_hz"] > 45
    wait_until(lambda: worker.recent_stats().get("ticks", 0) > 0, 5, "the dashboard's copy of the stats")


def test_a_worker_that_drives_a_map_never_loads_torch(worker):
    """The deployment form is NumPy (numba kernels only where asked for): a session's worker
    maps no torch library, which would cost it hundreds of MB (torch is for training), and
    by default no LLVM (numba's, about 70 MB)."""
    log = worker.test_log
    log.clear()
    worker.start_trial(14, 0.5, Condition.action_map_at(MAP)).result(10)
    channel = worker.open_input()
    with StickFeeder(channel, lambda t: (0.5, 0.5)):
        assert log.wait_summary(timeout=10).reason == "completed"
    channel.close()  # the page is gone: the stick is centred for the module's next trial
    mapped = {line.split()[-1] for line in open(f"/proc/{worker.pid}/maps") if "/" in line}
    assert any("mujoco" in path for path in mapped)  # the check reads the worker's libraries
    assert not [path for path in mapped if "torch" in path.lower()]
    assert not [path for path in mapped if "llvmlite" in path or "numba" in path]


def test_bad_input_is_refused_in_the_server_and_never_moves_the_arm(worker):
    sink, log = worker.test_sink, worker.test_log
    log.clear()
    worker.start_trial(12, 1.0, Condition.mode_switching()).result(10)
    channel = worker.open_input()
    replies = []
    for bad in ('{"type": "input", "seq": 1, "axes": [NaN, 0]}', "not json", b"\x00" * 50,
                input_frame(5, axes=("left", 0.0))):
        replies += channel.receive(bad)
    assert len(replies) == 4 and all(r["type"] == "error" for r in replies)
    log.wait_summary(timeout=10)
    samples = sink.of_trial(12)
    assert samples and all(s.stick[0] == 0.0 and s.stick[1] == 0.0 for s in samples)
    assert max(abs(s.q - samples[0].q).max() for s in samples) < 1e-3


def test_commands_and_their_errors_come_back_through_the_future(worker):
    with pytest.raises(Exception, match="no trial is running"):
        worker.pause().result(10)
    with pytest.raises(ConditionError, match="cannot load the action map"):
        worker.start_trial(13, 1.0, Condition.action_map_at("no/such/map")).result(10)
    with pytest.raises(ConditionError, match="map_path"):
        worker.start_trial(13, 1.0, Condition("action_map", action_map=object()))
    with pytest.raises(ValueError):
        worker.start_trial(13, -1.0, Condition.mode_switching())


def test_a_killed_worker_reports_its_trial_aborted_and_the_registry_replaces_it():
    log = EventLog()
    built = []

    def factory(key):
        rt = WorkerSessionRuntime(on_event=log.on_event, on_trial_end=log.on_trial_end, name=key)
        built.append(rt)
        return rt

    sessions = LiveSessions(factory)
    try:
        rt = sessions.get_or_create("k")
        rt.start_trial(21, 60.0, Condition.mode_switching()).result(10)
        with StickFeeder(rt.open_input(), lambda t: (0.5 * math.cos(t), 0.0)) as feeder:
            feeder.buttons["gripper"] = 1
            log.wait_for("gripper")
            os.kill(rt.pid, signal.SIGKILL)
            summary = log.wait_summary(timeout=10)
        assert summary.trial_id == 21 and summary.reason == "aborted" and summary.gripper_toggles == 1
        assert not rt.alive
        with pytest.raises(SessionClosedError):
            rt.pause().result(5)
        with pytest.raises(SessionClosedError):
            rt.open_input()
        fresh = sessions.get_or_create("k")
        assert fresh is not rt and fresh.alive
        fresh.start_trial(22, 5.0, Condition.mode_switching()).result(10)
        wait_until(lambda: fresh.status()["running"], what="the new worker's trial")
    finally:
        sessions.close_all()
    assert all(not r.alive for r in built)
    time.sleep(0.2)
    assert all(r._process.exitcode is not None for r in built)  # no worker left behind


def test_a_hung_worker_never_stalls_the_server_and_is_killed_and_reported(monkeypatch):
    """A worker that stops reading (here: SIGSTOP, a real hang) fills its pipe. The
    server's input calls must still return at once, and the worker is killed after
    HANG_TIMEOUT_S of silence, its trial reported aborted, as a dead one's."""
    from app.live import worker as worker_module

    monkeypatch.setattr(worker_module, "HANG_TIMEOUT_S", 2.0)
    log = EventLog()
    rt = WorkerSessionRuntime(on_event=log.on_event, on_trial_end=log.on_trial_end, name="hang")
    try:
        rt.start_trial(31, 60.0, Condition.mode_switching()).result(10)
        channel = rt.open_input()
        wait_until(lambda: "ticks" in rt.recent_stats(), 5, "the first copy of the stats")
        os.kill(rt.pid, signal.SIGSTOP)
        time.sleep(STATS_MAX_AGE_S + 0.1)
        t0 = time.perf_counter()
        assert rt.recent_stats()["worker_pid"] == rt.pid and rt.recent_stats()["ticks"] > 0
        assert time.perf_counter() - t0 < 0.25  # the dashboard's poll never waits on the worker
        slowest, start = 0.0, time.monotonic()
        for k in range(20_000):  # far beyond the pipe's buffer and the send queue
            t0 = time.perf_counter()
            channel.receive(input_frame(k, axes=(0.5, 0.0)))
            slowest = max(slowest, time.perf_counter() - t0)
            if not rt.alive:
                break
        assert slowest < 0.05, f"an input call waited {slowest * 1e3:.0f} ms on the hung worker"
        assert rt.input_dropped > 0
        with pytest.raises(SessionClosedError, match="not responding|stopped"):
            rt.pause().result(1)
        summary = log.wait_summary(timeout=10)
        assert summary.trial_id == 31 and summary.reason == "aborted"
        assert "worker_lost" in log.kinds()
        wait_until(lambda: not rt.alive, what="the hung worker to be noticed")
        assert time.monotonic() - start < 8.0
    finally:
        rt.close()
    assert rt._process.exitcode is not None  # killed, not left stopped
