"""The fair clock: a trial's clock waits for the participant's page (the view shown, a
controller working) and pauses while the page is away, on a real runtime stepped on a
manual clock (one ``step`` is one control tick, 1/60 s); paused and waiting times are
kept apart from the active time, exactly, and a slow page is reported."""

from __future__ import annotations

import json

import pytest

from app.live import Condition
from app.live.input import PageMessage
from app.live.page_health import MIN_SAMPLES, PageHealth
from app.live.trial import ClockPolicy, TrialClock
from tests.app.live.conftest import SteppedPage, input_frame

FAIR = ClockPolicy(wait_for_page=True, pause_when_page_away=True)
DT = 1 / 60  # one control tick [s]


def page_report(view: bool = True, kind: str = "gamepad", fps: float | None = 30.0) -> str:
    """The page's report of itself, as live-view.js sends it."""
    return json.dumps({"type": "page", "view": view, "input": kind, "render_fps": fps})


def start(runtime, trial_id: int, duration_s: float, policy: ClockPolicy = ClockPolicy()) -> None:
    """Start a trial on the stepped runtime: the command runs in the next tick."""
    done = runtime.start_trial(trial_id, duration_s, Condition.mode_switching(), policy)
    runtime.step()
    done.result(0)


def abort(runtime) -> None:
    done = runtime.abort()
    runtime.step()
    done.result(0)


def test_the_clock_waits_for_a_page_that_shows_the_view_and_has_a_controller(srt, page, stepped):
    _, _, sink, log = stepped
    start(srt, 1, 10.0, FAIR)  # tick 0
    page.buttons["gripper"] = 1  # a press while waiting: dropped, the gripper stays open
    page.run(24, (1.0, 0.0))
    assert srt.status()["clock"] == "waiting" and srt.status()["t_left"] == 10.0
    assert srt.status()["waiting_for"] == ["page"]  # input, but no report of the page yet
    page.channel.receive(page_report(view=False))  # the view is still loading
    page.run(18, (1.0, 0.0))
    assert srt.status()["waiting_for"] == ["view"]
    page.channel.receive(page_report(kind="none"))  # the view is there, no controller yet
    page.run(18, (1.0, 0.0))
    assert srt.status()["clock"] == "waiting" and srt.status()["waiting_for"] == ["input"]
    assert not sink.of_trial(1) and not srt.world.gripper_closed
    page.channel.receive(page_report())
    page.run(1, (1.0, 0.0))  # tick 61: the clock starts
    assert srt.status()["clock"] == "running" and srt.status()["t_left"] == 10.0
    page.run(30, (1.0, 0.0))
    assert srt.status()["t_left"] == 9.5
    assert log.of("clock_start") == [{"waited_s": round(61 * DT, 4)}]
    samples = sink.of_trial(1)
    assert len(samples) == 31 and samples[0].t == 0.0  # samples start with the clock
    assert not srt.world.gripper_closed
    abort(srt)
    (summary,) = log.summaries
    assert summary.waited_s == round(61 * DT, 4) and summary.paused_s == 0.0
    assert summary.elapsed_s == round(31 * DT, 4) and summary.samples == 31


HIDDEN, VISIBLE = (json.dumps({"type": "visibility", "hidden": hidden}) for hidden in (True, False))
#: how the page goes away (None: its socket closes), and what it says first when it is back
AWAY = {"hidden": (HIDDEN, VISIBLE), "no_view": (page_report(view=False), None),
        "pad_lost": (page_report(kind="none"), None),
        "closed": (None, VISIBLE)}


