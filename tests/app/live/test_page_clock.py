"""The fair clock: a trial's clock waits for the participant's page (the view shown, a
controller working) and pauses while the page is away, on a real runtime; paused and
waiting times are kept apart from the active time, and a slow page is reported."""

from __future__ import annotations

import json
import time

import pytest

from app.live import Condition
from app.live.input import PageMessage
from app.live.page_health import MIN_SAMPLES, PageHealth
from app.live.trial import ClockPolicy, TrialClock
from tests.app.live.conftest import StickFeeder, wait_until

FAIR = ClockPolicy(wait_for_page=True, pause_when_page_away=True)


def page(view: bool = True, kind: str = "gamepad", fps: float | None = 30.0) -> str:
    return json.dumps({"type": "page", "view": view, "input": kind, "render_fps": fps})


def test_the_clock_waits_for_a_page_that_shows_the_view_and_has_a_controller(rt, live):
    _, sink, log = live
    channel = rt.open_input()
    try:
        rt.start_trial(1, 10.0, Condition.mode_switching(), FAIR).result(2)
        with StickFeeder(channel, lambda t: (1.0, 0.0)) as feeder:
            feeder.buttons["gripper"] = 1  # a press while waiting: dropped, the gripper stays open
            time.sleep(0.4)
            assert rt.status()["clock"] == "waiting" and rt.status()["t_left"] == 10.0
            channel.receive(page(view=False))  # the view is still loading
            time.sleep(0.3)
            channel.receive(page(kind="none"))  # the view is there, no controller yet
            time.sleep(0.3)
            assert rt.status()["clock"] == "waiting" and not sink.of_trial(1)
            assert not rt.world.gripper_closed
            channel.receive(page())
            wait_until(lambda: rt.status()["clock"] == "running", 2, "the clock to start")
            time.sleep(0.5)
        assert rt.status()["t_left"] < 9.7
        (started,) = log.of("clock_start")
        assert 0.9 < started["waited_s"] < 3.0
        assert sink.of_trial(1) and sink.of_trial(1)[0].t < 0.1  # samples start with the clock
        assert not rt.world.gripper_closed
    finally:
        channel.close()
    rt.abort().result(2)
    summary = log.wait_summary()
    assert summary.waited_s == pytest.approx(started["waited_s"], abs=1e-3) and summary.paused_s == 0.0


HIDDEN, VISIBLE = (json.dumps({"type": "visibility", "hidden": hidden}) for hidden in (True, False))
#: how the page goes away (None: its socket closes), and what it says first when it is back
AWAY = {"hidden": (HIDDEN, VISIBLE), "no_view": (page(view=False), None), "pad_lost": (page(kind="none"), None),
        "closed": (None, VISIBLE)}


@pytest.mark.parametrize("away", sorted(AWAY))
def test_the_clock_pauses_while_the_page_is_away_and_goes_on_when_it_is_back(rt, live, away):
    _, sink, log = live
    channel = rt.open_input()
    channel.receive(page())
    rt.start_trial(2, 20.0, Condition.mode_switching(), FAIR).result(2)
    with StickFeeder(channel, lambda t: (1.0, 0.0)):
        wait_until(lambda: rt.status()["clock"] == "running", 2, "the clock to start")
        time.sleep(0.3)
        leave, back = AWAY[away]
        if leave is None:
            channel.close()  # the page is gone (the feeder stops with it)
        else:
            channel.receive(leave)
        wait_until(lambda: rt.status()["clock"] == "page_away", 2, "the pause")
        left, n = rt.status()["t_left"], len(sink.of_trial(2))
        time.sleep(0.8)
        assert rt.status()["clock"] == "page_away" and rt.status()["t_left"] == left
        assert len(sink.of_trial(2)) <= n + 1  # the robot holds: no steps, no samples
    if away == "closed":  # a new page (a reload): it says it is visible, with its view and pad
        channel = rt.open_input()
    if back is not None:
        channel.receive(back)
    with StickFeeder(channel, lambda t: (0.0, 0.0)):
        channel.receive(page())
        wait_until(lambda: rt.status()["clock"] == "running", 2, "the clock to go on")
        time.sleep(0.3)
    assert rt.status()["t_left"] < left
    channel.close()
    rt.abort().result(2)
    summary = log.wait_summary()
    pauses = [p for p in log.of("pause") if p["reason"] == "page"]
    resumes = [p for p in log.of("resume") if p["reason"] == "page"]
    assert len(pauses) == 1 and len(resumes) == 1
    assert 0.8 < resumes[0]["paused_s"] < 3.0 and summary.paused_s == pytest.approx(resumes[0]["paused_s"], abs=0.05)
    assert summary.elapsed_s + summary.paused_s < summary.duration_s
    assert pauses[0]["page"]["connected"] == (away != "closed")


def test_the_experimenter_pause_and_a_page_away_are_two_holds(rt, live):
    _, _, log = live
    channel = rt.open_input()
    channel.receive(page())
    rt.start_trial(3, 20.0, Condition.mode_switching(), FAIR).result(2)
    with StickFeeder(channel, lambda t: (0.0, 0.0)):
        wait_until(lambda: rt.status()["clock"] == "running", 2, "the clock to start")
        rt.pause().result(2)
        assert rt.status()["clock"] == "paused" and rt.status()["paused"]
        channel.receive(page(view=False))
        time.sleep(0.2)
        rt.resume().result(2)  # the experimenter lets go; the page is still away
        time.sleep(0.2)
        assert rt.status()["clock"] == "page_away" and not rt.status()["paused"]
        channel.receive(page())
        wait_until(lambda: rt.status()["clock"] == "running", 2, "the clock to go on")
    channel.close()
    assert [(k, p["reason"]) for k, p, _ in log.events if k in ("pause", "resume")] == [
        ("pause", "experimenter"), ("pause", "page"), ("resume", "experimenter"), ("resume", "page")]


