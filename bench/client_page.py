"""One participant's page in chromium, measured from inside: the browser side of ``bench client``.

An init script (:data:`PAGE_PROBE`) in every frame of the page, the 3-D view's included,
counts WebGL draw calls per animation frame and sends its frames to the bench through a
Playwright binding (:class:`FrameLog`); it also records the clicks on ``#start-trial`` and
puts a virtual gamepad in place of the real one. Nothing here knows how the page builds
its view: a frame shows the scene when it has :data:`SCENE_SHARE` of the steady view's
draw calls. More: docs/performance.md, "bench/client_page.py".
"""

from __future__ import annotations

import contextlib
import json
import re
import time
from dataclasses import dataclass, field
from typing import Any
from urllib.parse import urlsplit

import httpx
import numpy as np

SCENE_SHARE = 0.8  # a frame with this share of the steady view's draw calls shows the scene
CALIBRATION_S = 5.0  # the steady view: the last seconds of the long trial ...
CALIBRATION_FRAMES = 5  # ... or its last frames, when fewer came in those seconds
VIEWPORT = (1280, 900)  # a participant's laptop screen [CSS px]
STICK_PERIOD_S, STICK_RADIUS = 8.0, 0.8  # the virtual stick: a slow circle, well outside any deadzone

BINDING = "__teleopBenchFrames"  # the bench's binding, in every frame of the page
PAGE_PROBE = """
(() => {
  const now = () => Date.now();
  const isTop = window === window.top;
  if (isTop) {
    const mine = window.__teleopBench = { starts: [] };
    document.addEventListener("click", (e) => {
      const t = e.target;
      if (t && t.closest && t.closest("#start-trial")) mine.starts.push(now());
    }, true);
  }
  // draw calls per animation frame: [start, end, draws], flat, sent to the bench (BINDING)
  const id = `${isTop ? "top" : "frame"}:${location.href}:${Math.random().toString(36).slice(2)}`;
  let frames = [];
  const send = () => {
    if (!frames.length || typeof window.BINDING !== "function") return Promise.resolve();
    const out = frames;
    frames = [];
    try { return Promise.resolve(window.BINDING(id, out)).catch(() => {}); } catch (e) { return Promise.resolve(); }
  };
  let cur = { ts: null, start: 0, end: 0, draws: 0 };
  const close = () => { if (cur.draws > 0) frames.push(cur.start, cur.end, cur.draws); cur.draws = 0; };
  window.__teleopBenchFlush = () => send();  // what this window has recorded, now (the frame in progress stays)
  setInterval(send, SEND_EVERY_MS);
  window.addEventListener("pagehide", () => { close(); send(); });
  const raf = window.requestAnimationFrame.bind(window);
  window.requestAnimationFrame = function (cb) {
    return raf((ts) => {
      if (ts !== cur.ts) { close(); cur = { ts, start: now(), end: 0, draws: 0 }; }
      return cb(ts);
    });
  };
  const onDraw = () => { cur.draws += 1; cur.end = now(); if (!cur.start) cur.start = cur.end; };
  for (const C of [window.WebGLRenderingContext, window.WebGL2RenderingContext]) {
    if (!C) continue;
    for (const name of ["drawArrays", "drawElements", "drawArraysInstanced", "drawElementsInstanced",
                        "drawRangeElements"]) {
      const f = C.prototype[name];
      if (typeof f !== "function") continue;
      C.prototype[name] = function (...args) { onDraw(); return f.apply(this, args); };
    }
  }
  // the virtual gamepad: the stick on a circle, read from the clock; button 0 held by press(ms);
  // reported from the first press on this page on, as a browser does
  const pad = { connected: false, until: 0 };
  window.__teleopBenchPad = {
    press(ms) { pad.connected = true; pad.until = performance.now() + ms; },
    get seen() { return pad.connected; },
  };
  const read = () => {
    const t = performance.now();
    const a = 2 * Math.PI * t / (PERIOD_S * 1000);
    const buttons = [];
    for (let i = 0; i < 17; i++) {
      const p = i === 0 && t < pad.until;
      buttons.push({ pressed: p, touched: p, value: p ? 1 : 0 });
    }
    return { id: "Virtual gamepad (STANDARD GAMEPAD)", index: 0, connected: true, mapping: "standard",
             timestamp: t, axes: [RADIUS * Math.cos(a), RADIUS * Math.sin(a), 0, 0], buttons };
  };
  Object.defineProperty(Navigator.prototype, "getGamepads", {
    configurable: true, value: () => [pad.connected ? read() : null, null, null, null],
  });
})();
""".replace("PERIOD_S", repr(STICK_PERIOD_S)).replace("RADIUS", repr(STICK_RADIUS)).replace(
    "SEND_EVERY_MS", "250").replace("BINDING", BINDING)

