"""A live session on a real world and a real viser server, driven as the participant's page
drives it: trials start, run on the server's clock and end by themselves; the stick moves
the arm, and stale, hidden or invalid input does not; events and samples arrive.

Most tests run the loop on a manual clock (the ``srt`` and ``page`` fixtures): each
``step`` is one control tick 1/60 s later, so times and counts are exact. The tests
marked slow run the real 60 Hz loop thread."""

from __future__ import annotations

import json
import time
from concurrent.futures import Future

import numpy as np
import pytest

from app.live import Condition, RuntimeConfig, SessionRuntime, TrialError
from app.live.clock import ManualClock
from app.live.errors import ConditionError, SessionClosedError
from app.sim.scene import SceneConfig
from app.sim.world import World
from tests.app.live.conftest import EventLog, ListSink, SteppedPage, StickFeeder, ee_positions, input_frame, wait_until

STILL_M = 0.001  # the arm "holds still": the end effector moves less than this [m]
HZ = 60  # control ticks per second
DT = 1 / HZ  # one control tick [s]
SETTLE = 21  # after a stop, the arm reaches its held targets (position servo lag) within this many ticks (0.35 s)
STALE = 15  # ticks of fresh input after the last message: stale_after_s = 0.25 s


def start(runtime: SessionRuntime, trial_id: int, duration_s: float = 30.0,
          condition: Condition = Condition.mode_switching()) -> None:
    """Start a trial on a stepped runtime: the command runs in the next tick."""
    done = runtime.start_trial(trial_id, duration_s, condition)
    runtime.step()
    done.result(0)


def command(runtime: SessionRuntime, done: Future) -> None:
    """Run one tick of a stepped runtime, in which ``done`` (a queued command) is applied;
    raises its error."""
    runtime.step()
    done.result(0)


def moved(samples) -> float:
    """How far the end effector got from the first of these samples [m]."""
    p = ee_positions(samples)
    return float(np.linalg.norm(p - p[0], axis=1).max()) if len(p) else 0.0


def test_start_resets_the_scene_and_starts_the_server_clock(srt, stepped):
    _, _, _, log = stepped
    start(srt, 1, duration_s=20)
    status = srt.status()
    assert status["running"] and not status["paused"] and status["mode"] == "translate XY"
    assert status["t_left"] == 20.0 and status["clock"] == "running"
    assert status["subtasks"] == {"grab": None, "pour": None, "dispose": None}
    assert log.of("trial_start") == [{"trial_id": 1, "duration_s": 20.0, "waits_for_page": False}]
    assert srt.world.time == pytest.approx(srt.world.dt)  # the scene was reset, then one control step
    srt.step(HZ)
    assert srt.status()["t_left"] == 19.0
    assert srt.status_message()["type"] == "status"


def test_the_stick_moves_the_end_effector_and_a_centred_stick_holds_it(srt, page, stepped):
    _, _, sink, _ = stepped
    start(srt, 2)
    page.run(30, (1.0, 0.0))  # translate XY: +x in the world
    pushed = sink.of_trial(2)
    assert len(pushed) == 31
    assert pushed[-1].ee_pos[0] - pushed[0].ee_pos[0] > 0.03  # about 0.15 m/s at full deflection
    page.run(SETTLE)
    n = len(sink.samples)
    page.run(24)
    assert moved(sink.of_trial(2)[n:]) < STILL_M


def test_stale_input_stops_the_robot(srt, page, stepped):
    _, _, sink, _ = stepped
    page.send((1.0, 0.0))  # one message, then the page falls silent
    start(srt, 3)
    page.run(STALE - 1 + SETTLE + 20, stick=None)
    samples = sink.of_trial(3)
    fresh = [s for s in samples if not s.flags & 4]
    stale = [s for s in samples if s.flags & 4]
    assert len(fresh) == STALE and fresh[0].t == 0.0  # 250 ms at 60 Hz: ages 0 to 233 ms
    assert stale[0].t == pytest.approx(STALE * DT) and moved(fresh) > 0.005
    assert all(s.stick[0] == 0.0 and not np.any(s.qd_cmd) for s in stale)  # stopped at once
    late = stale[SETTLE:]
    assert len(late) == 20 and moved(late) < STILL_M, "the arm still moved after the input went stale"