@pytest.mark.parametrize("away", sorted(AWAY))
def test_the_clock_pauses_while_the_page_is_away_and_goes_on_when_it_is_back(srt, page, stepped, away):
    _, _, sink, log = stepped
    page.channel.receive(page_report())
    page.send((1.0, 0.0))
    start(srt, 2, 20.0, FAIR)  # the page is ready: the clock starts in the start's tick
    assert srt.status()["clock"] == "running"
    page.run(18, (1.0, 0.0))
    leave, back = AWAY[away]
    if leave is None:
        page.close()  # the page is gone
    else:
        page.channel.receive(leave)
    srt.step()  # tick 19: held, not stepped
    assert srt.status()["clock"] == "page_away"
    left, n = srt.status()["t_left"], len(sink.of_trial(2))
    assert left == round(20 - 19 * DT, 3) and n == 19
    if leave is None:
        srt.step(48)
        page = SteppedPage(srt)  # a new page (a reload): it says it is visible, with its view and pad
    else:
        page.run(48, (1.0, 0.0))
    assert srt.status()["clock"] == "page_away" and srt.status()["t_left"] == left
    assert len(sink.of_trial(2)) == n  # the robot holds: no steps, no samples
    if back is not None:
        page.channel.receive(back)
    page.channel.receive(page_report())
    page.run(1)  # tick 68: running again, and stepped
    assert srt.status()["clock"] == "running"
    page.run(17)
    assert srt.status()["t_left"] == round(left - 17 * DT, 3)
    page.close()
    abort(srt)
    (summary,) = log.summaries
    pauses = [p for p in log.of("pause") if p["reason"] == "page"]
    resumes = [p for p in log.of("resume") if p["reason"] == "page"]
    assert len(pauses) == 1 and len(resumes) == 1
    assert pauses[0]["t"] == round(19 * DT, 4) and resumes[0]["paused_s"] == round(49 * DT, 4)
    assert summary.paused_s == round(49 * DT, 4) and summary.elapsed_s == round(37 * DT, 4)
    assert summary.samples == 19 + 18
    assert pauses[0]["page"]["connected"] == (away != "closed")


def test_the_experimenter_pause_and_a_page_away_are_two_holds(srt, page, stepped):
    _, _, _, log = stepped
    page.channel.receive(page_report())
    start(srt, 3, 20.0, FAIR)
    assert srt.status()["clock"] == "running"
    pause = srt.pause()
    page.run(1)
    pause.result(0)
    assert srt.status()["clock"] == "paused" and srt.status()["paused"]
    page.channel.receive(page_report(view=False))
    page.run(12)
    resume = srt.resume()  # the experimenter lets go; the page is still away
    page.run(12)
    resume.result(0)
    assert srt.status()["clock"] == "page_away" and not srt.status()["paused"]
    page.channel.receive(page_report())
    page.run(1)
    assert srt.status()["clock"] == "running"
    assert [(k, p["reason"]) for k, p, _ in log.events if k in ("pause", "resume")] == [
        ("pause", "experimenter"), ("pause", "page"), ("resume", "experimenter"), ("resume", "page")]
    abort(srt)
    assert log.summaries[0].paused_s == round(25 * DT, 4)  # held from tick 1 to tick 26, by one reason or both


def test_without_the_rule_the_clock_runs_at_once_and_through_a_page_away(srt, stepped):
    _, _, _, log = stepped
    start(srt, 4, 20.0)  # a runtime's default: no page rules
    srt.step(18)
    assert srt.status()["clock"] == "running" and srt.status()["t_left"] == 19.7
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


def test_a_protocol_that_needs_no_view_starts_the_clock_on_input_alone(srt, page):
    page.channel.receive(page_report(view=False, kind="none"))
    start(srt, 5, 20.0, ClockPolicy(True, True, page_needs=("input",)))
    page.run(18)
    assert srt.status()["clock"] == "waiting" and srt.status()["waiting_for"] == ["input"]
    page.channel.receive(page_report(view=False, kind="keyboard"))
    page.run(1)
    assert srt.status()["clock"] == "running"


def test_the_press_that_wakes_a_pad_is_not_a_command(srt, page):
    """A browser reports a pad only after a press: that press, arriving with the page's
    report that makes it ready, starts the clock and does not toggle the gripper."""
    page.channel.receive(page_report(kind="none"))
    start(srt, 6, 20.0, FAIR)
    srt.step(12)
    page.channel.receive(input_frame(1, (0.0, 0.0), gripper=0))
    srt.step(6)
    page.channel.receive(input_frame(2, (0.0, 0.0), gripper=1))  # the press ...
    page.channel.receive(page_report())  # ... and the report it makes, in one tick
    srt.step()
    assert srt.status()["clock"] == "running"
    srt.step(12)
    assert not srt.world.gripper_closed
    page.channel.receive(input_frame(3, (0.0, 0.0), gripper=2))  # a press once the clock runs counts
    srt.step()
    assert srt.world.gripper_closed
