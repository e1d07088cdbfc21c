"""A participant goes through a whole short study in a real browser with a (virtual) gamepad,
while the experimenter watches in a second browser context; then the database is checked
for what the participant did, the pages for accessibility (axe-core) and for blinding."""

from __future__ import annotations

import csv
import io
import json
import re
import zipfile

import pytest

from app import storage
from app.api.routes.viser_relay import CLIENT_BUILD, with_head_script
from app.db import Database
from app.sim.viewer.wire import decode_frame
from tests.frontend.conftest import admin_context, clock_runs, enrol, participant_context, run_axe

pytestmark = pytest.mark.slow

#: what a participant must never be shown: condition ids, variant ids and names, map folders
REVEALING = re.compile(r"\b(noah|noah_loss|ae|ae_loss|scl|NOAH|AE \(Loss\)|SCL|autoencoder|hypernetwork)\b"
                       r"|maps/", re.IGNORECASE)
#: words that must not be among the strings of the 3-D view's scene (as in tests/app/live/test_blinding.py)
BLIND_WORDS = {"scl", "ae", "ae_loss", "aeloss", "noah", "noah_loss", "noahloss", "hypernetwork", "autoencoder",
               "linear", "loss", "variant", "map"}
STICK = (0.6, -0.6)  # raw Gamepad API axes: right and UP (the API reports up as negative)
START_TO_FRAME_S = 0.5  # issue 14: from Start to the first rendered frame of the second trial
EXPECTED = 0.6 * ((0.6 * 2 ** 0.5 - 0.15) / 0.85) / (0.6 * 2 ** 0.5)  # after the radial deadzone (0.15)


def tlx_value(position: int, k: int) -> int:
    return 5 * ((3 * position + k) % 21)


def likert_value(position: int, k: int) -> int:
    return 1 + (position + k) % 7


class Audit:
    """Everything the participant's page received: responses, socket messages, view frames."""

    def __init__(self, page) -> None:
        self.responses: list[tuple[str, str, bytes]] = []
        self.session_messages: list[str] = []
        self.view_frames: list[bytes] = []
        self.view_sockets: list[str] = []  # the 3-D view's connections: one for the whole study
        self.texts: list[tuple[str, str]] = []
        page.on("response", self.response)
        page.on("websocket", self.websocket)

    def response(self, r) -> None:
        try:
            body = r.body()
        except Exception:  # a redirect or an aborted request has none
            body = b""
        self.responses.append((r.url, r.headers.get("content-type", ""), body))

    def websocket(self, ws) -> None:
        if "/ws/session/" in ws.url:
            ws.on("framereceived", lambda payload: self.session_messages.append(
                payload if isinstance(payload, str) else payload.decode()))
        elif "/viser/" in ws.url:
            self.view_sockets.append(ws.url)
            ws.on("framereceived", lambda payload: self.view_frames.append(payload)
                  if isinstance(payload, bytes) else None)

    def snapshot(self, page, screen: str) -> None:
        self.texts.append((f"{screen}: text", page.inner_text("body")))
        # the HTML without the inline script this test adds (axe-core): the page has none of its own
        self.texts.append((f"{screen}: html", page.evaluate("""() => {
            const copy = document.documentElement.cloneNode(true);
            copy.querySelectorAll('script:not([src])').forEach((s) => s.remove());
            return copy.outerHTML;
        }""")))


def press(page, button: int) -> None:
    page.evaluate(f"window.__pad.set({{buttons: {{{button}: true}}}})")
    page.wait_for_timeout(120)
    page.evaluate(f"window.__pad.set({{buttons: {{{button}: false}}}})")
    page.wait_for_timeout(60)


def set_stick(page, x: float, y: float) -> None:
    page.evaluate(f"window.__pad.set({{axes: [{x}, {y}]}})")


def answer(page, position: int, skip_last: bool = False) -> dict[str, int]:
    """Click an answer for every item of the questionnaire on screen; returns them."""
    page.wait_for_selector("#questionnaire fieldset")
    tlx = page.locator(".scale.tlx").count() > 0
    fieldsets = page.locator("#questionnaire fieldset.item")
    answers = {}
    for k in range(fieldsets.count()):
        item = fieldsets.nth(k).get_attribute("id").removeprefix("q-")
        if skip_last and k == fieldsets.count() - 1:
            continue
        value = tlx_value(position, k) if tlx else likert_value(position, k)
        page.click(f"label[for='q-{item}-{value}']")
        answers[item] = value
    return answers