def test_a_hidden_page_counts_as_a_centred_stick(srt, page, stepped):
    _, _, sink, _ = stepped
    start(srt, 4)
    page.run(18, (1.0, 0.0))
    page.channel.receive(json.dumps({"type": "visibility", "hidden": True}))
    page.run(SETTLE, (1.0, 0.0))
    n = len(sink.samples)
    page.run(18, (1.0, 0.0))
    hidden = sink.of_trial(4)[n:]
    page.channel.receive(json.dumps({"type": "visibility", "hidden": False}))
    page.run(1, (1.0, 0.0))
    assert len(hidden) == 18 and all(s.flags & 4 and s.stick[0] == 0.0 for s in hidden)
    assert moved(hidden) < STILL_M
    back = sink.of_trial(4)[-1]
    assert not back.flags & 4 and back.stick[0] == 1.0


def test_invalid_input_never_moves_the_robot(srt, page, stepped):
    _, _, sink, log = stepped
    start(srt, 5)
    bad = input_frame(1, (1.0, 0.0)).replace('"axes": [1.0', '"axes": [Infinity')
    for _ in range(90):  # 1.5 s of garbage, one frame a tick
        assert page.channel.receive(bad)[0]["code"] == "bad_json"
        srt.step()
    samples = sink.of_trial(5)
    assert len(samples) == 91 and moved(samples) < STILL_M
    assert all(s.stick[0] == 0.0 and s.flags & 4 for s in samples)
    # one event a second at most, however much garbage arrives, with the count left unreported
    message = "Infinity is not allowed: numbers must be finite"
    assert log.of("input_error") == [{"code": "bad_json", "message": message, "suppressed": 0},
                                     {"code": "bad_json", "message": message, "suppressed": HZ - 1}]
    # a refused message centres a held stick at once, without waiting for it to go stale
    page.run(18, (1.0, 0.0))
    assert sink.of_trial(5)[-1].stick[0] == 1.0
    page.channel.receive(input_frame(10 ** 6, (1.0, "far")))
    n = len(sink.samples)
    page.run(6, stick=None)
    assert [s.stick[0] for s in sink.of_trial(5)[n - 1:]] == [1.0] + [0.0] * 6
    assert srt.stats()["input_refused"] >= 91


def test_the_trial_ends_by_itself_on_time_and_the_robot_stops(srt, page, stepped):
    _, clock, sink, log = stepped
    began = clock.now()
    page.send((1.0, 0.0))
    start(srt, 6, duration_s=1.0)
    page.run(HZ - 1, (1.0, 0.0))  # the participant keeps pushing
    assert srt.status()["running"] and srt.status()["t_left"] == pytest.approx(DT, abs=1e-3) and not log.summaries
    page.run(1, (1.0, 0.0))  # the tick at 1 s ends it
    (summary,) = log.summaries
    assert clock.now() - began == pytest.approx(1.0 + DT, abs=1e-6)
    assert summary.trial_id == 6 and summary.reason == "completed"
    assert summary.elapsed_s == 1.0 and summary.paused_s == 0.0 and summary.waited_s == 0.0
    assert summary.resets == 0 and summary.gripper_toggles == 0 and summary.stale_samples == 0
    assert summary.subtasks == {"grab": None, "pour": None, "dispose": None}
    assert log.of("trial_end")[0]["reason"] == "completed"
    after = srt.world.ee_pose()[0]
    page.run(18, (1.0, 0.0))
    assert np.linalg.norm(srt.world.ee_pose()[0] - after) < 1e-9  # held: the world waits for the next trial
    status = srt.status()
    assert not status["running"] and status["t_left"] is None and status["mode"] is None
    assert status["last_end"] == {"trial_id": 6, "reason": "completed"}
    # one sample per control step: 60 for a second of trial, at 0, 1/60, ..., 59/60 s
    samples = sink.of_trial(6)
    assert summary.samples == len(samples) == HZ
    t = np.array([s.t for s in samples])
    assert t[0] == 0.0 and np.diff(t) == pytest.approx(np.full(HZ - 1, DT), rel=1e-6)
    s = samples[10]
    assert {k: np.shape(v) for k, v in s._asdict().items()} == {
        "t": (), "stick": (2,), "buttons": (), "q": (7,), "qd_cmd": (7,),
        "ee_pos": (3,), "ee_quat": (4,), "cup_pos": (3,), "cup_quat": (4,), "flags": (), "gripper_m": ()}
    assert s.stick[0] == 1.0 and np.abs(s.qd_cmd).max() > 0
    assert np.linalg.norm(s.ee_quat) == pytest.approx(1.0)


