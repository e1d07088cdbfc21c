"""A whole mode-switching trial at a person's pace, through the participant's real page.

A person with a (virtual) gamepad, looking at the 3-D view and the trial screen, does the
cup task from the start pose: over the cup, down, close the gripper, lift, and then holds
still for more than 20 s with the cup in the closed gripper (zero stick, no presses: a
person thinking), then carries it over the red container, tips it to pour, turns it back,
carries it over the green bin and opens the gripper. Slow moves (half deflection at
most), pauses of 1 to 2 s between the phases, one look at the mode label after each press
of B. The trial must record full success: grab, pour and dispose in that order, and the
hold in the samples (cup steady within 2 mm, the gripper closed).

The view renders (software WebGL; the trial's clock waits for it and for the pad). The
stick follows :class:`~app.pilot.steering.ViaPointSteering` under mode switching, from
what the browser shows: the mode label of the page (``#mode-now``) and the poses of the
view (a second viser client on the participant's view path, as an experimenter's
second view). Its via-points are a person's top grasp (the cup's place read from the
view), and the hand it steers is the point between the fingertips, about which the
modes turn the hand: the pour is a turn of that point, not a move. The person's time is
the trial's: while the page says the clock waits (on a loaded machine the software
renderer may miss frames and the clock pauses), the person waits too, and a press of A
that such a pause swallowed is made again once the fingers show it did nothing.
"""

from __future__ import annotations

import json
import time

import httpx
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from app import storage
from app.db import Database
from app.live.sinks import FLAG_GRIPPER_CLOSED
from app.pilot.page_input import ws_base
from app.pilot.steering import HAND, Command, ViaPoint, ViaPointSteering
from app.pilot.view import SceneWatcher
from app.sim.viewer.wire import PoseTable
from tests.app.faults.conftest import protocol_file
from tests.app.server.conftest import ServerProcess
from tests.frontend.conftest import clock_runs, enrol, participant_context

pytestmark = pytest.mark.slow

TRIAL_S = 150.0  # the run needs 70-100 s of trial time (the hold 23 s of it); the trial runs out its time
HOLD_S = 23.0  # the still hold after the lift [s, wall time]; the samples must show >= 20 s of it
MIN_HOLD_S = 20.0
HOLD_STEADY_MM = 2.0  # cup height range over the hold
DEFLECTION = 0.5  # a person's partial deflection: at most half the stick
PAUSE_S = (1.0, 2.0)  # between phases
STEP_S = 0.04  # the person looks and moves the stick 25 times a second
DEADZONE = 0.15  # the page's radial deadzone (frontend/static/js/gamepad.js)
PAD = {"gripper": 0, "mode": 1}  # A, B
WAKE_BUTTON = 2  # X: mapped to nothing; wakes the pad without a command
GRASP_TIPS = 2 / 3  # fingertips at 2/3 of the cup's height: a top grasp that pours (tests/app/sim/test_grasp_hold.py)

#: what the trial screen shows, read in one call that also sets the stick
PAGE = """([x, y]) => {
    if (x !== null) window.__pad.set({axes: [x, y]});
    const box = document.querySelector('#mode-box');
    const done = {};
    for (const s of ['grab', 'pour', 'dispose'])
        done[s] = document.querySelector(`#subtasks li[data-subtask=${s}].done`) !== null;
    return {mode: box && !box.hidden ? document.querySelector('#mode-now').textContent : null, done,
            trial: document.querySelector('#time-left') !== null,
            held: (() => { const n = document.querySelector('#clock-note'); return n !== null && !n.hidden; })(),
            time_left: (document.querySelector('#time-left') || {}).textContent || null};
}"""


def quat_wxyz(r: Rotation) -> np.ndarray:
    x, y, z, w = r.as_quat()
    return np.array([w, x, y, z])


def rotation(q: np.ndarray) -> Rotation:
    return Rotation.from_quat([q[1], q[2], q[3], q[0]])


