"""The keyboard path (no gamepad, keys only, the focus visible), a hidden page stopping the
robot, and reloads in mid-trial and mid-questionnaire bringing the participant back."""

from __future__ import annotations

import pytest

from app import storage
from app.db import Database
from tests.frontend.conftest import enrol, no_view, open_first_trial, participant_context

pytestmark = pytest.mark.slow

DIAGONAL = 2 ** -0.5


def tab_to(page, selector: str, limit: int = 25) -> None:
    """Press Tab until the element of ``selector`` has the focus."""
    for _ in range(limit):
        if page.evaluate(f"document.activeElement === document.querySelector({selector!r})"):
            return
        page.keyboard.press("Tab")
    raise AssertionError(f"Tab never reached {selector}")


def samples_of(server, participant_id: int):
    db = Database(server.database_url)
    try:
        with db.session() as s:
            trials = storage.list_trials(s, participant_id=participant_id)
            return trials, {t.id: list(storage.iter_samples(s, trial_ids=[t.id])) for t in trials}
    finally:
        db.dispose()


def events_of(server, participant_id: int, kind: str):
    db = Database(server.database_url)
    try:
        with db.session() as s:
            return storage.list_events(s, participant_id=participant_id, kind=kind)
    finally:
        db.dispose()


def test_the_keyboard_alone_runs_a_trial(server, viewless_study, browser, artifacts):
    enrolled = enrol(server, study_id=viewless_study)
    ctx = participant_context(browser)
    page = ctx.new_page()
    no_view(page)
    page.goto(enrolled["link"])
    page.wait_for_selector("h1:has-text('Welcome')")

    # consent by keyboard: Tab to the box, Space ticks it, Tab to the button, Enter
    tab_to(page, "#consent-box")
    page.keyboard.press("Space")
    assert page.is_checked("#consent-box")
    tab_to(page, "form button[type=submit]")
    page.keyboard.press("Enter")

    # the check, with the keyboard where there is no pad
    page.wait_for_selector("h1:has-text('controller check')")
    page.keyboard.down("ArrowUp")
    page.wait_for_selector("#stick-readout:has-text('x 0.00, y 1.00 (keyboard)')")
    page.keyboard.up("ArrowUp")
    page.keyboard.down("KeyA")
    page.wait_for_selector("#stick-readout:has-text('x -1.00, y 0.00 (keyboard)')")
    page.keyboard.up("KeyA")
    page.keyboard.press("KeyM")
    page.wait_for_selector(".buttons-list li:has-text('Mode'):has-text('1 press')")
    tab_to(page, "#check-done")
    page.keyboard.press("Enter")

    # between: Start is reached by Tab and shows a visible focus ring
    page.wait_for_selector("#start-trial")
    tab_to(page, "#start-trial")
    outline = page.evaluate("getComputedStyle(document.activeElement).outlineWidth")
    assert float(outline.removesuffix("px")) >= 3, outline
    page.screenshot(path=str(artifacts / "20-keyboard-focus-start.png"))
    page.keyboard.press("Enter")

    # the trial: W + D held (a diagonal of length 1), R resets, Space toggles the gripper
    page.wait_for_selector("#connection.open")
    page.keyboard.down("KeyW")
    page.keyboard.down("KeyD")
    page.wait_for_timeout(600)
    page.keyboard.press("KeyR")
    page.keyboard.press("Space")
    page.wait_for_timeout(900)
    # the page is hidden (another tab, a minimised window): the robot and the clock stop though
    # keys are held, and go on when the page is back
    page.evaluate("""() => {
        Object.defineProperty(document, 'visibilityState', {configurable: true, get: () => 'hidden'});
        document.dispatchEvent(new Event('visibilitychange'));
    }""")
    page.wait_for_timeout(1500)
    page.keyboard.up("KeyW")
    page.keyboard.up("KeyD")
    # still hidden a moment after letting go, as a person who comes back later: a page shown
    # at once could still have its last message of D alone (a pump tick between the two
    # key-ups) applied for a tick before its next message
    page.wait_for_timeout(300)
    page.evaluate("""() => {
        Object.defineProperty(document, 'visibilityState', {configurable: true, get: () => 'visible'});
        document.dispatchEvent(new Event('visibilitychange'));
    }""")
    page.wait_for_selector("#start-trial", timeout=30_000)
    assert "That trial is over" in page.inner_text("main")
    ctx.close()

    trials, samples = samples_of(server, enrolled["id"])
    trial = trials[0]
    assert trial.status.value == "completed" and trial.resets >= 1 and trial.gripper_toggles >= 1
    rows = samples[trial.id]
    pushed = [r for r in rows if r["stick_x"] or r["stick_y"]]
    assert len(pushed) > 30
    # up is +y, right is +x; W goes down a moment before D, so the first samples may be W alone
    first_diagonal = next(i for i, r in enumerate(pushed) if r["stick_x"] > 0)
    assert first_diagonal <= 6, pushed[:8]
    for r in pushed[:first_diagonal]:
        assert (r["stick_x"], r["stick_y"]) == pytest.approx((0.0, 1.0), abs=1e-3)
    for r in pushed[first_diagonal:]:
        assert r["stick_x"] == pytest.approx(DIAGONAL, abs=1e-3) and r["stick_y"] == pytest.approx(DIAGONAL, abs=1e-3)
    last = pushed[-1]
    assert rows[-1]["t"] - last["t"] > 0.5, "the stick kept moving the robot after the page was hidden"
    pauses = [e.payload for e in events_of(server, enrolled["id"], "pause")]
    resumes = [e.payload for e in events_of(server, enrolled["id"], "resume")]
    assert [p["page"]["hidden"] for p in pauses] == [True] and len(resumes) == 1
    assert 1.3 < resumes[0]["paused_s"] < 3.0 and trial.paused_s == pytest.approx(resumes[0]["paused_s"], abs=0.05)
    assert trial.duration_s == pytest.approx(4.0, abs=0.1)  # the clock's active time
    moved = sum((pushed[-1][f"ee_{a}"] - rows[0][f"ee_{a}"]) ** 2 for a in "xyz") ** 0.5
    assert moved > 0.01