def test_the_timing_statistics_count_the_ticks_run(srt):
    before = srt.stats()["ticks"]
    srt.step(HZ * 2)
    stats = srt.stats()
    assert stats["ticks"] == before + 2 * HZ and stats["missed"] == 0 and stats["skipped"] == 0
    assert stats["rate_hz"] == pytest.approx(HZ, rel=1e-6) and stats["period_ms"] == pytest.approx(1000 / HZ)
    assert stats["loop_errors"] == {}


def test_buttons_toggle_the_gripper_reset_the_arm_and_switch_the_mode(srt, page, stepped):
    _, _, sink, log = stepped
    start(srt, 7)
    page.run(18, (0.0, 1.0))
    page.buttons["gripper"] = 1
    page.run(1, (0.0, 1.0))
    assert log.of("gripper") == [{"t": pytest.approx(19 * DT), "closed": True}]
    page.buttons["mode"] = 1
    page.run(1, (0.0, 1.0))
    assert [e["mode"] for e in log.of("mode")] == ["translate XZ"]
    page.buttons["reset"] = 1
    page.run(1, (0.0, 1.0))
    assert [e["count"] for e in log.of("reset")] == [1]
    page.run(6, (0.0, 1.0))
    page.buttons["gripper"] = 2
    page.run(2, (0.0, 1.0))
    assert [e["closed"] for e in log.of("gripper")] == [True, False]
    assert srt.status()["mode"] == "translate XZ"
    samples = sink.of_trial(7)
    assert sum(bool(s.buttons & 1) for s in samples) == 2 and sum(bool(s.buttons & 2) for s in samples) == 1
    assert sum(bool(s.buttons & 4) for s in samples) == 1
    assert any(s.flags & 1 for s in samples)  # the arm was resetting
    assert any(s.flags & 2 for s in samples) and not samples[-1].flags & 2  # closed, then open again
    command(srt, srt.abort())
    (summary,) = log.summaries
    assert (summary.reason, summary.resets, summary.gripper_toggles, summary.mode_switches) == ("aborted", 1, 2, 1)