def person_points(cup: np.ndarray, hand_quat: np.ndarray, scene, tip_depth: float) -> list[ViaPoint]:
    """A person's top grasp, pour and release, as via-points of the point between the
    fingertips (the start pose's orientation: the fingers point down and close along x)."""
    grasp = np.array([cup[0], cup[1], scene.cup_rest_z + GRASP_TIPS * scene.cup_height + tip_depth])
    above, lifted = grasp + [0, 0, 0.07], grasp + [0, 0, 0.10]
    over = np.array([scene.container_pos[0], scene.container_pos[1] + 0.03, lifted[2]])  # the mouth tips to -y
    # about the pads' axis
    tipped = quat_wxyz(Rotation.from_rotvec([np.radians(120.0), 0.0, 0.0]) * rotation(hand_quat))
    over_bin = np.array([scene.bin_pos[0], scene.bin_pos[1], lifted[2] - 0.04])
    return [ViaPoint(above, False), ViaPoint(grasp, True), ViaPoint(lifted, True),  # close at the grasp
            ViaPoint(over, True), ViaPoint(over, True, tipped), ViaPoint(over, True, np.asarray(hand_quat)),
            ViaPoint(over_bin, False), ViaPoint(over_bin + [0, 0, 0.06], False)]  # open over the bin, then up


LIFTED = 2  # index of the lift's via-point: the hold follows it


def fingertip_view(view: PoseTable, offset: np.ndarray) -> PoseTable:
    """The view with the hand's node at the point between the fingertips (``offset`` (3,) in the hand's frame)."""
    pose = view.pose(HAND)
    if pose is None:
        return view
    positions, orientations = dict(view.positions), dict(view.orientations)
    positions[HAND] = pose[0] + rotation(pose[1]).apply(offset)  # a node of its own, posed in the world
    orientations[HAND] = pose[1]
    return PoseTable(positions, orientations, view.updated)


def finger_gap(view: PoseTable) -> float | None:
    """The distance between the fingers in the view [m]: 0.08 open, about the cup's diameter on it."""
    left, right = view.pose("/world/left_finger"), view.pose("/world/right_finger")
    return None if left is None or right is None else float(np.linalg.norm(left[0] - right[0]))


CLOSED_GAP_M = 0.07


class PersonPace:
    """A person around a steering: half deflection at most, a pause of 1-2 s after each
    via-point (and its gripper press), after a press of B a look at the label until it
    changes, a look at the fingers after a press of A (pressed again if they did not move),
    and after the lift, once the page shows the grab, a still hold of ``hold_s``."""

    def __init__(self, steering: ViaPointSteering, rng: np.random.Generator, hold_s: float = HOLD_S) -> None:
        self.steering, self.rng, self.hold_s = steering, rng, hold_s
        self.index, self.until = 0, 0.0
        self.hold: tuple[float, float] | None = None
        self.mode_before: tuple[str | None, float] | None = None  # (label, look until)
        self.closed, self.check_fingers, self.presses_again = False, False, 0
        self.log: list[tuple[float, str]] = []

    def act(self, t: float, status: dict, view: PoseTable) -> Command:
        if self.mode_before is not None:
            label, until = self.mode_before
            if status.get("mode") == label and t < until:
                return Command()
            self.mode_before = None
        if t < self.until:
            return Command()
        if self.check_fingers:  # after the pause: did the fingers do it? (a press as the clock paused is lost)
            gap = finger_gap(view)
            if gap is not None and (gap < CLOSED_GAP_M) != self.closed:
                self.presses_again += 1
                self.until = t + 1.0
                self.log.append((round(t, 2), f"the fingers did not {'close' if self.closed else 'open'}: A again"))
                return Command((0.0, 0.0), {"gripper": 1})
            self.check_fingers = False
        if self.hold is None and self.steering.index > LIFTED:
            if not status["subtasks"].get("grab"):
                return Command()  # lifted: is the grab shown yet?
            self.hold = (t, t + self.hold_s)
            self.until = self.hold[1]
            self.log.append((round(t, 2), "hold"))
            return Command()
        command = self.steering.act(t, status, view)
        if command.presses.get("gripper"):
            self.closed, self.check_fingers = not self.closed, True
        if command.presses.get("mode"):
            self.mode_before = (status.get("mode"), t + 1.5)
        if self.steering.index != self.index:
            self.index = self.steering.index
            self.until = t + float(self.rng.uniform(*PAUSE_S))
            self.log.append((round(t, 2), f"via-point {self.index} ({status.get('mode')})"))
            return Command((0.0, 0.0), command.presses)
        return Command((float(command.axes[0]) * DEFLECTION, float(command.axes[1]) * DEFLECTION), command.presses)

    def finished(self, view: PoseTable) -> bool:
        """At the last via-point (the hand up over the bin)."""
        pose, last = view.pose(HAND), self.steering.points[-1]
        return (self.steering.index == len(self.steering.points) - 1 and pose is not None
                and float(np.linalg.norm(pose[0] - last.hand)) < 0.01)


