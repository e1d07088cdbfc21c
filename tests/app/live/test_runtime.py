"""A live session on a real world and a real viser server, driven as the participant's page
drives it: trials start, run on the server's clock and end by themselves; the stick moves
the arm, and stale, hidden or invalid input does not; events and samples arrive."""

from __future__ import annotations

import json
import time
from concurrent.futures import Future

import numpy as np
import pytest

from app.live import Condition, RuntimeConfig, SessionRuntime, TrialError
from app.live.errors import ConditionError, SessionClosedError
from app.sim.scene import SceneConfig
from app.sim.world import World
from tests.app.live.conftest import EventLog, StickFeeder, ee_positions, input_frame, wait_until

STILL_M = 0.001  # the arm "holds still": the end effector moves less than this [m]
SETTLE_S = 0.35  # after a stop, the arm reaches its held targets (position servo lag) within this [s]


@pytest.fixture
def channel(rt):
    """The participant page's input connection, closed (stick centred) after the test."""
    page = rt.open_input()
    yield page
    page.close()


def start(runtime: SessionRuntime, trial_id: int, duration_s: float = 30.0,
          condition: Condition = Condition.mode_switching()) -> None:
    runtime.start_trial(trial_id, duration_s, condition).result(timeout=2)


def moved(samples) -> float:
    """How far the end effector got from the first of these samples [m]."""
    p = ee_positions(samples)
    return float(np.linalg.norm(p - p[0], axis=1).max()) if len(p) else 0.0


def test_start_resets_the_scene_and_starts_the_server_clock(rt, live):
    _, _, log = live
    start(rt, 1, duration_s=20)
    status = rt.status()
    assert status["running"] and not status["paused"] and status["mode"] == "translate XY"
    assert 19.9 < status["t_left"] <= 20.0
    assert status["subtasks"] == {"grab": None, "pour": None, "dispose": None}
    assert log.of("trial_start") == [{"trial_id": 1, "duration_s": 20.0, "waits_for_page": False}]
    assert rt.world.time < 0.1  # the scene was reset within a control step
    assert rt.status_message()["type"] == "status"


def test_the_stick_moves_the_end_effector_and_a_centred_stick_holds_it(rt, channel, live):
    _, sink, _ = live
    start(rt, 2)
    with StickFeeder(channel, lambda t: (1.0, 0.0)):  # translate XY: +x in the world
        time.sleep(0.5)
    pushed = sink.of_trial(2)
    dx = pushed[-1].ee_pos[0] - pushed[0].ee_pos[0]
    assert dx > 0.03  # about 0.15 m/s at full deflection
    with StickFeeder(channel, lambda t: (0.0, 0.0)):
        time.sleep(SETTLE_S)
        n = len(sink.samples)
        time.sleep(0.4)
    assert moved(sink.of_trial(2)[n:]) < STILL_M


def test_stale_input_stops_the_robot(rt, channel, live):
    _, sink, _ = live
    start(rt, 3)
    channel.receive(input_frame(1, (1.0, 0.0)))  # one message, then the page falls silent
    time.sleep(0.25 + SETTLE_S + 0.3)
    samples = sink.of_trial(3)
    fresh = [s for s in samples if not s.flags & 4]
    stale = [s for s in samples if s.flags & 4]
    assert moved(fresh) > 0.005  # it moved while the input was fresh (250 ms)
    # 250 ms at 60 Hz is 15 ticks; a loop catching up after a stall of the machine runs a few
    # more in that time (each tick judges the input's age on the clock)
    assert 13 <= len(fresh) <= 24
    assert all(s.stick[0] == 0.0 and not np.any(s.qd_cmd) for s in stale)  # stopped at once
    late = [s for s in stale if s.t > fresh[-1].t + SETTLE_S]
    assert len(late) > 10 and moved(late) < STILL_M, "the arm still moved after the input went stale"


def test_a_hidden_page_counts_as_a_centred_stick(rt, channel, live):
    _, sink, _ = live
    start(rt, 4)
    with StickFeeder(channel, lambda t: (1.0, 0.0)):
        time.sleep(0.3)
        channel.receive(json.dumps({"type": "visibility", "hidden": True}))
        time.sleep(SETTLE_S)
        n = len(sink.samples)
        time.sleep(0.3)
        hidden = sink.of_trial(4)[n:]
        channel.receive(json.dumps({"type": "visibility", "hidden": False}))
    assert hidden and all(s.flags & 4 and s.stick[0] == 0.0 for s in hidden)
    assert moved(hidden) < STILL_M