WEBGL_RENDERER = """() => {
  const gl = document.createElement("canvas").getContext("webgl2");
  if (!gl) return null;
  const e = gl.getExtension("WEBGL_debug_renderer_info");
  return gl.getParameter(e ? e.UNMASKED_RENDERER_WEBGL : gl.RENDERER);
}"""


@dataclass
class Trial:
    """One trial as the page lived it; times in ms since the epoch."""

    step_id: str
    click_ms: float
    end_ms: float = 0.0
    frames: list[tuple[int, float, float, int]] = field(default_factory=list)  # (window, start, end, draws)
    inputs: int = 0  # input messages sent between the click and the end
    pad_presses: int = 0  # presses the page needed to see the pad, from just before the click to the end
    frame_navigated_ms: float | None = None  # a frame of the page (the view) navigated first after the click
    error: str | None = None  # the trial did not end in time (its figures are then up to the give-up)


class InputCounter:
    """``{"type": "input"}`` messages the page sends on any of its WebSockets (Python-side
    arrival times, s since the epoch)."""

    def __init__(self, page) -> None:
        self.times: list[float] = []
        page.on("websocket", self._socket)

    def _socket(self, ws) -> None:
        ws.on("framesent", self._sent)

    def _sent(self, payload: Any) -> None:
        if isinstance(payload, str) and '"input"' in payload:
            try:
                if json.loads(payload).get("type") == "input":
                    self.times.append(time.time())
            except (ValueError, AttributeError):
                pass

    def between(self, start_ms: float, end_ms: float) -> int:
        return sum(1 for t in self.times if start_ms <= t * 1e3 <= end_ms)


class FrameLog:
    """The frames every window of the page has rendered, as the probe sends them through the
    binding (:data:`BINDING`): (window, start, end [ms since the epoch], draw calls), in order of
    arrival; a window is a document in a frame, numbered as it first reports."""

    def __init__(self, context) -> None:
        self.frames: list[tuple[int, float, float, int]] = []
        self.windows: dict[str, int] = {}
        context.expose_binding(BINDING, self._receive)

    def _receive(self, source: Any, window: Any, flat: Any) -> None:
        win = self.windows.setdefault(str(window), len(self.windows))
        if not isinstance(flat, list):
            return
        for i in range(0, len(flat) - 2, 3):
            self.frames.append((win, float(flat[i]), float(flat[i + 1]), int(flat[i + 2])))

    def flush(self, page) -> None:
        """Have every window of the page send what it has recorded (and wait until it arrived)."""
        from playwright.sync_api import Error

        for frame in page.frames:
            with contextlib.suppress(Error):  # a frame that went away meanwhile
                frame.evaluate("() => window.__teleopBenchFlush ? window.__teleopBenchFlush() : null")

    def between(self, start_ms: float, end_ms: float) -> list[tuple[int, float, float, int]]:
        """The frames that ended between ``start_ms`` and ``end_ms``, in order of their end."""
        return sorted((f for f in self.frames if start_ms <= f[2] <= end_ms), key=lambda f: (f[2], f[0]))


class Throttle:
    """CPU throttling at ``rate`` (1: none) for the page's renderer and, as each frame of the page
    navigates, for every frame that a process of its own renders (``Emulation.setCPUThrottlingRate``
    acts on one renderer process). Records the hosts of those out-of-process frames either way."""

    def __init__(self, context, page, rate: float) -> None:
        self.context, self.page, self.rate = context, page, rate
        self.sessions: list[Any] = []
        self.out_of_process: list[str] = []  # host:port of each out-of-process frame, as it navigated
        self.navigations: list[float] = []  # when a frame of the page (not the page) navigated [ms since the epoch]
        if rate != 1:
            self._throttle(context.new_cdp_session(page))
        page.on("framenavigated", self._navigated)

    def _throttle(self, session) -> None:
        session.send("Emulation.setCPUThrottlingRate", {"rate": self.rate})
        self.sessions.append(session)

    def _navigated(self, frame) -> None:
        if frame == self.page.main_frame or frame.url in ("", "about:blank"):
            return
        self.navigations.append(time.time() * 1e3)
        from playwright.sync_api import Error

        try:
            session = self.context.new_cdp_session(frame)
        except Error:  # rendered by its parent's process, throttled with it
            return
        self.out_of_process.append(urlsplit(frame.url).netloc)
        if self.rate != 1:
            self._throttle(session)
        else:
            session.detach()