def raw_pad_axes(axes: tuple[float, float]) -> list[float]:
    """The Gamepad API's raw axes whose reading on the page (radial deadzone, up is -y) is ``axes``."""
    a = np.asarray(axes, dtype=np.float64)
    m = float(np.linalg.norm(a))
    if m < 1e-3:
        return [0.0, 0.0]
    raw = a / m * (DEADZONE + (1 - DEADZONE) * min(m, 1.0))
    return [round(float(raw[0]), 4), round(float(-raw[1]), 4)]


def press(page, button: int) -> None:
    page.evaluate(f"window.__pad.set({{axes: [0, 0], buttons: {{{button}: true}}}})")
    page.wait_for_timeout(100)
    page.evaluate(f"window.__pad.set({{buttons: {{{button}: false}}}})")
    page.wait_for_timeout(60)


def longest_still_run(rows: list, start_t: float, end_t: float) -> list:
    """The longest run of consecutive samples in (start_t, end_t) with a centred stick, no
    press and the gripper closed."""
    best: list = []
    run: list = []
    last_seq = None
    for r in rows:
        still = (start_t < r["t"] < end_t and r["stick_x"] == 0 and r["stick_y"] == 0 and r["buttons"] == 0
                 and r["flags"] & FLAG_GRIPPER_CLOSED)
        if still and (last_seq is None or r["seq"] == last_seq + 1):
            run.append(r)
        else:
            run = [r] if still else []
        last_seq = r["seq"]
        if len(run) > len(best):
            best = list(run)
    return best


