"""Browser tests: Playwright (sync API) driving Debian's chromium against a real server.

- ``server``: one ``teleop-study serve`` process (short protocol, SQLite) for the session;
  each test enrols its own participants; its first study keeps the protocol's clock rules
  (a trial's clock waits for the 3-D view and a controller), and ``viewless_study`` is a
  second study whose clock needs only a controller, as a lab's whose participants watch a
  real robot: the tests that leave the slow software-WebGL view out enrol there;
- ``browser``: headless /usr/bin/chromium (``--no-sandbox``), never a downloaded browser;
- ``VIRTUAL_GAMEPAD``: an init script that replaces ``navigator.getGamepads`` with a pad
  the test drives (``window.__pad.set({axes: [x, y], buttons: {0: true}})``); like a
  real browser, it reports the pad only after its first button press;
- ``axe``: the text of axe-core's axe.min.js (``scripts/browser-test-deps.sh`` installs it);
- ``artifacts``: test-artifacts/frontend/ for the screenshots (git-ignored).
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import httpx
import pytest

from tests.app.server.conftest import ADMIN_PASSWORD, ServerProcess

REPO = Path(__file__).resolve().parents[2]
CHROMIUM = "/usr/bin/chromium"
AXE = REPO / "frontend" / "tests-node" / "node_modules" / "axe-core" / "axe.min.js"
ARTIFACTS = REPO / "test-artifacts" / "frontend"

VIRTUAL_GAMEPAD = """
(() => {
  const state = { axes: [0, 0, 0, 0], buttons: new Array(17).fill(false), connected: false, t: 0 };
  const pad = () => ({
    id: "Virtual gamepad (STANDARD GAMEPAD)", index: 0, connected: true, mapping: "standard",
    timestamp: state.t, axes: state.axes.slice(),
    buttons: state.buttons.map((p) => ({ pressed: p, touched: p, value: p ? 1 : 0 })),
  });
  window.__pad = {
    set(next) {
      if (next.axes) next.axes.forEach((v, i) => { state.axes[i] = v; });
      if (next.buttons) for (const [i, p] of Object.entries(next.buttons)) {
        state.buttons[Number(i)] = Boolean(p);
        if (p) state.connected = true; // a browser reports a pad after a button press
      }
      state.t = performance.now();
    },
    state,
  };
  Object.defineProperty(Navigator.prototype, "getGamepads", {
    configurable: true, value: () => [state.connected ? pad() : null, null, null, null],
  });
})();
"""


def ci() -> bool:
    return bool(os.environ.get("CI"))


@pytest.fixture(scope="session")
def server(tmp_path_factory):
    """A running server with the short protocol on a fresh SQLite database."""
    workdir = tmp_path_factory.mktemp("frontend-server")
    s = ServerProcess(f"sqlite:///{workdir / 'study.db'}", workdir, protocol="short").start()
    yield s
    s.stop()


@pytest.fixture(scope="session")
def browser():
    from playwright.sync_api import sync_playwright

    if not Path(CHROMIUM).exists():
        if ci():
            pytest.fail(f"{CHROMIUM} is missing (apt-get install chromium)")
        pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium)")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=["--no-sandbox"])
        yield b
        b.close()


@pytest.fixture(scope="session")
def axe() -> str:
    if not AXE.is_file():
        subprocess.run(["bash", str(REPO / "scripts" / "browser-test-deps.sh")], capture_output=True,
                       timeout=300)
    if not AXE.is_file():
        message = f"axe-core is missing ({AXE}); run scripts/browser-test-deps.sh"
        if ci():
            pytest.fail(message)
        pytest.skip(message)
    return AXE.read_text()


@pytest.fixture(scope="session")
def artifacts() -> Path:
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    return ARTIFACTS


VIEWLESS_STUDY = "browser tests without the 3-D view"


@pytest.fixture(scope="session")
def viewless_study(server) -> int:
    """The id of a study of the short protocol whose trials' clock needs no 3-D view."""
    from tests.app.faults.conftest import protocol_file

    text = protocol_file(server.workdir, None, "viewless", page_needs=("input",)).read_text()
    admin = server.admin()
    try:
        r = admin.post("/api/admin/studies", json={"name": VIEWLESS_STUDY, "protocol_yaml": text})
    finally:
        admin.close()
    assert r.status_code == 201, r.text
    return r.json()["id"]


