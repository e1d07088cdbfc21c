// The live 3-D view: the session's viser page in a frame, opened once per session and kept
// (a trial's reset moves bodies; it never loads the scene again), with what the page needs
// to know of it: whether it shows the scene, and its render rate.
//
// The frame is same-origin (the server relays viser), so this page can watch it: it counts
// the frame's animation frames (the render rate) and its WebGL draw calls per frame. An
// empty or loading viser scene draws a few calls (grid, background); the task scene draws
// dozens (the robot's links, the table, the cup): a frame with at least SCENE_MIN_DRAWS
// calls shows the scene.

import { h } from "./dom.js";

export const SCENE_MIN_DRAWS = 20;
const FPS_WINDOW_MS = 2000;
const SHOWN_WITHIN_MS = 3000; // the view counts as shown while a scene frame is this recent (a slow one draws 1 a second)
const DRAWS = ["drawElements", "drawArrays", "drawElementsInstanced", "drawArraysInstanced",
  "drawRangeElements"];

/**
 * Watch and pace the frames of `win` (a same-origin frame's window): count its WebGL draw
 * calls, call `onFrame(time ms, draw calls of the frame)` for each frame it renders, and
 * hold its renderer to at most RENDER_SHARE of the main thread. The frame shares this page's
 * main thread, and in software WebGL one frame can hold it for a tenth of a second or more
 * (three.js waits on the rasteriser); at the display's rate the page's own timers, the
 * input's among them, would hardly run. So after a frame that took `spent` ms the next
 * display frame is skipped until the main thread has had `spent * (1 / RENDER_SHARE - 1)` ms
 * for everything else: a fast renderer still draws every display frame, a slow one fewer,
 * and the input is never starved. Returns a function that stops the watching (the pacing
 * stays for the frame's life: its renderer holds the wrapped functions).
 */
export const RENDER_SHARE = 0.5;

function watchFrames(win, onFrame) {
  let draws = 0;
  for (const Ctx of [win.WebGL2RenderingContext, win.WebGLRenderingContext]) {
    if (!Ctx) continue;
    for (const name of DRAWS) {
      const original = Ctx.prototype[name];
      if (typeof original !== "function" || original.__counted) continue;
      const counted = function (...args) { draws += 1; return original.apply(this, args); };
      counted.__counted = true;
      Ctx.prototype[name] = counted;
    }
  }
  let stopped = false;
  const request = win.requestAnimationFrame.bind(win);
  const cancel = win.cancelAnimationFrame.bind(win);
  const handles = new Map(); // our id -> the browser's id of its pending request
  let nextId = 1;
  let frameTs = null; // the display frame being decided
  let rendered = false; // whether it renders
  let frameStart = 0;
  let frameEnd = 0; // [ms, performance.now()] of the rendering callbacks of the last frame
  let resumeAt = 0; // no frame renders before this
  win.requestAnimationFrame = (callback) => {
    const id = nextId++;
    const run = (ts) => {
      if (!handles.has(id)) return;
      if (ts !== frameTs) { // the first callback of a display frame decides for all of them
        if (rendered) {
          resumeAt = frameEnd + (frameEnd - frameStart) * (1 / RENDER_SHARE - 1);
          if (!stopped) onFrame(frameEnd, draws);
          draws = 0;
        }
        frameTs = ts;
        frameStart = performance.now();
        rendered = frameStart >= resumeAt;
      }
      if (!rendered) {
        handles.set(id, request(run));
        return;
      }
      handles.delete(id);
      try {
        callback(ts);
      } finally {
        frameEnd = performance.now();
      }
    };
    handles.set(id, request(run));
    return id;
  };
  win.cancelAnimationFrame = (id) => {
    const handle = handles.get(id);
    if (handle !== undefined) cancel(handle);
    handles.delete(id);
  };
  return () => { stopped = true; };
}

export class LiveView {
  /** `controls`: keys typed while the frame has the focus still reach them. */
  constructor(controls, title = "Live 3-D view of the robot and the table") {
    this.controls = controls;
    this.title = title;
    this.element = h("div", { class: "view-frame" },
      h("div", { class: "view-placeholder" }, "Loading the 3-D view…"));
    this.frame = null;
    this.path = null;
    this.frames = []; // [time ms, draw calls] of the last FPS_WINDOW_MS
    this.lastSceneAt = -Infinity;
    this.stopWatching = null;
  }

  /** Open the view at `path` (once; a new path, a new session, opens a new frame). */
  show(path) {
    if (!path || path === this.path) return;
    if (this.stopWatching) this.stopWatching();
    this.path = path;
    this.frames = [];
    this.lastSceneAt = -Infinity;
    const frame = h("iframe", { src: path, title: this.title, allow: "gamepad" });
    frame.addEventListener("load", () => {
      let win;
      try { win = frame.contentWindow; } catch (err) { return; }
      try { this.controls.keyboard.attach(win); } catch (err) { /* not reachable */ }
      try {
        this.stopWatching = watchFrames(win, (t, draws) => this.onFrame(t, draws));
      } catch (err) { /* not same-origin: the view cannot be watched */ }
    });
    this.frame = frame;
    this.element.replaceChildren(frame);
  }

  onFrame(t, draws) {
    this.frames.push([t, draws]);
    while (this.frames.length && this.frames[0][0] < t - FPS_WINDOW_MS) this.frames.shift();
    if (draws >= SCENE_MIN_DRAWS) this.lastSceneAt = t;
  }

  /** The view's frames per second over the last two seconds, or null before any frame. */
  get fps() {
    const n = this.frames.length;
    if (n < 2) return null;
    const span = this.frames[n - 1][0] - this.frames[0][0];
    return span > 0 ? ((n - 1) * 1000) / span : null;
  }

  /** The view shows the scene now: visible on the page and rendering it. */
  get shown() {
    const visible = this.element.isConnected && this.element.offsetParent !== null;
    return visible && performance.now() - this.lastSceneAt < SHOWN_WITHIN_MS;
  }
}