def test_A_PERSON_AT_A_PERSONS_PACE_grabs_holds_20s_pours_and_disposes_under_mode_switching(
        browser, tmp_path, artifacts):
    from app.sim.world import World
    from tests.app.sim.test_grasp_hold import fingertip_depth

    world = World()  # the robot a person knows: where the fingertips are on the hand
    hand, hand_quat = world.body_pose("hand")
    offset = rotation(hand_quat).inv().apply(world.ee_pose()[0] - hand)
    tip_depth, scene = fingertip_depth(world), world.scene

    protocol = protocol_file(tmp_path, TRIAL_S, "paced")  # the short protocol, one trial per condition
    server = ServerProcess(f"sqlite:///{tmp_path / 'study.db'}", tmp_path, protocol=str(protocol)).start()
    ctx = watcher = None
    log: list = []
    started = time.monotonic()
    try:
        enrolled = enrol(server)
        ctx = participant_context(browser)
        page = ctx.new_page()
        errors: list[str] = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(enrolled["link"])
        page.check("#consent-box")
        page.get_by_role("button", name="I agree — begin").click()
        page.get_by_role("button", name="The controls work — continue").click()
        page.click("#start-trial")  # the first condition is mode switching
        page.wait_for_selector("#connection.open")
        press(page, WAKE_BUTTON)  # the page asks for a press: the pad is seen from then on
        clock_runs(page, 90_000)  # the view's first load in software WebGL
        clock_started = time.monotonic()
        view_path = httpx.get(f"{server.url}/api/p/{enrolled['token']}/state", timeout=30).json()["view"]
        watcher = SceneWatcher(ws_base(server.url) + view_path.rstrip("/"))
        deadline = time.monotonic() + 20
        while watcher.table().pose("/world/cup") is None or watcher.table().pose(HAND) is None:
            assert time.monotonic() < deadline, "the view shows no cup or hand"
            time.sleep(0.1)
        cup = watcher.table().pose("/world/cup")[0]
        steering = ViaPointSteering(person_points(cup, watcher.table().pose(HAND)[1], scene, tip_depth),
                                    tolerance_m=0.005, budget_s=60.0)
        person = PersonPace(steering, np.random.default_rng(14))

        # the person at the pad, until the dispose shows and the hand is up again
        shown = page.evaluate(PAGE, [None, None])
        assert shown["trial"] and shown["mode"] == "translate XY", shown
        seen_at: dict[str, float] = {}
        # the person's time is the trial's: while the page says the clock waits (the view or the
        # pad away: a loaded machine's renderer), the world is frozen and the person waits too
        t0 = last = time.monotonic()
        t, steps, held_since = 0.0, 0, None
        while True:
            now = time.monotonic()
            if shown["held"]:
                held_since = held_since if held_since is not None else now
            else:
                t += now - last
                if held_since is not None:
                    log.append((round(t, 2), f"the page said the clock waited, {now - held_since:.1f} s"))
                    held_since = None
            last, steps = now, steps + 1
            view = fingertip_view(watcher.table(), offset)
            command = Command() if shown["held"] else person.act(
                t, {"mode": shown["mode"], "subtasks": shown["done"]}, view)
            for name, n in command.presses.items():
                for _ in range(n):
                    press(page, PAD[name])
                    log.append((round(t, 2), f"press {name}"))
            shown = page.evaluate(PAGE, raw_pad_axes(command.axes))
            for s, d in shown["done"].items():
                if d and s not in seen_at:
                    seen_at[s] = t
                    log.append((round(t, 2), f"page shows {s}"))
            if shown["done"]["dispose"] and person.finished(view):
                break
            assert shown["trial"], f"the trial ended first: {person.log + log}"
            assert t < TRIAL_S - 5, f"not done in time: shown {shown}; {person.log + log}"
            time.sleep(max(0.0, STEP_S - (time.monotonic() - now)))
        page.evaluate(PAGE, [0, 0])
        done_s, steps_per_s = time.monotonic() - clock_started, steps / (time.monotonic() - t0)
        page.screenshot(path=str(artifacts / "person-paced-done.png"))
        # the trial runs out its time: it is a completed trial, not an aborted one
        page.wait_for_selector("#time-left", state="detached", timeout=(TRIAL_S - t + 180) * 1000)
        assert not errors, errors
    finally:
        if watcher is not None:
            watcher.close()
        if ctx is not None:
            ctx.close()
        server.stop()

    # the trials table: full success, in order; the hold in the samples
    assert person.hold is not None and person.hold[1] - person.hold[0] >= HOLD_S
    db = Database(server.database_url)
    try:
        with db.session() as s:
            trials = storage.list_trials(s, participant_id=enrolled["id"])
            trial = trials[0]
            facts = {"status": trial.status.value, "outcome": trial.outcome and trial.outcome.value,
                     "grab_s": trial.grab_s, "pour_s": trial.pour_s, "dispose_s": trial.dispose_s,
                     "duration_s": trial.duration_s, "paused_s": trial.paused_s, "waited_s": trial.waited_s,
                     "gripper_toggles": trial.gripper_toggles, "presses_again": person.presses_again,
                     "resets": trial.resets,
                     "log": person.log + log, "done_s": round(done_s, 1), "steps_per_s": round(steps_per_s, 1),
                     "test_s": round(time.monotonic() - started, 1)}
            rows = list(storage.iter_samples(s, trial_ids=[trial.id]))
    finally:
        db.dispose()
    print("\n".join([json.dumps({k: v for k, v in facts.items() if k != "log"}, default=str),
                     *(f"  {t:7.2f} s  {what}" for t, what in sorted(facts["log"]))]))
    assert trial.step_id == "c1.trial1" and facts["status"] == "completed", facts
    assert facts["outcome"] == "full", facts
    assert None not in (trial.grab_s, trial.pour_s, trial.dispose_s), facts
    assert trial.grab_s < trial.pour_s < trial.dispose_s, facts
    # closed once, opened once (a press lost as the clock paused, made again, counts once)
    assert trial.gripper_toggles == 2 and trial.resets == 0, facts

    hold = longest_still_run(rows, trial.grab_s, trial.pour_s)
    assert hold, facts
    cup_z = np.array([r["cup_z"] for r in hold])
    held = {"from_s": hold[0]["t"], "to_s": hold[-1]["t"], "samples": len(hold),
            "cup_z_range_mm": round(float(np.ptp(cup_z)) * 1e3, 3),
            "cup_above_rest_m": round(float(cup_z.min() - scene.cup_rest_z), 4)}
    print("hold:", held)
    assert held["to_s"] - held["from_s"] >= MIN_HOLD_S, (held, facts)
    assert held["cup_z_range_mm"] <= HOLD_STEADY_MM, (held, facts)  # the cup did not creep out of the hand
    assert held["cup_above_rest_m"] > 0.05, (held, facts)  # held up in the air, not resting on the box