def test_without_the_rule_the_clock_runs_at_once_and_through_a_page_away(rt, live):
    _, _, log = live
    rt.start_trial(4, 20.0, Condition.mode_switching()).result(2)  # a runtime's default: no page rules
    time.sleep(0.3)
    assert rt.status()["clock"] == "running" and rt.status()["t_left"] < 19.8
    assert not log.of("clock_start")


def test_the_clock_holds_and_releases_by_reason():
    clock = TrialClock(10.0, start=100.0, waiting=True)
    assert clock.paused and not clock.started and clock.elapsed(105.0) == 0.0 and clock.waited(105.0) == 5.0
    clock.begin(106.0)
    assert clock.waited_s == 6.0 and clock.elapsed(108.0) == 2.0
    assert clock.hold("page", 108.0) and not clock.hold("page", 108.5)
    assert clock.hold("experimenter", 109.0)
    assert clock.release("page", 110.0) and clock.paused  # the experimenter still holds it
    assert clock.elapsed(111.0) == 2.0 and clock.paused_s(111.0) == 3.0
    assert clock.release("experimenter", 112.0) and not clock.release("experimenter", 112.0)
    assert clock.elapsed(113.0) == 3.0 and clock.paused_s(113.0) == 4.0 and clock.holds == frozenset()


def test_a_slow_page_and_stale_input_are_warned_once_per_crossing():
    health = PageHealth(window_ticks=600, repeat_s=30.0)
    slow = PageMessage(view=True, input="gamepad", render_fps=12.0)
    events = health.page(slow, 0.0, running=True) + health.page(slow, 1.0, running=True)
    assert events == [("page_warning", {"kind": "render_fps", "value": 12.0, "limit": 20.0})]
    assert health.warnings() == ["render_fps"]
    for i in range(MIN_SAMPLES):
        health.sample(i % 10 == 0)  # 10% stale
    events = health.page(PageMessage(view=True, input="gamepad", render_fps=50.0), 2.0, running=True)
    assert events == [("page_warning", {"kind": "stale_input", "value": 0.1, "limit": 0.05})]
    assert health.stats()["stale_share"] == 0.1 and health.warnings() == ["stale_input"]
    assert health.page(slow, 3.0, running=True) == []  # within repeat_s of the last render warning
    health.trial_started()
    assert health.stale_share is None and health.page(None, 4.0, running=False) == []


def test_a_protocol_that_needs_no_view_starts_the_clock_on_input_alone(rt, live):
    _, _, log = live
    channel = rt.open_input()
    channel.receive(page(view=False, kind="none"))
    rt.start_trial(5, 20.0, Condition.mode_switching(), ClockPolicy(True, True, page_needs=("input",))).result(2)
    with StickFeeder(channel, lambda t: (0.0, 0.0)):
        time.sleep(0.3)
        assert rt.status()["clock"] == "waiting"
        channel.receive(page(view=False, kind="keyboard"))
        wait_until(lambda: rt.status()["clock"] == "running", 2, "the clock to start")
    channel.close()


def test_the_clock_rules_of_a_protocol_file():
    from study_protocol import ClockRules, ProtocolError, load_protocol, parse_protocol

    assert load_protocol("default").clock == ClockRules(wait_for_page=True, pause_when_page_away=True,
                                                        page_needs=("view", "input"))
    text = load_protocol_text("short").replace("questionnaires:",
                                               "clock: {page_needs: [input, input]}\nquestionnaires:")
    with pytest.raises(ProtocolError, match="page_needs"):
        parse_protocol(text)
    text = load_protocol_text("short").replace("questionnaires:", "clock: {page_needs: [sound]}\nquestionnaires:")
    with pytest.raises(ProtocolError, match="page_needs"):
        parse_protocol(text)


def load_protocol_text(name: str) -> str:
    from app.services.protocols import protocol_text

    return protocol_text(name)[1]


def test_the_press_that_wakes_a_pad_is_not_a_command(rt, live):
    """A browser reports a pad only after a press: that press, arriving with the page's
    report that makes it ready, starts the clock and does not toggle the gripper."""
    from tests.app.live.conftest import input_frame

    channel = rt.open_input()
    channel.receive(page(kind="none"))
    rt.start_trial(6, 20.0, Condition.mode_switching(), FAIR).result(2)
    time.sleep(0.2)
    channel.receive(input_frame(1, (0.0, 0.0), gripper=0))
    time.sleep(0.1)
    channel.receive(input_frame(2, (0.0, 0.0), gripper=1))  # the press ...
    channel.receive(page())  # ... and the report it makes, in one tick
    wait_until(lambda: rt.status()["clock"] == "running", 2, "the clock to start")
    time.sleep(0.2)
    assert not rt.world.gripper_closed
    channel.receive(input_frame(3, (0.0, 0.0), gripper=2))  # a press once the clock runs counts
    wait_until(lambda: rt.world.gripper_closed, 2, "the gripper to close")
    channel.close()