def test_a_whole_short_study_in_the_browser(server, browser, axe, artifacts):
    enrolled = enrol(server)
    ctx = participant_context(browser, bypass_csp=True)  # bypass: axe is added as a script tag
    page = ctx.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    audit = Audit(page)
    # what the trial screen showed, noted in the page as it changed (a 4-second trial can be over
    # before a test on a loaded machine looks): the mode, the view's frame, the subtasks list
    ctx.add_init_script("""
        window.__seen = {modes: [], views: [], trialScreens: 0, starts: [], sceneFrames: []};
        // Start clicks and the view's scene frames (as the view reports them: its frame times put
        // on this page's clock through the report's own time), for Start to first frame
        if (window === window.top) {
            document.addEventListener('click', (e) => {
                if (e.target.closest && e.target.closest('#start-trial')) window.__seen.starts.push(performance.now());
            }, true);
            window.addEventListener('message', (e) => {
                const d = e.data;
                if (!d || d.source !== 'teleop-study-view' || !Array.isArray(d.frames)) return;
                const shift = performance.now() - d.now;
                for (const [t, draws] of d.frames) if (draws >= 20) window.__seen.sceneFrames.push(t + shift);
            });
        }
        document.addEventListener('DOMContentLoaded', () => new MutationObserver(() => {
            const seen = window.__seen;
            const mode = document.querySelector('#mode-box:not([hidden]) #mode-now');
            if (mode && mode.textContent && !seen.modes.includes(mode.textContent)) seen.modes.push(mode.textContent);
            const frame = document.querySelector('.view-frame iframe');
            if (frame && !seen.views.includes(frame.getAttribute('src'))) seen.views.push(frame.getAttribute('src'));
        }).observe(document.body, {subtree: true, childList: true, characterData: true, attributes: true}));
    """)
    # The 3-D view renders in software WebGL (no GPU), in every trial: a trial's clock waits
    # for it and for the pad. It is loaded once, on the first screen that shows it, and kept.
    experimenter = admin_context(browser, server)
    dash = experimenter.new_page()
    dash.goto(server.url + "/admin/live")
    dash.wait_for_selector("#no-sessions, #live-table")
    # what the experimenter's live table showed, as it changed (read in the page: under the
    # load of software WebGL the test's own polling could miss a 4-second trial)
    dash.evaluate("""() => {
        window.__seen = [];
        const note = () => { const t = document.getElementById('live').innerText;
                             if (window.__seen[window.__seen.length - 1] !== t) window.__seen.push(t); };
        new MutationObserver(note).observe(document.getElementById('live'),
                                           {subtree: true, childList: true, characterData: true});
    }""")
    violations: list[dict] = []
    checked_screens: set[str] = set()

    def check(screen: str, shot: str | None = None) -> None:
        audit.snapshot(page, screen)
        if shot:
            page.screenshot(path=str(artifacts / f"{shot}.png"), full_page=True)
        if screen not in checked_screens:
            checked_screens.add(screen)
            violations.extend(run_axe(page, axe, screen))

    # consent
    page.goto(enrolled["link"])
    page.wait_for_selector("h1:has-text('Welcome')")
    check("consent", "01-consent")
    page.get_by_role("button", name="I agree — begin").click()
    page.wait_for_selector("#consent-error:has-text('tick the box')")  # not without the box
    page.check("#consent-box")
    page.get_by_role("button", name="I agree — begin").click()

    # instructions and the gamepad check: the pad appears after a button press
    page.wait_for_selector("h1:has-text('controller check')")
    assert "No gamepad found yet" in page.inner_text("#pad-status")
    press(page, 0)
    page.wait_for_selector("#pad-status:has-text('Gamepad found: Virtual gamepad')")
    set_stick(page, *STICK)
    page.wait_for_selector(f"#stick-readout:has-text('x {EXPECTED:.2f}, y {EXPECTED:.2f} (gamepad)')")
    press(page, 3)
    assert "1 press" in page.inner_text(".buttons-list li:has-text('Reset')")
    check("check", "02-gamepad-check")
    set_stick(page, 0, 0)
    page.get_by_role("button", name="The controls work — continue").click()

    trials_done = 0
    answers_given: dict[tuple[int, str], dict[str, int]] = {}
    for _ in range(40):
        page.wait_for_selector("#start-trial, #questionnaire fieldset, h1:has-text('Nearly done'), "
                               "h1:has-text('Thank you')")
        if page.locator("#start-trial").count():
            check("between", "03-between" if trials_done == 0 else None)
            page.click("#start-trial")
            page.wait_for_selector("#time-left")
            set_stick(page, *STICK)
            page.wait_for_selector("#connection.open")
            clock_runs(page, 90_000 if trials_done == 0 else 30_000)  # presses before it are not commands
            if trials_done == 0:
                press(page, 3)  # reset with the pad's Y
                press(page, 0)  # the gripper with A
            elif trials_done == 1:
                page.wait_for_selector("#time-left")
                check("trial", "04-trial-mode-switching")
                dash.screenshot(path=str(artifacts / "10-dashboard-live.png"), full_page=True)
            elif trials_done == 2:
                audit.snapshot(page, "trial with a map")
                page.screenshot(path=str(artifacts / "05-trial-map.png"))
            elif trials_done == 3:
                page.locator("#reset-robot").click()  # the on-screen reset
            # the first trial waits for the view's first load (seconds of software WebGL)
            page.wait_for_selector("#time-left:has-text('0:00'), #start-trial, #questionnaire",
                                   timeout=90_000 if trials_done == 0 else 30_000)
            page.wait_for_selector("#time-left", state="detached", timeout=30_000)
            set_stick(page, 0, 0)
            trials_done += 1
        elif page.locator("#questionnaire fieldset").count():
            position = int(re.search(r"Part (\d+) of", page.inner_text("#header-step")).group(1))
            tlx = page.locator(".scale.tlx").count() > 0
            instrument = "nasa_tlx" if tlx else "likert"
            if not answers_given:
                answer(page, position, skip_last=True)
                page.click("button:has-text('Submit the answers')")
                page.wait_for_selector("#form-errors:has-text('One question needs an answer')")
                assert page.get_attribute("#q-frustration", "aria-invalid") == "true"
                check("questionnaire incomplete", "06-questionnaire-incomplete")
            given = answer(page, position)
            check(f"questionnaire {instrument}", f"07-{instrument}" if position == 1 else None)
            before = page.evaluate("window.teleopStudy.screenKey")
            page.click("button:has-text('Submit the answers')")
            page.wait_for_function("k => window.teleopStudy.screenKey !== k", arg=before)
            answers_given[(position, instrument)] = given
        elif page.locator("h1:has-text('Nearly done')").count():
            check("final", "08-final")
            page.get_by_role("button", name="Finish").click()
            page.wait_for_selector("h1:has-text('Thank you')")
        else:
            check("complete", "09-complete")
            break
    assert page.locator("h1:has-text('Thank you')").count(), page.inner_text("body")
    assert trials_done == 8
    seen_trial = page.evaluate("window.__seen")
    assert any(m.startswith("translate") for m in seen_trial["modes"]), seen_trial  # the mode, under mode switching
    assert all(m.startswith(("translate", "rotate")) for m in seen_trial["modes"])
    assert len(audit.view_sockets) == 1, audit.view_sockets  # the scene was sent once, not per trial
    # Start to the first rendered frame of the second trial: the view is kept and renders in
    # software WebGL, cheaply (app/sim/viewer/style.py, view-reporter.js; docs/performance.md "bench client")
    second = seen_trial["starts"][1]
    first_frame_s = (min(t for t in seen_trial["sceneFrames"] if t >= second) - second) / 1000
    print(f"Start to first frame, trial 2: {first_frame_s:.2f} s")
    assert first_frame_s <= START_TO_FRAME_S, first_frame_s
    # the view, from the other loopback name of the server (another site: its own renderer process)
    view_url = r"http://localhost:\d+/viser/[0-9a-f]{32}/"
    assert [v for v in seen_trial["views"] if re.fullmatch(view_url, v or "")], seen_trial
    seen = dash.evaluate("window.__seen")
    running = [t for t in seen if "trial running" in t and enrolled["code"] in t]
    assert any("ms (Method A)" in t and "training 1 of 2" in t for t in running), seen
    assert any("test 2 of 2" in t for t in running)
    assert len({re.search(r"\t(\d:\d\d)\t", t).group(1) for t in running if re.search(r"\t(\d:\d\d)\t", t)}) >= 3
    assert any(re.search(r"grab|pour|dispose", t) for t in running)
    assert not errors, errors

    # the experimenter's page of the participant: every trial, completed
    dash.goto(f"{server.url}/admin/participants/{enrolled['id']}")
    dash.wait_for_selector("#trials-table")
    assert dash.locator("#trials-table tbody tr").count() == 8
    assert dash.locator("#trials-table td:text-is('completed')").count() == 8
    dash.screenshot(path=str(artifacts / "11-dashboard-participant.png"), full_page=True)
    # the Data page: the experimenter downloads the export
    dash.goto(f"{server.url}/admin/data")
    link = dash.get_by_role("link", name=re.compile("download the CSV export"))
    with dash.expect_download() as download_info:
        link.first.click()
    export_zip = artifacts / "export.zip"
    download_info.value.save_as(export_zip)
    dash.screenshot(path=str(artifacts / "14-dashboard-data.png"), full_page=True)
    experimenter.close()
    ctx.close()

    # the database: what the participant did
    db = Database(server.database_url)
    with db.session() as s:
        part = storage.get_participant(s, participant_id=enrolled["id"])
        assert part.status.value == "completed"
        trials = storage.list_trials(s, participant_id=part.id)
        assert len(trials) == 8 and all(t.status.value == "completed" for t in trials)
        assert trials[0].resets >= 1 and trials[0].gripper_toggles >= 1  # the pad's Y and A
        assert trials[3].resets >= 1  # the on-screen button
        for t in trials:
            rows = list(storage.iter_samples(s, trial_ids=[t.id]))
            assert len(rows) > 0.8 * 60 * t.duration_s, (t.step_id, len(rows))
            pushed = [r for r in rows if r["stick_x"] != 0 or r["stick_y"] != 0]
            # nearly every step had the stick, though the view renders in software WebGL: the
            # page sends on its own timer and paces the renderer (stale input counts as centred)
            assert len(pushed) > max(20, 0.8 * len(rows)), (t.step_id, len(pushed), len(rows))
            # the clock's times are stored (a loaded machine may hold the view, and so the clock, a while)
            assert t.waited_s is not None and t.paused_s is not None, (t.step_id, t.waited_s, t.paused_s)
            for r in pushed:  # axis directions and deadzone as documented: up is +y
                assert r["stick_x"] == pytest.approx(EXPECTED, abs=1e-3)
                assert r["stick_y"] == pytest.approx(EXPECTED, abs=1e-3)
            first, last = rows[0], rows[-1]
            moved = sum((last[f"ee_{a}"] - first[f"ee_{a}"]) ** 2 for a in "xyz") ** 0.5
            assert moved > 0.01, (t.step_id, moved)
        runs = {r.condition_id: r.position for r in storage.condition_runs(s, participant_id=part.id)}
        stored = {(runs[q.condition_id], q.instrument): q.answers
                  for q in storage.list_questionnaires(s, participant_id=part.id)}
        assert stored == answers_given
        expected_trials = {(t.condition_run.condition_id, t.trial_index, t.kind.value, t.outcome.value)
                           for t in trials}
    db.dispose()

    # the downloaded export holds what the participant did and answered
    with zipfile.ZipFile(export_zip) as z:
        def table(name: str) -> list[dict]:
            member = next(n for n in z.namelist() if n.endswith(name))
            return list(csv.DictReader(io.TextIOWrapper(z.open(member), encoding="utf-8")))

        trial_rows = [r for r in table("trials.csv") if r["participant_id"] == enrolled["code"]]
        answer_rows = [r for r in table("questionnaire.csv") if r["participant_id"] == enrolled["code"]]
    assert {(r["condition"], int(r["trial_index"]), r["trial_kind"], r["outcome"])
            for r in trial_rows} == expected_trials
    exported = {}
    for r in answer_rows:
        exported.setdefault((int(r["position"]), r["instrument"]), {})[r["item"]] = int(float(r["value"]))
    assert exported == answers_given

    # accessibility: no serious or critical violation on any screen
    assert checked_screens >= {"consent", "check", "between", "trial", "questionnaire nasa_tlx",
                               "questionnaire likert", "final", "complete"}
    assert not violations, json.dumps(violations, indent=1)

    # blinding: the page text and HTML of every screen, every response the page loaded, every
    # message on the session's socket, and every string of the 3-D view's scene
    for name, text in audit.texts:
        assert not REVEALING.search(text), (name, REVEALING.search(text))
    loaded = 0
    for url, _kind, body in audit.responses:
        if "/viser/" in url:
            # viser's own client build, byte for byte as installed (its page with the view
            # reporter first in its head): the same for everyone
            rel = url.split("?")[0].split("/viser/", 1)[1].split("/", 1)[1] or "index.html"
            build = (CLIENT_BUILD / rel).read_bytes()
            assert body == (with_head_script(build, "/static/js/view-reporter.js") if rel == "index.html"
                            else build), url
            continue
        loaded += 1
        text = body.decode("utf-8", errors="replace")
        assert not REVEALING.search(text), (url, REVEALING.search(text))
        assert not REVEALING.search(url), url
    assert loaded > 20
    assert len(audit.session_messages) > 100
    for raw in audit.session_messages:
        assert not REVEALING.search(raw), raw
    strings: set[str] = set()
    for raw in audit.view_frames:
        for message in decode_frame(raw):
            collect_strings(message, strings)
    assert "/world/hand" in strings or any(s.startswith("/world/") for s in strings)
    words = {w.lower() for s in strings for w in re.split(r"[^A-Za-z0-9]+", s) if w} | \
            {w.lower() for s in strings for w in re.split(r"[^A-Za-z0-9_]+", s) if w}
    assert not words & BLIND_WORDS, words & BLIND_WORDS


def collect_strings(value, out: set[str]) -> None:
    if isinstance(value, str):
        out.add(value)
    elif isinstance(value, dict):
        for k, v in value.items():
            collect_strings(k, out)
            collect_strings(v, out)
    elif isinstance(value, (list, tuple)):
        for v in value:
            collect_strings(v, out)