def test_pause_holds_the_robot_and_the_timer(srt, page, stepped):
    _, _, sink, log = stepped
    start(srt, 8, duration_s=10)
    page.run(12, (1.0, 0.0))
    pause = srt.pause()
    page.run(1, (1.0, 0.0))  # applied in this tick, which does not step the world
    pause.result(0)
    left, n, pose = srt.status()["t_left"], len(sink.samples), srt.world.ee_pose()[0]
    assert left == round(10 - 13 * DT, 3)
    page.run(24, (1.0, 0.0))
    status = srt.status()
    assert status["paused"] and status["clock"] == "paused" and status["t_left"] == left  # the clock stopped
    assert len(sink.samples) == n and np.linalg.norm(srt.world.ee_pose()[0] - pose) < 1e-9
    resume = srt.resume()
    page.run(12, (1.0, 0.0))
    resume.result(0)
    assert srt.status()["t_left"] == round(left - 11 * DT, 3) and len(sink.samples) == n + 12
    assert log.of("pause") == [{"t": pytest.approx(13 * DT), "reason": "experimenter"}]
    assert log.of("resume") == [{"t": pytest.approx(13 * DT), "reason": "experimenter",
                                 "paused_s": round(25 * DT, 4)}]
    with pytest.raises(TrialError, match="the trial is not paused"):
        command(srt, srt.resume())
    with pytest.raises(TrialError, match="trial 8 is still running"):
        start(srt, 9)
    command(srt, srt.abort())
    (summary,) = log.summaries
    assert summary.reason == "aborted" and summary.paused_s == round(25 * DT, 4)
    # active: 13 ticks before the pause, 12 after it, 2 of refused commands; the abort's tick is not stepped
    assert summary.elapsed_s == round(27 * DT, 4) and summary.samples == 27
    with pytest.raises(TrialError, match="cannot pause: no trial is running"):
        command(srt, srt.pause())


def test_bad_conditions_and_durations_are_refused_before_anything_runs(srt, tmp_path):
    with pytest.raises(ConditionError, match="needs map_path"):
        srt.start_trial(1, 10, Condition("action_map"))
    with pytest.raises(ConditionError, match="cannot load the action map in"):
        srt.start_trial(1, 10, Condition.action_map_at(tmp_path / "nowhere"))
    with pytest.raises(ValueError, match="duration_s must be a positive number of seconds"):
        srt.start_trial(1, float("nan"), Condition.mode_switching())
    srt.step()
    assert not srt.status()["running"]


def test_ping_round_trips_show_as_latency(srt, page):
    assert page.channel.receive('{"type": "ping", "t": 5.0, "rtt_ms": 42.0}') == [{"type": "pong", "t": 5.0}]
    srt.step()
    assert srt.status()["latency_ms"] == 42.0


