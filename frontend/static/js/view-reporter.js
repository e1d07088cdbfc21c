// Runs inside the 3-D view (viser's page, served by the relay with this script first in its
// head, before viser's own): tells the page that embeds it what it draws, and hands it the
// keys typed while the view has the focus. A classic script, not a module: it must run before
// viser's bundle takes requestAnimationFrame.
//
// To its parent, about four times a second: {source: "teleop-study-view", frames: [[t ms,
// draw calls], ...]} (the frames rendered since the last message; a frame of the task scene
// draws dozens of calls, an empty or loading scene a few); and at once for a control key:
// {source: "teleop-study-view", key: {type: "keydown" | "keyup", code, repeat}}. Nothing else
// leaves the view. The embedding page is on another site when it can be (see live-view.js), so
// that the view renders in a process of its own; when it is not, the view shares the page's
// main thread, and its renderer is paced to at most RENDER_SHARE of that thread: after a frame
// that took `spent` ms, display frames are skipped until everything else has had
// `spent * (1 / RENDER_SHARE - 1)` ms.
//
// Where WebGL runs in software (SwiftShader, llvmpipe: no GPU, or none the browser will use),
// the view is made cheaper to draw before viser creates its context (the second part, below):
// a frame of the task scene at full size with antialiasing took hundreds of milliseconds of
// rasterising there (docs/design.md section 3.1, docs/performance.md "bench client"). That runs in every
// tab, the experimenter's included.
(() => {
  "use strict";
  if (window.parent === window) return; // opened on its own (the experimenter's tab): nothing to tell
  const SOURCE = "teleop-study-view";
  const RENDER_SHARE = 0.5;
  const POST_EVERY_MS = 250;
  const KEYS = new Set(["ArrowUp", "ArrowDown", "ArrowLeft", "ArrowRight", "KeyW", "KeyA", "KeyS", "KeyD",
    "Space", "KeyG", "KeyM", "KeyR"]);
  const DRAWS = ["drawElements", "drawArrays", "drawElementsInstanced", "drawArraysInstanced", "drawRangeElements"];

  let draws = 0;
  for (const Ctx of [window.WebGL2RenderingContext, window.WebGLRenderingContext]) {
    if (!Ctx) continue;
    for (const name of DRAWS) {
      const original = Ctx.prototype[name];
      if (typeof original !== "function") continue;
      Ctx.prototype[name] = function (...args) { draws += 1; return original.apply(this, args); };
    }
  }

  let frames = [];
  const request = window.requestAnimationFrame.bind(window);
  let frameTs = null; // the display frame being decided
  let rendered = false;
  let frameStart = 0;
  let frameEnd = 0;
  let resumeAt = 0;
  window.requestAnimationFrame = (callback) => request(function run(ts) {
    if (ts !== frameTs) { // the first callback of a display frame decides for all of them
      if (rendered) {
        resumeAt = frameEnd + (frameEnd - frameStart) * (1 / RENDER_SHARE - 1);
        frames.push([Math.round(frameEnd), draws]);
        draws = 0;
      }
      frameTs = ts;
      frameStart = performance.now();
      rendered = frameStart >= resumeAt;
    }
    if (!rendered) {
      request(run);
      return;
    }
    try {
      callback(ts);
    } finally {
      frameEnd = performance.now();
    }
  });

  const post = (message) => {
    try { window.parent.postMessage({ source: SOURCE, ...message }, "*"); } catch (err) { /* the page is gone */ }
  };
  setInterval(() => {
    if (!frames.length) return;
    post({ frames, now: Math.round(performance.now()) });
    frames = [];
  }, POST_EVERY_MS);

  const onKey = (e) => {
    if (!KEYS.has(e.code) || e.ctrlKey || e.metaKey || e.altKey) return;
    e.preventDefault();
    post({ key: { type: e.type, code: e.code, repeat: Boolean(e.repeat) } });
  };
  window.addEventListener("keydown", onKey, true);
  window.addEventListener("keyup", onKey, true);
  window.addEventListener("blur", () => post({ key: { type: "blur" } }));
})();

// A software renderer rasterises every pixel and every antialiasing sample on the CPUs the page's
// input also needs: without antialiasing, and at half the device pixels per CSS pixel (viser's
// own `fixedDpr` URL setting, read when its bundle starts), a frame costs several times less
// (measured one change at a time by `python -m bench.view_render`; figures in docs/performance.md,
// "bench client"). A GPU is left as it is.
(() => {
  "use strict";
  const SOFTWARE_RENDERER = /swiftshader|llvmpipe|softpipe|software|basic render/i;
  const SOFTWARE_DPR = 0.5;

  const isSoftwareWebGL = () => {
    try {
      const gl = document.createElement("canvas").getContext("webgl2") ||
        document.createElement("canvas").getContext("webgl");
      if (!gl) return false;
      const info = gl.getExtension("WEBGL_debug_renderer_info");
      const name = String(gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
      const lose = gl.getExtension("WEBGL_lose_context");
      if (lose) lose.loseContext();
      return SOFTWARE_RENDERER.test(name);
    } catch (err) {
      return false;
    }
  };
  if (!isSoftwareWebGL()) return;

  const url = new URL(window.location.href);
  if (!url.searchParams.has("fixedDpr")) { // a fixedDpr given in the URL wins
    url.searchParams.set("fixedDpr", String(SOFTWARE_DPR));
    window.history.replaceState(window.history.state, "", url);
  }
  const getContext = HTMLCanvasElement.prototype.getContext;
  HTMLCanvasElement.prototype.getContext = function (kind, attrs) {
    if (kind === "webgl2" || kind === "webgl") {
      attrs = { ...(attrs || {}), antialias: false };
    }
    return getContext.call(this, kind, attrs);
  };

  // viser then tells of the software renderer in a notice over the top left of the view: meant
  // for a developer, it would cover the scene and puzzle a participant, so it is closed (by its
  // own close button) as soon as it shows. Only inside a frame: an experimenter's own tab keeps it.
  if (window.parent === window) return;
  const NOTICE = "Software WebGL rendering detected";
  const closeNotice = () => {
    for (const el of document.querySelectorAll("[role='alert'], .mantine-Notification-root")) {
      if (!el.textContent.includes(NOTICE)) continue;
      const close = el.querySelector("button");
      if (close) close.click(); else el.remove();
      return true;
    }
    return false;
  };
  const watch = new MutationObserver(() => { if (closeNotice()) watch.disconnect(); });
  watch.observe(document.documentElement, { childList: true, subtree: true });
  setTimeout(() => watch.disconnect(), 60_000); // it shows at start-up or not at all
})();
