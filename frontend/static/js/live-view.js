// The live 3-D view: the session's viser page in a frame, opened once per session and kept
// (a trial's reset moves bodies; it never loads the scene again), with what the page needs
// to know of it: whether it shows the scene, and its render rate.
//
// The view is loaded from another site than the page where there is one for this server
// (the server's TELEOP_STUDY_VIEW_URL, a second host name of it; without it, a page on
// 127.0.0.1 loads the view from localhost, and the other way round), so that the
// browser renders it in a process of its own: in software WebGL one frame of the view can
// hold a main thread for a second, and the page's input must never wait for it. The view
// tells the page what it draws (view-reporter.js, which the relay puts into viser's page):
// frames and their WebGL draw calls. An empty or loading viser scene draws a few calls
// (grid, background); the task scene draws dozens (the robot's links, the table, the cup,
// about 45 here): a frame with at least SCENE_MIN_DRAWS calls shows the scene. Keys typed
// while the view has the focus are handed to the page's keyboard.

import { h } from "./dom.js";

export const SCENE_MIN_DRAWS = 20;
const FPS_WINDOW_MS = 3000;
const SHOWN_WITHIN_MS = 5000; // the view counts as shown while a scene frame is this recent (a slow one draws one a second)
const SOURCE = "teleop-study-view";
const LOOPBACK_ALIAS = { "127.0.0.1": "localhost", localhost: "127.0.0.1" };

/** The URL of the view at `path`: a whole URL as it is (the server's TELEOP_STUDY_VIEW_URL);
 * a path on the other loopback name when the page is on one, else here. */
export function viewUrl(path, loc = window.location) {
  if (/^https?:\/\//.test(path)) return path;
  const alias = LOOPBACK_ALIAS[loc.hostname];
  return alias ? `${loc.protocol}//${alias}${loc.port ? `:${loc.port}` : ""}${path}` : path;
}

export class LiveView {
  /** `controls`: keys typed while the frame has the focus still reach their keyboard. */
  constructor(controls, title = "Live 3-D view of the robot and the table") {
    this.controls = controls;
    this.title = title;
    this.element = h("div", { class: "view-frame" },
      h("div", { class: "view-placeholder" }, "Loading the 3-D view…"));
    this.frame = null;
    this.path = null;
    this.frames = []; // [time the page heard it ms, the view's frame time ms, draw calls]
    this.lastSceneAt = -Infinity;
    window.addEventListener("message", (event) => this.onMessage(event));
  }

  /** Open the view at `path` (once; a new path, a new session, opens a new frame). */
  show(path) {
    if (!path || path === this.path) return;
    this.path = path;
    this.frames = [];
    this.lastSceneAt = -Infinity;
    this.frame = h("iframe", { src: viewUrl(path), title: this.title });
    this.element.replaceChildren(this.frame);
  }

  onMessage(event) {
    const data = event.data;
    if (!this.frame || event.source !== this.frame.contentWindow || !data || data.source !== SOURCE) return;
    const now = performance.now();
    if (Array.isArray(data.frames)) {
      for (const [t, draws] of data.frames) {
        if (!Number.isFinite(t) || !Number.isFinite(draws)) continue;
        this.frames.push([now, t, draws]);
        if (draws >= SCENE_MIN_DRAWS) this.lastSceneAt = now;
      }
      while (this.frames.length && this.frames[0][0] < now - FPS_WINDOW_MS) this.frames.shift();
    } else if (data.key && typeof data.key === "object") {
      this.key(data.key);
    }
  }

  /** A key from the view, given to the page's keyboard as if typed here. */
  key({ type, code, repeat }) {
    const keyboard = this.controls.keyboard;
    if (type === "blur") return keyboard.onBlur();
    if (typeof code !== "string") return;
    const event = { code, repeat: Boolean(repeat), target: null, ctrlKey: false, metaKey: false, altKey: false,
                    preventDefault() {} };
    if (type === "keydown") keyboard.keydown(event);
    else if (type === "keyup") keyboard.keyup(event);
  }

  /** The view's frames per second over the last few seconds, or null before two frames. */
  get fps() {
    const n = this.frames.length;
    if (n < 2) return null;
    const span = this.frames[n - 1][1] - this.frames[0][1];
    return span > 0 ? ((n - 1) * 1000) / span : null;
  }

  /** The view shows the scene now: visible on the page and rendering it. */
  get shown() {
    const visible = this.element.isConnected && this.element.offsetParent !== null;
    return visible && performance.now() - this.lastSceneAt < SHOWN_WITHIN_MS;
  }
}