def test_invalid_input_never_moves_the_robot(rt, channel, live):
    _, sink, log = live
    start(rt, 5)
    bad = input_frame(1, (1.0, 0.0)).replace('"axes": [1.0', '"axes": [Infinity')
    end = time.monotonic() + 0.5
    while time.monotonic() < end:
        assert channel.receive(bad)[0]["code"] == "bad_json"
        time.sleep(1 / 60)
    samples = sink.of_trial(5)
    assert len(samples) > 20 and moved(samples) < STILL_M
    assert all(s.stick[0] == 0.0 and s.flags & 4 for s in samples)
    (event,) = log.of("input_error")  # one event a second at most, however much garbage arrives
    assert event == {"code": "bad_json", "message": "Infinity is not allowed: numbers must be finite",
                     "suppressed": 0}
    # a refused message centres a held stick at once, without waiting for it to go stale
    with StickFeeder(channel, lambda t: (1.0, 0.0)):
        time.sleep(0.3)
    channel.receive(input_frame(10 ** 6, (1.0, "far")))
    n = len(sink.samples)
    time.sleep(0.1)
    assert all(s.stick[0] == 0.0 for s in sink.of_trial(5)[n + 1:])
    assert rt.stats()["input_refused"] >= 20


def test_the_trial_ends_by_itself_and_the_robot_stops(rt, channel, live):
    _, sink, log = live
    skipped = rt.stats()["skipped"]
    with StickFeeder(channel, lambda t: (1.0, 0.0)):  # the participant keeps pushing
        began = time.monotonic()
        start(rt, 6, duration_s=1.0)
        summary = log.wait_summary(timeout=3)
        ended = time.monotonic()
        after = rt.world.ee_pose()[0]
        time.sleep(0.3)
        still = rt.world.ee_pose()[0]
    assert 0.95 < ended - began < 1.25
    assert summary.trial_id == 6 and summary.reason == "completed"
    assert summary.elapsed_s == pytest.approx(1.0, abs=0.04)
    assert summary.resets == 0 and summary.gripper_toggles == 0
    assert summary.subtasks == {"grab": None, "pour": None, "dispose": None}
    assert log.of("trial_end")[0]["reason"] == "completed"
    assert np.linalg.norm(still - after) < 1e-9  # held: the world waits for the next trial
    status = rt.status()
    assert not status["running"] and status["t_left"] is None and status["mode"] is None
    # samples: one per control step, about 60 per second of trial (less the control steps the
    # loop gave up when it fell more than 5 periods behind: a busy or stalled machine)
    samples = sink.of_trial(6)
    given_up = rt.stats()["skipped"] - skipped
    assert summary.samples == len(samples) and 57 <= len(samples) + given_up <= 63 and len(samples) > 45
    t = np.array([s.t for s in samples])
    assert np.median(np.diff(t)) == pytest.approx(1 / 60, rel=0.1) and t[0] < 0.02
    s = samples[10]
    assert {k: np.shape(v) for k, v in s._asdict().items()} == {
        "t": (), "stick": (2,), "buttons": (), "q": (7,), "qd_cmd": (7,),
        "ee_pos": (3,), "ee_quat": (4,), "cup_pos": (3,), "cup_quat": (4,), "flags": (), "gripper_m": ()}
    assert s.stick[0] == 1.0 and np.abs(s.qd_cmd).max() > 0
    assert np.linalg.norm(s.ee_quat) == pytest.approx(1.0)


def test_buttons_toggle_the_gripper_reset_the_arm_and_switch_the_mode(rt, channel, live):
    _, sink, log = live
    start(rt, 7)
    with StickFeeder(channel, lambda t: (0.0, 1.0)) as page:
        time.sleep(0.3)
        page.buttons["gripper"] = 1
        assert log.wait_for("gripper")[0]["closed"] is True
        page.buttons["mode"] = 1
        assert log.wait_for("mode")[0]["mode"] == "translate XZ"
        page.buttons["reset"] = 1
        assert log.wait_for("reset")[0]["count"] == 1
        time.sleep(0.1)
        page.buttons["gripper"] = 2
        log.wait_for("gripper", 2)
        assert rt.status()["mode"] == "translate XZ"
        time.sleep(0.05)  # the sample of that control step
    samples = sink.of_trial(7)
    assert sum(bool(s.buttons & 1) for s in samples) == 2 and sum(bool(s.buttons & 2) for s in samples) == 1
    assert any(s.flags & 1 for s in samples)  # the arm was resetting
    assert any(s.flags & 2 for s in samples) and not samples[-1].flags & 2  # closed, then open again
    rt.abort().result(2)
    summary = log.wait_summary()
    assert (summary.reason, summary.resets, summary.gripper_toggles, summary.mode_switches) == ("aborted", 1, 2, 1)