def enrol(server: ServerProcess, code: str | None = None, study_id: int | None = None) -> dict:
    """Enrol a participant in ``study_id`` (default: the first study): {id, code, link, token,
    condition_order}."""
    admin = server.admin()
    try:
        study_id = study_id if study_id is not None else admin.get("/api/admin/studies").json()[0]["id"]
        r = admin.post(f"/api/admin/studies/{study_id}/participants", json={"code": code} if code else {})
    finally:
        admin.close()
    assert r.status_code == 201, r.text
    return r.json()


def no_view(page) -> None:
    """Leave the 3-D view out (software WebGL in a headless browser is slow; the whole-study
    test renders it)."""
    page.route("**/viser/**", lambda route: route.abort())


def wake_pad(page) -> None:
    """Press and let go of a button of the virtual pad, as a participant does when the page
    asks for it (a browser reports a pad only after a press on the page)."""
    page.evaluate("window.__pad.set({buttons: {0: true}})")
    page.wait_for_timeout(100)
    page.evaluate("window.__pad.set({buttons: {0: false}})")


def clock_runs(page, timeout_ms: float = 20_000) -> None:
    """Wait (on the trial screen) until the trial's clock runs: nothing holds it, its note is
    hidden, or the trial is over already (a short one on a loaded machine)."""
    page.wait_for_function("() => { const n = document.querySelector('#clock-note'); "
                           "return n === null || (n.hidden && document.querySelector('#connection.open') !== null); }",
                           timeout=timeout_ms)


def open_first_trial(context, link: str):
    """A new page of ``context`` on a participant's link (of ``viewless_study``), through
    consent and the controller check to the first trial, its session socket open, the pad
    woken and the trial's clock running (the 3-D view left out)."""
    page = context.new_page()
    no_view(page)
    page.goto(link)
    page.check("#consent-box")
    page.get_by_role("button", name="I agree — begin").click()
    page.get_by_role("button", name="The controls work — continue").click()
    page.click("#start-trial")
    page.wait_for_selector("#connection.open")
    wake_pad(page)
    clock_runs(page)
    return page


def participant_context(browser, **options):
    """A browser context as a participant's: a gamepad-capable page on a laptop screen."""
    context = browser.new_context(viewport={"width": 1280, "height": 900}, **options)
    context.add_init_script(VIRTUAL_GAMEPAD)
    context.set_default_timeout(20_000)
    return context


def admin_context(browser, server: ServerProcess):
    """A browser context logged in as the experimenter (through the login page's API)."""
    context = browser.new_context(viewport={"width": 1400, "height": 900}, bypass_csp=True)
    context.set_default_timeout(20_000)
    r = httpx.post(server.url + "/api/admin/login", json={"username": "admin", "password": ADMIN_PASSWORD})
    r.raise_for_status()
    context.add_cookies([{"name": "teleop_admin", "value": r.cookies["teleop_admin"], "url": server.url}])
    return context


def confirm_action(page, action: str) -> str:
    """Answer the page's question before a destructive action with the button ``action``;
    returns the question. The safe choice must have had the focus."""
    dialog = page.locator("dialog.confirm[open]")
    dialog.wait_for()
    assert page.evaluate("document.activeElement.dataset.choice") == "cancel"
    question = dialog.locator("p").inner_text()
    dialog.get_by_role("button", name=action).click()
    return question


def run_axe(page, axe_source: str, name: str) -> list[dict]:
    """axe-core on the page's own document (the 3-D view's frame is viser's client, outside this
    project); returns the serious and critical violations."""
    if not page.evaluate("typeof window.axe !== 'undefined'"):
        page.add_script_tag(content=axe_source)
    result = page.evaluate("""async () => {
        const r = await axe.run({exclude: [["iframe"]]}, {resultTypes: ["violations"]});
        return r.violations.map(v => ({id: v.id, impact: v.impact, help: v.help,
                                       nodes: v.nodes.map(n => n.target.join(" ")).slice(0, 5)}));
    }""")
    return [dict(v, screen=name) for v in result if v["impact"] in ("serious", "critical")]
