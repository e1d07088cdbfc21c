"""The 3-D view's render rate in chromium, per view setting, side by side.

``python -m bench.view_render [--seconds 20] [--repeats 3] [--variants a,b] [--json OUT]``
opens the task scene's viser view in Debian's chromium (headless, software WebGL) and
counts the frames it renders; each variant changes one thing of the view (its
:class:`~app.sim.viewer.style.ViewStyle`, viser's pixel ratio, antialiasing). The figures,
medians over the runs: ``fps``, ``draws``, ``js_ms``, ``first_s``.
What each is, and the options: docs/performance.md, "bench/view_render.py".
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import statistics
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import viser

from app.sim.viewer.stream import SceneStream, hide_gui
from app.sim.viewer.style import PARTICIPANT, VISER_DEFAULT, ViewStyle
from app.sim.world import World

CHROMIUM = "/usr/bin/chromium"
REPORTER = Path(__file__).resolve().parents[1] / "frontend" / "static" / "js" / "view-reporter.js"
VIEWPORT = (944, 708)  # the trial screen's view on a 1280x900 screen [CSS px]
MIN_DRAWS = 20  # a frame with fewer draw calls does not show the scene (live-view.js SCENE_MIN_DRAWS)

#: what a variant's name may combine, joined by "+": "no-shadows+no-env+dpr0.5"
CHANGES = {
    "no-shadows": "the default light casts no shadows, the meshes neither cast nor receive any",
    "no-env": "no environment map (image-based lighting); an ambient light instead",
    "task-shadows": "shadows cast only by the hand, the fingers and the cup, received only by static bodies",
    "toon3": "MeshToonMaterial (3 tones) instead of MeshStandardMaterial",
    "flat": "flat shading",
    "cluster<mm>": "meshes simplified by vertex clustering at a cell of mm millimetres",
    "min<faces>": "parts of at most this many faces are not simplified",
    "dpr<x>": "viser's fixedDpr URL parameter: the canvas at x device pixels per CSS pixel",
    "no-aa": "the WebGL context without antialiasing (MSAA)",
    "no-pdb": "the WebGL context without preserveDrawingBuffer (viser asks for it, for screenshots)",
}
TASK_CASTERS = frozenset({"hand", "left_finger", "right_finger", "cup"})
DEFAULT_VARIANTS = (  # each change alone on viser's default, then one after the other
    "viser", "no-shadows", "no-env", "toon3", "cluster8", "no-aa", "no-pdb", "dpr0.5",
    "no-shadows+no-env", "no-shadows+no-env+toon3", "no-shadows+no-env+cluster8", "no-shadows+no-env+no-aa",
    "no-shadows+no-env+no-aa+no-pdb", "no-shadows+no-env+no-aa+no-pdb+dpr0.5", "participant")


def variant(name: str) -> tuple[ViewStyle, float | None, dict[str, bool]]:
    """(style, fixedDpr or None, WebGL context attributes to force) of a variant: "viser"
    (what viser draws by default), "participant" (a participant's view: its style, and
    the project's view reporter in the page, which makes a software renderer's frames
    cheaper, :data:`REPORTER`), either followed by changes joined by "+"
    ("participant+min4000"), or changes of viser's default joined by "+"."""
    changes = name.split("+")
    base = changes.pop(0) if changes[0] in ("viser", "participant") else "viser"
    style, dpr, attrs = (VISER_DEFAULT if base == "viser" else PARTICIPANT), None, {}
    for change in changes:
        if change == "no-shadows":
            style = dataclasses.replace(style, shadows=False)
        elif change == "no-env":
            style = dataclasses.replace(style, environment=None, ambient=1.0)
        elif change == "task-shadows":
            style = dataclasses.replace(style, shadows=True, shadow_casters=TASK_CASTERS)
        elif change == "toon3":
            style = dataclasses.replace(style, material="toon3")
        elif change == "flat":
            style = dataclasses.replace(style, flat_shading=True)
        elif change.startswith("cluster"):
            style = dataclasses.replace(style, simplify_cell=float(change[7:]) / 1000.0)
        elif change.startswith("min"):
            style = dataclasses.replace(style, simplify_min_faces=int(change[3:]))
        elif change.startswith("dpr"):
            dpr = float(change[3:])
        elif change == "no-aa":
            attrs["antialias"] = False
        elif change == "no-pdb":
            attrs["preserveDrawingBuffer"] = False
        else:
            raise ValueError(f"unknown change {change!r} in variant {name!r}; known: viser, participant, "
                             f"or {', '.join(CHANGES)} joined by '+'")
    return style, dpr, attrs


