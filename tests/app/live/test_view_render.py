"""The participant's 3-D view renders fast enough to steer by in software WebGL.

The task scene through the relay, with the view reporter first in viser's page as the
app serves it, in Debian's chromium (headless: SwiftShader), the arm moving: the view
asks for a context without antialiasing, at half the pixels, and renders well above what viser's default drew
here (0.3-0.6 frames/s;
about 14 to 19 frames/s with the participant's view on this 2-core machine at load 2 to 6, docs/performance.md
"bench client"). The floor, 4 frames/s, holds on a loaded machine and fails if the
shadows, the environment map or the full-size antialiased canvas come back (each alone
kept the view under 2.1 frames/s).
"""

from __future__ import annotations

import shutil

import pytest
import viser
from fastapi import FastAPI
from fastapi.staticfiles import StaticFiles

from app.api.routes.viser_relay import viser_relay_router
from app.sim.viewer.stream import SceneStream, hide_gui
from app.sim.world import World
from bench.view_render import PROBE, VIEWPORT, MovingArm
from tests.app.live.conftest import serve
from tests.conftest import REPO

CHROMIUM = "/usr/bin/chromium"
KEY = "0123456789abcdef0123456789abcdef"
FLOOR_FPS = 4.0
SCENE_DRAWS = 20  # live-view.js SCENE_MIN_DRAWS

CANVAS = """() => {  // viser's 3-D canvas: the largest one that has a WebGL context (the probe's list)
  const gl = window.__glContexts.filter(g => g.canvas.isConnected)
    .sort((a, b) => b.canvas.clientWidth - a.canvas.clientWidth)[0];
  return gl ? {attrs: gl.getContextAttributes(), width: gl.drawingBufferWidth, css: gl.canvas.clientWidth,
               search: location.search} : null;
}"""


@pytest.mark.slow
@pytest.mark.skipif(shutil.which(CHROMIUM) is None, reason="Debian's chromium is not installed")
def test_the_participants_view_renders_above_a_floor_in_software_webgl():
    playwright = pytest.importorskip("playwright.sync_api")
    world = World()
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    app = FastAPI()
    app.mount("/static", StaticFiles(directory=REPO / "frontend" / "static"), name="static")
    app.include_router(viser_relay_router(lambda key: server.get_port() if key == KEY else None,
                                          head_script="/static/js/view-reporter.js"))
    try:
        hide_gui(server)
        stream = SceneStream(server, world)  # a participant's view
        with MovingArm(world, stream), serve(app) as port, playwright.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=["--no-sandbox"])
            try:
                page = browser.new_page(viewport={"width": VIEWPORT[0], "height": VIEWPORT[1]})
                page.add_init_script(PROBE.replace("__ATTRS__", "{}"))
                page.goto(f"http://127.0.0.1:{port}/viser/{KEY}/")
                page.wait_for_function(f"window.__viewFrames.some(f => f[2] >= {SCENE_DRAWS})", timeout=60_000)
                page.wait_for_timeout(2000)
                t0 = page.evaluate("performance.now()")
                page.wait_for_timeout(8000)
                t1 = page.evaluate("performance.now()")
                frames = page.evaluate(f"window.__viewFrames.filter(f => f[0] >= {t0} && f[0] < {t1} "
                                       f"&& f[2] >= {SCENE_DRAWS}).length")
                canvas = page.evaluate(CANVAS)
                renderer = page.evaluate("""() => {
                    const gl = document.createElement("canvas").getContext("webgl2");
                    const e = gl.getExtension("WEBGL_debug_renderer_info");
                    return gl.getParameter(e.UNMASKED_RENDERER_WEBGL); }""")
            finally:
                browser.close()
    finally:
        server.stop()
    assert "SwiftShader" in renderer, renderer  # what this test is about
    assert canvas is not None
    assert canvas["attrs"]["antialias"] is False
    assert "fixedDpr=0.5" in canvas["search"]
    assert canvas["width"] == pytest.approx(0.5 * canvas["css"], abs=2)  # half the pixels
    fps = frames / ((t1 - t0) / 1000)
    print(f"view: {fps:.1f} frames/s in software WebGL")
    assert fps >= FLOOR_FPS, fps
