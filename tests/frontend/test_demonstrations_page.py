"""The experimenter's Demonstrations page: open the recording session, record two recordings
with the (virtual) gamepad's stick pushed, see them listed with their subtasks, save them,
train a map from the file (3 epochs), see the progress, the audit and the new map listed,
and paste the page's protocol snippet into a protocol."""

from __future__ import annotations

import json
from pathlib import Path
from urllib.parse import urlsplit

import numpy as np
import pytest

from app.sim.demo_file import read_demo_file
from study_protocol.loading import parse_protocol
from tests.app.server.conftest import ServerProcess
from tests.frontend.conftest import REPO, VIRTUAL_GAMEPAD, admin_context, run_axe

pytestmark = pytest.mark.slow

STICK_S = 1.5  # seconds the stick is pushed in each recording


@pytest.fixture(scope="module")
def lab_server(tmp_path_factory):
    """A server of its own whose map root is a temporary folder (training must not write into
    the checkout's maps/), holding links to the study's maps for the start-up check."""
    workdir = tmp_path_factory.mktemp("demonstrations-server")
    (workdir / "lab" / "maps").mkdir(parents=True)
    for name in ("noah", "ae_loss", "scl"):
        (workdir / "lab" / "maps" / name).symlink_to(REPO / "maps" / name)
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("TELEOP_STUDY_MAP_ROOT", str(workdir / "lab"))
        s = ServerProcess(f"sqlite:///{workdir / 'study.db'}", workdir, protocol="short").start()
    yield s
    s.stop()


def sent_inputs(page) -> list[dict]:
    """The input messages the page sends on the recording socket, as they go."""
    sent: list[dict] = []

    def on_socket(ws) -> None:
        if "/ws/demo/" in ws.url:
            ws.on("framesent", lambda payload: sent.append(json.loads(payload)) if isinstance(payload, str) else None)

    page.on("websocket", on_socket)
    return sent


def record(page, stick: tuple[float, float], mode_press: bool = False, key: str | None = None) -> None:
    """Record, with the virtual stick pushed (raw Gamepad API axes) for STICK_S seconds (and
    then ``key`` held a moment, if given); stop."""
    rows = page.locator("#pending-table tbody tr").count()
    page.click("#record-start")
    page.wait_for_selector("#rec-state.on:has-text('Recording')")
    page.wait_for_selector("#mode-now:not(:text-is('–'))")  # the status of the running recording came
    page.evaluate(f"window.__pad.set({{axes: [{stick[0]}, {stick[1]}]}})")
    page.wait_for_timeout(STICK_S * 1000 / 2)
    if mode_press:  # B: the next mode, shown on the page
        before = page.inner_text("#mode-now")
        page.evaluate("window.__pad.set({buttons: {1: true}})")
        page.wait_for_timeout(100)
        page.evaluate("window.__pad.set({buttons: {1: false}})")
        page.wait_for_function(f"document.getElementById('mode-now').textContent !== {before!r}")
    page.wait_for_timeout(STICK_S * 1000 / 2)
    page.evaluate("window.__pad.set({axes: [0, 0]})")
    if key:
        page.keyboard.down(key)
        page.wait_for_timeout(300)
        page.keyboard.up(key)
    page.click("#record-stop")
    page.wait_for_selector("#rec-state:not(.on)")
    page.wait_for_function(f"document.querySelectorAll('#pending-table tbody tr').length === {rows + 1}")