PROBE = """
(() => {
  const FORCE = __ATTRS__;  // context attributes to force; the WebGL contexts made: __glContexts
  const contexts = window.__glContexts = [];
  const get = HTMLCanvasElement.prototype.getContext;
  HTMLCanvasElement.prototype.getContext = function (kind, attrs) {
    const gl = kind === "webgl2" || kind === "webgl";
    const ctx = get.call(this, kind, gl ? { ...(attrs || {}), ...FORCE } : attrs);
    if (gl && ctx && !contexts.includes(ctx)) contexts.push(ctx);
    return ctx;
  };
  const out = window.__viewFrames = [];
  let cur = null;
  for (const Ctx of [window.WebGL2RenderingContext, window.WebGLRenderingContext]) {
    for (const name of ["drawElements", "drawArrays", "drawElementsInstanced", "drawArraysInstanced",
                        "drawRangeElements"]) {
      const f = Ctx && Ctx.prototype[name];
      if (typeof f !== "function") continue;
      Ctx.prototype[name] = function (...a) {
        const t = performance.now();
        if (cur) { cur.draws += 1; if (!cur.first) cur.first = t; cur.last = t; }
        return f.apply(this, a);
      };
    }
  }
  const raf = window.requestAnimationFrame.bind(window);
  window.requestAnimationFrame = (cb) => raf((ts) => {
    if (!cur || cur.ts !== ts) {
      if (cur && cur.draws) out.push([cur.first, cur.last, cur.draws]);
      cur = { ts, first: 0, last: 0, draws: 0 };
    }
    return cb(ts);
  });
})();
"""


class MovingArm:
    """The world on its own thread: the arm's joints on a slow sine, one push per control step."""

    def __init__(self, world: World, stream: SceneStream) -> None:
        self.world, self.stream = world, stream
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        period, t0 = self.world.dt, time.perf_counter()
        phase = np.arange(7) * 0.7
        next_at = t0
        while not self._stop.is_set():
            t = time.perf_counter() - t0
            self.world.step(0.25 * np.sin(2 * np.pi * t / 6.0 + phase))
            self.stream.push()
            next_at += period
            time.sleep(max(0.0, next_at - time.perf_counter()))

    def __enter__(self) -> MovingArm:  # noqa: PYI034
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=5)


def load() -> float:
    return os.getloadavg()[0]