def test_a_reload_mid_trial_and_mid_questionnaire_comes_back(server, viewless_study, browser, artifacts):
    enrolled = enrol(server, study_id=viewless_study)
    ctx = participant_context(browser)
    page = open_first_trial(ctx, enrolled["link"])

    # reload in mid-trial: back on the trial screen (no new check), the keys drive again
    page.reload()
    page.wait_for_selector("#time-left")
    assert page.locator("h1:has-text('controller check')").count() == 0
    page.wait_for_selector("#connection.open")
    reloaded_at = page.evaluate("Date.now()")
    page.keyboard.down("ArrowRight")
    page.wait_for_selector("#start-trial", timeout=30_000)
    page.keyboard.up("ArrowRight")

    page.click("#start-trial")  # the test trial, no input
    page.wait_for_selector("#questionnaire fieldset", timeout=30_000)

    # reload in mid-questionnaire: the answers given so far are kept
    for item, value in (("mental", 35), ("physical", 0), ("temporal", 100)):
        page.click(f"label[for='q-{item}-{value}']")
    page.reload()
    page.wait_for_selector("#questionnaire fieldset")
    assert page.is_checked("#q-mental-35") and page.is_checked("#q-physical-0") and page.is_checked("#q-temporal-100")
    assert "3 of 6 answered" in page.inner_text("#progress")
    page.screenshot(path=str(artifacts / "21-questionnaire-after-reload.png"), full_page=True)
    for item in ("performance", "effort", "frustration"):
        page.click(f"label[for='q-{item}-50']")
    page.click("button:has-text('Submit the answers')")
    page.wait_for_selector(".scale.likert")
    assert page.evaluate("Object.keys(localStorage).filter(k => k.includes(':answers:')).length") == 0
    ctx.close()

    trials, samples = samples_of(server, enrolled["id"])
    first = trials[0]
    assert first.status.value == "completed" and first.attempt == 1
    right = [r for r in samples[first.id] if r["stick_x"] == pytest.approx(1.0) and r["stick_y"] == 0]
    assert len(right) > 20, "no input reached the robot after the reload"
    assert reloaded_at > 0
    db = Database(server.database_url)
    with db.session() as s:
        (tlx,) = storage.list_questionnaires(s, participant_id=enrolled["id"])
        assert tlx.answers == {"mental": 35, "physical": 0, "temporal": 100, "performance": 50, "effort": 50,
                               "frustration": 50}
    db.dispose()