def test_record_save_train_and_use_a_map(lab_server, browser, axe, artifacts):
    server = lab_server
    ctx = admin_context(browser, server)
    ctx.add_init_script(VIRTUAL_GAMEPAD)
    page = ctx.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    # software WebGL in headless chromium is slow: the 3-D view is left out (its frame is still
    # made, with the session's path); the participant's whole-study test renders it
    page.route("**/viser/**", lambda route: route.abort())
    sent = sent_inputs(page)
    page.goto(server.url + "/admin/demonstrations")
    page.wait_for_selector("h1:has-text('Demonstrations')")
    page.wait_for_selector("#no-files")
    assert page.locator("#maps-table tr[data-map='maps/noah']").count() == 1  # the study's maps, listed

    # the recording session: its view, its socket, the gamepad (reported after a button press)
    page.click("#open-session")
    page.wait_for_selector("#connection.open")
    src = urlsplit(page.get_attribute(".view-frame iframe", "src"))
    assert src.hostname == "localhost" and src.path.startswith("/viser/demo")  # the other loopback name
    page.evaluate("window.__pad.set({buttons: {9: true}})")  # Start: no robot button
    page.wait_for_selector("#pad-state:has-text('Virtual gamepad')")
    page.evaluate("window.__pad.set({buttons: {9: false}})")

    record(page, (0.8, 0.0))
    record(page, (0.0, -0.8), mode_press=True, key="ArrowRight")
    rows = page.locator("#pending-table tbody tr")
    assert rows.count() == 2
    for k in range(2):
        cells = rows.nth(k).locator("td")
        assert 1.0 <= float(cells.nth(0).inner_text().removesuffix(" s")) <= 4.0  # length
        assert int(cells.nth(1).inner_text()) >= 15  # samples at 15 Hz
        assert cells.nth(2).inner_text() in ("not done",) or cells.nth(2).inner_text().startswith("✓")  # grab
    assert "2 recordings waiting to be saved" in page.inner_text("#pending-table caption")
    # what went to the server: the stick after the deadzone, and the mode press as a counter
    inputs = [m for m in sent if m["type"] == "input"]
    assert any(abs(m["axes"][0] - (0.8 - 0.15) / 0.85) < 1e-6 and m["axes"][1] == 0 for m in inputs)
    assert any(m["axes"][0] == 0 and m["axes"][1] > 0.7 for m in inputs)  # up on the stick is +y
    assert any(m["axes"] == [1, 0] for m in inputs)  # the keyboard drives too, while recording
    n = len(sent)
    page.keyboard.down("ArrowRight")  # not while no recording runs: keys are the page's again
    page.wait_for_timeout(300)
    page.keyboard.up("ArrowRight")
    assert all(m["axes"] == [0, 0] for m in sent[n:] if m["type"] == "input") and len(sent) > n
    assert max(m["buttons"]["mode"] for m in inputs) >= 1 and max(m["buttons"]["reset"] for m in inputs) == 0
    page.screenshot(path=str(artifacts / "29-demonstrations-recorded.png"), full_page=True)

    # save; the file holds both recordings, and the arm moved in each
    page.fill("#save-name", "by-stick")
    page.click("#save")
    page.wait_for_selector("#files-table tr[data-file='by-stick']")
    page.wait_for_selector("#no-pending")
    trajs, period = read_demo_file(Path(server.workdir) / "teleop-study-data" / "demos" / "by-stick.npz")
    assert len(trajs) == 2 and period == pytest.approx(1 / 15)
    for t in trajs:
        assert np.abs(t.joint_positions[-1] - t.joint_positions[0]).max() > 0.02
    assert page.input_value("#train-demos") == "by-stick"
    # a reload finds the open session again (no second one), and the saved file
    page.reload()
    page.wait_for_selector("#connection.open")
    assert page.is_hidden("#session-closed") and page.locator("#files-table tr[data-file='by-stick']").count() == 1

    # train (3 epochs); the progress, then the audit and the new map in the list
    page.select_option("#train-variant", "scl")
    page.fill("#train-name", "by-stick-scl")
    page.fill("#train-epochs", "3")
    page.click("#train")
    page.wait_for_selector("#job:not([hidden]) #job-progress")
    page.wait_for_selector("#job-text.success:has-text('maps/by-stick-scl')", timeout=120_000)
    assert page.get_attribute("#job-progress", "aria-valuetext") == "100 %"
    audit = page.locator("#audit-table tbody tr")
    assert audit.count() >= 8
    odd = float(page.inner_text("#audit-table tr[data-measure='oddness_error'] td.num"))
    assert 0 <= odd < 1e-3  # an SCL map is odd by construction
    row = page.locator("#maps-table tr[data-map='maps/by-stick-scl']")
    assert row.locator("td").nth(0).inner_text() == "scl" and row.locator("td").nth(1).inner_text() == "3"
    assert (Path(server.workdir) / "lab" / "maps" / "by-stick-scl" / "map.json").is_file()

    # "use it in a protocol": the snippet pastes into a protocol that loads
    snippet = page.input_value("#snippet-yaml")
    assert "map: maps/by-stick-scl" in snippet
    text = (REPO / "study_protocol" / "protocols" / "short.yaml").read_text()
    text = text.replace("\nfirst: ms", f"\n{snippet}\n\nfirst: ms").replace(
        "counterbalanced: [noah, ae_loss, scl]", "counterbalanced: [noah, ae_loss, scl, by_stick_scl]")
    protocol = parse_protocol(text)
    assert protocol.condition("by_stick_scl").map == "maps/by-stick-scl"

    page.screenshot(path=str(artifacts / "30-demonstrations.png"), full_page=True)
    violations = run_axe(page, axe, "/admin/demonstrations")
    ctx.close()
    assert not violations, violations
    assert not errors, errors