def run_variant(browser, name: str, *, seconds: float, throttle: float, viewport: tuple[int, ...],
                screenshot: Path | None) -> dict[str, Any]:
    style, dpr, attrs = variant(name)
    world = World()
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        hide_gui(server)
        stream = SceneStream(server, world, style=style)
        with MovingArm(world, stream):
            context = browser.new_context(viewport={"width": viewport[0], "height": viewport[1]})
            if name.split("+")[0] == "participant":  # as the relay serves the page: the reporter first
                context.add_init_script(REPORTER.read_text())
            context.add_init_script(PROBE.replace("__ATTRS__", json.dumps(attrs)))
            page = context.new_page()
            if throttle != 1:
                cdp = context.new_cdp_session(page)
                cdp.send("Emulation.setCPUThrottlingRate", {"rate": throttle})
            url = f"http://127.0.0.1:{server.get_port()}/" + (f"?fixedDpr={dpr}" if dpr else "")
            load_before = load()
            start = time.monotonic()
            page.goto(url)
            first = None
            deadline = start + 120
            while time.monotonic() < deadline:
                n = page.evaluate(f"window.__viewFrames.filter(f => f[2] >= {MIN_DRAWS}).length")
                if n:
                    first = time.monotonic() - start
                    break
                time.sleep(0.1)
            time.sleep(2.0)  # shaders compiled, the environment map loaded
            t0 = page.evaluate("performance.now()")
            time.sleep(seconds)
            t1 = page.evaluate("performance.now()")
            frames = page.evaluate(f"window.__viewFrames.filter(f => f[0] >= {t0} && f[0] < {t1})")
            scene = [f for f in frames if f[2] >= MIN_DRAWS]
            if screenshot is not None:
                screenshot.mkdir(parents=True, exist_ok=True)
                page.screenshot(path=str(screenshot / f"{name}.png"))
            context.close()
    finally:
        server.stop()
    return {"variant": name, "fps": len(scene) / ((t1 - t0) / 1000.0),
            "draws": statistics.median([f[2] for f in scene]) if scene else None,
            "js_ms": statistics.median([f[1] - f[0] for f in scene]) if scene else None,
            "first_s": first, "load": [load_before, load()], "throttle": throttle}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.view_render", description=__doc__.splitlines()[0])
    ap.add_argument("--variants", default=",".join(DEFAULT_VARIANTS),
                    help="comma-separated: viser, participant, or changes joined by '+': "
                         + "; ".join(f"{k}: {v}" for k, v in CHANGES.items()))
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--throttle", type=float, default=1.0)
    ap.add_argument("--viewport", default=f"{VIEWPORT[0]}x{VIEWPORT[1]}")
    ap.add_argument("--screenshot", type=Path, default=None)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    names = [n.strip() for n in args.variants.split(",") if n.strip()]
    for n in names:
        try:
            variant(n)
        except ValueError as err:
            ap.error(str(err))
    viewport = tuple(int(x) for x in args.viewport.split("x"))
    from playwright.sync_api import sync_playwright

    runs: list[dict[str, Any]] = []
    with sync_playwright() as p:
        for r in range(args.repeats):
            for name in names:
                browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=["--no-sandbox"])
                try:
                    run = run_variant(browser, name, seconds=args.seconds, throttle=args.throttle,
                                      viewport=viewport, screenshot=args.screenshot if r == 0 else None)
                finally:
                    browser.close()
                runs.append(run)
                print(json.dumps(run), flush=True)
    print(f"\n{'variant':20s} {'fps':>6s} {'draws':>6s} {'js_ms':>7s} {'first_s':>8s}  load")
    summary: dict[str, dict[str, Any]] = {}
    for name in names:
        mine = [r for r in runs if r["variant"] == name]

        def med(key: str, mine: list[dict[str, Any]] = mine) -> float | None:
            vals = [r[key] for r in mine if r[key] is not None]
            return statistics.median(vals) if vals else None

        summary[name] = {k: med(k) for k in ("fps", "draws", "js_ms", "first_s")}
        loads = [x for r in mine for x in r["load"]]
        summary[name]["load"] = [min(loads), max(loads)]
        s = summary[name]
        def fmt(v: float | None, d: int) -> str:
            return "-" if v is None else f"{v:.{d}f}"

        print(f"{name:20s} {fmt(s['fps'], 2):>6s} {fmt(s['draws'], 0):>6s} {fmt(s['js_ms'], 1):>7s} "
              f"{fmt(s['first_s'], 1):>8s}  {min(loads):.1f}-{max(loads):.1f}")
    if args.json is not None:
        args.json.write_text(json.dumps({"runs": runs, "summary": summary, "seconds": args.seconds,
                                         "throttle": args.throttle, "viewport": viewport}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