def test_a_runtime_on_its_own_thread_cannot_be_stepped(rt):
    with pytest.raises(RuntimeError, match="needs a ManualClock"):
        rt.step()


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
                        config=RuntimeConfig(error_log_every=10 ** 6), clock=ManualClock()) as runtime:
        start(runtime, 1, 0.5, Condition("action_map", action_map=broken))
        home = runtime.world.ee_pose()[0]
        page = SteppedPage(runtime)
        page.run(HZ // 2, (1.0, 0.0))
        (summary,) = log.summaries
        assert summary.reason == "completed" and summary.samples == HZ // 2
        assert np.linalg.norm(runtime.world.ee_pose()[0] - home) < STILL_M  # NaN velocities never reached the arm
        errors = runtime.stats()["loop_errors"]
        assert errors["sink"] == summary.samples and errors["world"] == summary.samples and errors["on_event"] >= 2
        assert "tick" not in errors  # each failure was caught in its own step
        ticks = runtime.stats()["ticks"]
        runtime.step(3)
        assert runtime.stats()["ticks"] == ticks + 3  # still running
    with pytest.raises(SessionClosedError):
        runtime.open_input()
    with pytest.raises(SessionClosedError):
        runtime.step()
    assert runtime.pause().exception(0) is not None


def test_subtask_events_arrive_with_their_trial_time():
    # a scene whose cup starts inside the green bin, untouched: the dispose subtask holds at once
    base = SceneConfig()
    scene = SceneConfig(box_pos=base.bin_pos, box_size=(0.04, 0.04, 0.03), n_spheres=4)
    log = EventLog()
    with SessionRuntime(world=World(scene), on_event=log.on_event, on_trial_end=log.on_trial_end,
                        clock=ManualClock()) as runtime:
        start(runtime, 3, 0.3)
        ticks = 1
        while not log.of("subtask") and ticks < 3:
            runtime.step()
            ticks += 1
        (event,) = log.of("subtask")
        assert event["name"] == "dispose" and event["t"] == round((ticks - 1) * DT, 4)
        assert runtime.status()["subtasks"]["dispose"] == event["t"]
        runtime.step(18 - ticks)
        assert not log.summaries
        runtime.step()  # the tick at 0.3 s
        (summary,) = log.summaries
    assert summary.samples == 18 and summary.subtasks["dispose"] == event["t"] and summary.subtasks["grab"] is None
    assert isinstance(runtime.abort(), Future)


# --- the real loop thread at 60 Hz ------------------------------------------------------------
@pytest.mark.slow
def test_the_loop_holds_its_rate(rt):
    wait_until(lambda: rt.stats()["ticks"] > 120, 10, "two seconds of the loop")  # also when run alone
    stats = rt.stats()
    assert stats["period_ms"] == pytest.approx(1000 / 60)
    # 60 Hz over the fixture's few seconds, less what a shared machine steals: one VM stall
    # of a few hundred ms moves it below 50 (the worker's test saw 48 Hz in CI)
    assert 45 < stats["rate_hz"] < 62
    assert stats["tick_p50_ms"] < stats["period_ms"] and stats["loop_errors"] == {}


@pytest.mark.slow
def test_on_the_real_thread_a_trial_runs_about_60_samples_a_second_and_ends_by_itself(rt, live):
    _, sink, log = live
    channel = rt.open_input()
    skipped = rt.stats()["skipped"]
    try:
        with StickFeeder(channel, lambda t: (1.0, 0.0)):  # the participant keeps pushing
            began = time.monotonic()
            rt.start_trial(6, 1.0, Condition.mode_switching()).result(timeout=2)
            summary = log.wait_summary(timeout=3)
            ended = time.monotonic()
    finally:
        channel.close()
    assert 0.95 < ended - began < 1.25
    assert summary.reason == "completed" and summary.elapsed_s == pytest.approx(1.0, abs=0.04)
    # about 60 a second, less the control steps the loop gave up when it fell more than 15
    # periods behind (a busy or stalled machine)
    samples = sink.of_trial(6)
    given_up = rt.stats()["skipped"] - skipped
    assert summary.samples == len(samples) and 57 <= len(samples) + given_up <= 63 and len(samples) > 45
    t = np.array([s.t for s in samples])
    assert np.median(np.diff(t)) == pytest.approx(1 / 60, rel=0.1) and t[0] < 0.02
    assert samples[-1].ee_pos[0] - samples[0].ee_pos[0] > 0.05  # the stick moved the arm


class HeldButtonWorld(World):
    """The simulated world with a real arm's rule: it moves only while the enabling button
    is held (app.robot.franka.FrankaArm applies the same rule to a Franka)."""

    requires_enabling = True
    enabled = False

    def step(self, joint_velocity: np.ndarray) -> None:
        super().step(joint_velocity if self.enabled else np.zeros(7))


def test_a_world_that_needs_the_enabling_button_moves_only_while_it_is_held():
    sink = ListSink()
    with SessionRuntime(world=HeldButtonWorld(), sink=sink, clock=ManualClock()) as runtime:
        channel = runtime.open_input()
        seq = iter(range(1, 10_000))

        def run(ticks: int, enable: bool | None) -> list[bool]:
            held = []
            for _ in range(ticks):
                channel.receive(input_frame(next(seq), (1.0, 0.0), enable=enable))
                runtime.step()
                held.append(runtime.world.enabled)
            return held

        start(runtime, 1)
        assert not any(run(20, None))  # a page without the button: the arm stays
        assert moved(sink.of_trial(1)) < STILL_M
        assert all(run(30, True))
        assert moved(sink.of_trial(1)) > 0.02
        assert not any(run(5, False))
        runtime.step(STALE + 1)  # the page goes silent while the button was held: stale input lets go
        channel.receive(input_frame(next(seq), (1.0, 0.0), enable=True))
        runtime.step()
        assert runtime.world.enabled
        runtime.step(STALE + 1)
        assert not runtime.world.enabled



class RobotLikeArm(HeldButtonWorld):
    """The simulated arm with the rules of a real one the loop relies on (a Franka's, tested
    against franky-sim in tests/app/robot): no simulated scene (no cup, no detectors); a
    trial's reset takes RESET_TICKS steps and moves on only while the enabling button is
    held; ``fault`` is set by the test and cleared by :meth:`recover` if ``recoverable``."""

    simulated_scene = False
    RESET_TICKS = 30

    def __init__(self) -> None:
        super().__init__()
        self.fault: str | None = None
        self.recoverable = True
        self.reset_left = 0

    def reset_scene(self) -> None:
        super().reset_scene()
        self.reset_left = self.RESET_TICKS

    @property
    def is_resetting(self) -> bool:
        return self.reset_left > 0

    def step(self, joint_velocity: np.ndarray) -> None:
        if self.reset_left and self.enabled:
            self.reset_left -= 1
        super().step(np.zeros(7) if self.reset_left else joint_velocity)

    def recover(self) -> bool:
        if self.recoverable:
            self.fault = None
        return self.recoverable


def test_a_real_arms_trial_waits_for_its_reset_is_marked_ends_on_a_fault_and_needs_recovery():
    sink, log, arm = ListSink(), EventLog(), RobotLikeArm()
    with SessionRuntime(world=arm, sink=sink, on_event=log.on_event, clock=ManualClock()) as runtime:
        channel = runtime.open_input()
        seq = iter(range(1, 10_000))

        def run(ticks: int, enable: bool) -> None:
            for _ in range(ticks):
                channel.receive(input_frame(next(seq), (1.0, 0.0), enable=enable))
                runtime.step()

        start(runtime, 1)
        run(10, enable=False)  # the button up: the reset waits, and so does the clock
        status = runtime.status()
        assert status["clock"] == "waiting" and status["waiting_for"] == ["arm"] and status["arm"]["resetting"]
        assert arm.reset_left == RobotLikeArm.RESET_TICKS and not sink.of_trial(1)
        run(RobotLikeArm.RESET_TICKS + 2, enable=True)
        assert runtime.status()["clock"] == "running" and not arm.is_resetting
        run(20, enable=True)
        samples = sink.of_trial(1)
        assert samples and all(x.cup_pos is None and x.cup_quat is None for x in samples)
        assert moved(samples) > 0.005  # the stick moves the arm once the clock runs
        with pytest.raises(TrialError, match="unknown subtask"):
            command(runtime, runtime.mark("lift"))
        command(runtime, runtime.mark("grab"))
        grab = runtime.status()["subtasks"]["grab"]
        assert grab is not None and grab > 0
        assert ("subtask", {"name": "grab", "t": grab, "by": "experimenter", "replaces": None}) in [
            (k, p) for k, p, _ in log.events]

        arm.fault = "ControlException: motion aborted by reflex! [cartesian_reflex]"
        run(1, enable=True)
        status = runtime.status()
        assert not status["running"] and status["arm"]["fault"] == arm.fault
        assert status["last_end"] == {"trial_id": 1, "reason": "aborted", "robot_stopped": True}
        kinds = [(k, p) for k, p, _ in log.events]
        assert ("robot_fault", {"message": arm.fault, "trial_id": 1}) in kinds
        assert [p["reason"] for k, p in kinds if k == "trial_end"] == ["aborted"]
        with pytest.raises(TrialError, match="recover it first"):
            command(runtime, runtime.start_trial(2, 30.0, Condition.mode_switching()))
        arm.recoverable = False
        with pytest.raises(TrialError, match="did not recover"):
            command(runtime, runtime.recover())
        arm.recoverable = True
        command(runtime, runtime.recover())
        runtime.step()
        assert runtime.status()["arm"]["fault"] is None and "robot_recovered" in [k for k, _, _ in log.events]
        with pytest.raises(TrialError, match="no error to recover"):
            command(runtime, runtime.recover())
        start(runtime, 2)  # offered again
        assert runtime.status()["running"]