def press_pad(page, ms: float = 400.0) -> None:
    """Hold the virtual pad's button 0 for ``ms`` on the page and wait until it is released (the
    browser then reports the pad, for the page's life)."""
    page.evaluate(f"window.__teleopBenchPad.press({ms})")
    page.wait_for_timeout(ms + 300)


def pad_seen(page) -> bool:
    """Whether the page's browser reports the virtual pad (a press on this document was made)."""
    from playwright.sync_api import Error

    try:
        return bool(page.evaluate("() => Boolean(window.__teleopBenchPad && window.__teleopBenchPad.seen)"))
    except Error:  # between two documents
        return False


def reach_start(page, timeout_s: float = 120.0) -> None:
    """From wherever the participant's page is to an enabled Start button of the next trial:
    consent, the controller check (the pad's button pressed first), and any other step a
    page may add that a button with "continue" or "begin" in its name passes."""
    deadline = time.monotonic() + timeout_s
    pressed_at = 0.0
    go_on = re.compile(r"continue|begin|next|ready", re.IGNORECASE)
    while time.monotonic() < deadline:
        start = page.locator("#start-trial")
        if start.count() and start.first.is_visible() and start.first.is_enabled():
            return
        consent = page.locator("#consent-box")
        if consent.count() and consent.first.is_visible():
            consent.first.check()
            page.get_by_role("button", name=re.compile(r"agree", re.IGNORECASE)).first.click()
            page.wait_for_timeout(300)
            continue
        if time.monotonic() - pressed_at > 3.0:  # a check or prompt may wait for a press
            press_pad(page)
            pressed_at = time.monotonic()
        button = page.get_by_role("button", name=go_on)
        if button.count() and button.first.is_visible() and button.first.is_enabled():
            button.first.click()
        page.wait_for_timeout(300)
    raise TimeoutError(f"no Start button within {timeout_s:g} s; the page says: "
                       f"{page.locator('main').inner_text()[:300]!r}")


def run_trial(page, http: httpx.Client, token: str, inputs: InputCounter, frames: FrameLog,
              timeout_s: float) -> Trial:
    """Press Start (the pad pressed first if the page does not see it: its clock waits for a
    controller) and wait until the server says the trial is over (the page's events are handled
    while waiting; a page that lost the pad, a new document, gets a press again); after
    ``timeout_s`` give up, with the page's words as the error."""
    state = http.get(f"/api/p/{token}/state").json()
    step_id = state["step"]["id"]
    presses = 0
    if not pad_seen(page):
        press_pad(page)
        presses += 1
    starts = page.evaluate("window.__teleopBench.starts.length")
    page.click("#start-trial")
    deadline, seen_running, error = time.monotonic() + timeout_s, False, None
    checked = time.monotonic()
    while True:
        page.wait_for_timeout(200)
        s = http.get(f"/api/p/{token}/state").json()
        if s.get("running"):
            seen_running = True
        elif seen_running or (s.get("step") or {}).get("id") != step_id:
            break
        if time.monotonic() - checked > 1.0:
            checked = time.monotonic()
            if not pad_seen(page):
                press_pad(page)
                presses += 1
        if time.monotonic() > deadline:
            words = " ".join(page.locator("main").inner_text().split())
            error = (f"trial {step_id} did not end within {timeout_s:g} s of its start (running: {seen_running}); "
                     f"the page says: {words[:500]!r}")
            break
    end_ms = time.time() * 1e3
    frames.flush(page)
    click_ms = float(page.evaluate(f"window.__teleopBench.starts[{starts}]"))
    trial = Trial(step_id=step_id, click_ms=click_ms, end_ms=end_ms, frames=frames.between(click_ms, end_ms))
    trial.inputs = inputs.between(trial.click_ms, end_ms)
    trial.pad_presses = presses
    trial.error = error
    return trial