def test_pause_holds_the_robot_and_the_timer(rt, channel, live):
    _, sink, log = live
    start(rt, 8, duration_s=10)
    with StickFeeder(channel, lambda t: (1.0, 0.0)):
        time.sleep(0.2)
        rt.pause().result(2)
        left, n = rt.status()["t_left"], len(sink.samples)
        pose = rt.world.ee_pose()[0]
        time.sleep(0.4)
        status = rt.status()
        assert status["paused"] and status["t_left"] == left  # the clock stopped
        assert len(sink.samples) == n and np.linalg.norm(rt.world.ee_pose()[0] - pose) < 1e-9
        rt.resume().result(2)
        time.sleep(0.2)
    assert rt.status()["t_left"] < left and len(sink.samples) > n + 8
    assert [k for k in log.kinds() if k in ("pause", "resume")] == ["pause", "resume"]
    with pytest.raises(TrialError, match="the trial is not paused"):
        rt.resume().result(2)
    with pytest.raises(TrialError, match="trial 8 is still running"):
        start(rt, 9)
    rt.abort().result(2)
    assert log.wait_summary().reason == "aborted"
    with pytest.raises(TrialError, match="cannot pause: no trial is running"):
        rt.pause().result(2)


def test_bad_conditions_and_durations_are_refused_before_anything_runs(rt, tmp_path):
    with pytest.raises(ConditionError, match="needs map_path"):
        rt.start_trial(1, 10, Condition("action_map"))
    with pytest.raises(ConditionError, match="cannot load the action map in"):
        rt.start_trial(1, 10, Condition.action_map_at(tmp_path / "nowhere"))
    with pytest.raises(ValueError, match="duration_s must be a positive number of seconds"):
        rt.start_trial(1, float("nan"), Condition.mode_switching())
    assert not rt.status()["running"]


def test_ping_round_trips_show_as_latency(rt, channel):
    assert channel.receive('{"type": "ping", "t": 5.0, "rtt_ms": 42.0}') == [{"type": "pong", "t": 5.0}]
    wait_until(lambda: rt.status()["latency_ms"] == 42.0, 1, "latency in the status")


def test_the_loop_holds_its_rate(rt):
    wait_until(lambda: rt.stats()["ticks"] > 120, 10, "two seconds of the loop")  # also when run alone
    stats = rt.stats()
    assert stats["period_ms"] == pytest.approx(1000 / 60)
    # 60 Hz over the fixture's few seconds, less what a shared machine steals: one VM stall
    # of a few hundred ms moves it below 50 (the worker's test saw 48 Hz in CI)
    assert 45 < stats["rate_hz"] < 62
    assert stats["tick_p50_ms"] < stats["period_ms"] and stats["loop_errors"] == {}


class Broken:
    """A sink and event callback that always fail, and a map whose output is NaN."""

    seconds_per_step = 0.05
    state_dim = 7

    def append(self, trial_id, sample):
        raise OSError("disk full")

    def on_event(self, kind, payload):
        raise RuntimeError("callback bug")

    def latent_from_stick(self, stick):
        return stick

    def __call__(self, x, a):
        return np.full((len(x), 7), np.nan)


def test_failures_inside_the_loop_are_logged_and_the_loop_keeps_running():
    broken, log = Broken(), EventLog()
    with SessionRuntime(sink=broken, on_event=broken.on_event, on_trial_end=log.on_trial_end,
                        config=RuntimeConfig(error_log_every=10 ** 6)) as runtime:
        runtime.start_trial(1, 0.5, Condition("action_map", action_map=broken)).result(2)
        channel = runtime.open_input()
        home = runtime.world.ee_pose()[0]
        with StickFeeder(channel, lambda t: (1.0, 0.0)):
            summary = log.wait_summary(3)
        assert summary.reason == "completed" and summary.samples > 25
        assert np.linalg.norm(runtime.world.ee_pose()[0] - home) < STILL_M  # NaN velocities never reached the arm
        errors = runtime.stats()["loop_errors"]
        assert errors["sink"] == summary.samples and errors["world"] == summary.samples and errors["on_event"] >= 2
        ticks = runtime.stats()["ticks"]
        time.sleep(0.1)
        assert runtime.stats()["ticks"] > ticks  # still running
    with pytest.raises(SessionClosedError):
        runtime.open_input()
    assert runtime.pause().exception(0) is not None


def test_subtask_events_arrive_with_their_trial_time():
    # a scene whose cup starts inside the green bin, untouched: the dispose subtask holds at once
    base = SceneConfig()
    scene = SceneConfig(box_pos=base.bin_pos, box_size=(0.04, 0.04, 0.03), n_spheres=4)
    log = EventLog()
    with SessionRuntime(world=World(scene), on_event=log.on_event, on_trial_end=log.on_trial_end) as runtime:
        runtime.start_trial(3, 0.3, Condition.mode_switching()).result(2)
        (event,) = log.wait_for("subtask")
        assert event["name"] == "dispose" and 0.0 <= event["t"] < 0.05
        wait_until(lambda: runtime.status()["subtasks"]["dispose"] is not None, 1, "the subtask in the status")
        summary = log.wait_summary(2)
    assert summary.subtasks["dispose"] == event["t"] and summary.subtasks["grab"] is None
    assert isinstance(runtime.abort(), Future)