def steady_draws(trial: Trial) -> float | None:
    """The fully loaded view's draw calls per frame: the median of the trial's last seconds, or
    of its last :data:`CALIBRATION_FRAMES` frames when fewer came in them (a loaded machine's
    software WebGL can take seconds per frame)."""
    tail = [f[3] for f in trial.frames if f[2] >= trial.end_ms - CALIBRATION_S * 1e3]
    if len(tail) < CALIBRATION_FRAMES:
        tail = [f[3] for f in trial.frames[-CALIBRATION_FRAMES:]]
    return float(np.median(tail)) if tail else None


def trial_figures(trial: Trial, threshold: float | None) -> dict[str, Any]:
    """Start to the first frame with ``threshold`` draw calls or more, render and send rates."""
    shown = next((f for f in trial.frames if threshold is not None and f[3] >= threshold), None)
    seconds = max(trial.end_ms - trial.click_ms, 1e-9) / 1e3
    out: dict[str, Any] = {
        "step_id": trial.step_id, "seconds": round(seconds, 3),
        "first_frame_s": None if shown is None else round((shown[2] - trial.click_ms) / 1e3, 3),
        "first_frame_at_ms": None if shown is None else shown[2],
        "error": trial.error, "frames": len(trial.frames), "inputs": trial.inputs,
        "pad_presses": trial.pad_presses, "windows": len({f[0] for f in trial.frames}), "click_ms": trial.click_ms,
        # the server's part of a new view: from the click until the page opened the view (None: kept open)
        "frame_navigated_s": None if trial.frame_navigated_ms is None
        else round((trial.frame_navigated_ms - trial.click_ms) / 1e3, 3),
        "send_rate_hz": round(trial.inputs / seconds, 2),
        "render_fps_trial": round(len(trial.frames) / seconds, 2),
        # how long a frame holds its renderer: its first callback to its last draw call [ms], median
        "frame_ms_median": round(float(np.median([f[2] - f[1] for f in trial.frames])), 1) if trial.frames else None,
        # the first frames after Start: (s after the click, draw calls, window), to see how the view came up
        "first_frames": [(round((f[2] - trial.click_ms) / 1e3, 3), f[3], f[0]) for f in trial.frames[:12]],
    }
    if shown is not None:
        after = [f for f in trial.frames if f[2] >= shown[2]]
        span = (trial.end_ms - shown[2]) / 1e3
        out["render_fps"] = round((len(after) - 1) / span, 2) if span > 1.0 and len(after) > 1 else None
    else:
        out["render_fps"] = None
    return out


def measure_participant(browser, url: str, link: str, token: str, *, throttle: float, trial_s: tuple[float, float],
                        viewport: tuple[int, int] = VIEWPORT, timeout_s: float = 180.0) -> dict[str, Any]:
    """A fresh context on the participant's ``link``: through to the first trial, both trials
    with the view rendering and the stick moving, at CPU throttling ``throttle`` (1: none), in a
    window of ``viewport`` (width, height) [CSS px] (software WebGL's cost grows with the pixels).
    Returns the per-trial figures (the samples are judged later, from the export)."""
    context = browser.new_context(viewport={"width": viewport[0], "height": viewport[1]})
    frames = FrameLog(context)  # the binding first: the probe finds it in every new document
    context.add_init_script(PAGE_PROBE)
    context.set_default_timeout(60_000)
    try:
        page = context.new_page()
        throttled = Throttle(context, page, throttle)
        inputs = InputCounter(page)
        page.goto(link)
        trials = []
        with httpx.Client(base_url=url, timeout=30.0) as http:
            for seconds in trial_s:
                reach_start(page, timeout_s)
                trials.append(run_trial(page, http, token, inputs, frames, seconds + timeout_s))
                trials[-1].frame_navigated_ms = next(
                    (t for t in throttled.navigations if trials[-1].click_ms <= t <= trials[-1].end_ms), None)
                if trials[-1].error:  # the next trial cannot start
                    break
        steady = steady_draws(trials[-1]) or steady_draws(trials[0])
        threshold = None if steady is None else SCENE_SHARE * steady
        return {"throttle": throttle, "viewport": list(viewport), "steady_draws": steady,
                "scene_threshold_draws": threshold, "error": next((t.error for t in trials if t.error), None),
                "out_of_process_frames": sorted(set(throttled.out_of_process)), "windows": len(frames.windows),
                "trials": [trial_figures(t, threshold) for t in trials]}
    finally:
        context.close()
