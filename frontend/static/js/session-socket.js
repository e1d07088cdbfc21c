// The participant's live connection: WebSocket /ws/session/{token} (see app/live/input.py);
// the experimenter's recording page uses the same protocol on its own path (/ws/demo/{key}).
//
// Sends an input message per call of sendInput (the input pump calls it 60 times a second,
// see input-pump.js): {"type": "input", seq, t, axes [x, y], buttons {gripper, reset, mode},
// enable (the enabling button held: a real robot moves only then)}
// where the buttons are PRESS COUNTERS since this connection opened (they restart at 0 on
// every new connection); and the page's report of itself per call of sendPage: {"type":
// "page", view, input, render_fps}. Pings once a second and reports the round trip it measured; tells the server
// when the page is hidden (the robot stops). Reconnects by itself after a drop, with a
// growing pause (0.5 s up to 5 s); a connection that stays silent for 3 s counts as dropped.
// Events: "change" (state: connecting | open | reconnecting | closed), "status" (detail: the
// server's status message), "control" (detail: {active, message}: another tab of this link
// took control, or this one has it back), "open", "ended" (the server refused the link or
// the session).

import { BUTTON_NAMES } from "./meta.js";

const PING_EVERY_MS = 1000;
const SILENT_MS = 3000;
const RETRY_MIN_MS = 500;
const RETRY_MAX_MS = 5000;
// the link is not valid / the session is over / not logged in (the experimenter's socket)
const NO_RETRY = new Set([4404, 4409, 4401]);

export class SessionSocket extends EventTarget {
  /** `token`: the participant's link token; or `{path: "/ws/..."}` for another socket of this protocol. */
  constructor(token) {
    super();
    const path = typeof token === "object" && token !== null ? token.path : `/ws/session/${encodeURIComponent(token)}`;
    this.url = `${location.protocol === "https:" ? "wss" : "ws"}://${location.host}${path}`;
    this.state = "closed";
    this.ws = null;
    this.retryMs = RETRY_MIN_MS;
    this.timers = [];
    this.rttMs = null;
    this.lastMessageAt = 0;
    this.stopped = true;
    this.onVisibility = () => this.sendVisibility();
    this.onPageHide = () => this.close();
  }

  start() {
    if (!this.stopped) return;
    this.stopped = false;
    document.addEventListener("visibilitychange", this.onVisibility);
    window.addEventListener("pagehide", this.onPageHide);
    this.connect();
  }

  setState(state) {
    if (this.state === state) return;
    this.state = state;
    this.dispatchEvent(new CustomEvent("change", { detail: state }));
  }

  connect() {
    this.clearTimers();
    this.setState(this.ws === null && this.retryMs === RETRY_MIN_MS ? "connecting" : "reconnecting");
    let ws;
    try {
      ws = new WebSocket(this.url);
    } catch (err) {
      this.retry();
      return;
    }
    this.ws = ws;
    this.seq = 0;
    this.counts = Object.fromEntries(BUTTON_NAMES.map((name) => [name, 0]));
    ws.onopen = () => {
      if (this.ws !== ws) return;
      this.retryMs = RETRY_MIN_MS;
      this.lastMessageAt = performance.now();
      this.setState("open");
      this.sendVisibility();
      this.ping();
      this.timers.push(setInterval(() => this.ping(), PING_EVERY_MS));
      this.timers.push(setInterval(() => this.watchdog(), 500));
      this.dispatchEvent(new Event("open"));
    };
    ws.onmessage = (event) => {
      if (this.ws !== ws) return;
      this.lastMessageAt = performance.now();
      let msg;
      try {
        msg = JSON.parse(event.data);
      } catch (err) {
        return;
      }
      if (msg.type === "pong" && typeof msg.t === "number") {
        this.rttMs = Math.max(0, performance.now() - msg.t);
      } else if (msg.type === "status") {
        this.dispatchEvent(new CustomEvent("status", { detail: msg }));
      } else if (msg.type === "control" && typeof msg.active === "boolean") {
        this.dispatchEvent(new CustomEvent("control", { detail: msg }));
      } else if (msg.type === "error") {
        console.warn("the server refused a message:", msg.code, msg.message);
      }
    };
    ws.onclose = (event) => {
      if (this.ws !== ws) return;
      this.ws = null;
      this.clearTimers();
      if (this.stopped) {
        this.setState("closed");
      } else if (NO_RETRY.has(event.code)) {
        this.stopped = true;
        this.setState("closed");
        this.dispatchEvent(new CustomEvent("ended", { detail: event.code }));
      } else {
        this.retry();
      }
    };
  }

  retry() {
    this.setState("reconnecting");
    const wait = this.retryMs;
    this.retryMs = Math.min(RETRY_MAX_MS, this.retryMs * 2);
    this.timers.push(setTimeout(() => { if (!this.stopped) this.connect(); }, wait));
  }

  watchdog() {
    if (this.state === "open" && performance.now() - this.lastMessageAt > SILENT_MS && this.ws) {
      const ws = this.ws;
      this.ws = null;
      ws.onclose = null;
      try { ws.close(); } catch (err) { /* already closing */ }
      this.clearTimers();
      this.retry();
    }
  }

  send(message) {
    const ws = this.ws;
    if (!ws || ws.readyState !== WebSocket.OPEN) return false;
    ws.send(JSON.stringify(message));
    return true;
  }

  sendVisibility() {
    this.send({ type: "visibility", hidden: document.visibilityState === "hidden" });
  }

  ping() {
    const msg = { type: "ping", t: performance.now() };
    if (this.rttMs !== null) msg.rtt_ms = Math.min(60000, Math.round(this.rttMs * 10) / 10);
    this.send(msg);
  }

  /** Send the stick (axes [x, y] in [-1, 1]) and the new button presses (edges). */
  sendInput(axes, edges, enable = false) {
    if (this.state !== "open") return false;
    for (const name of BUTTON_NAMES) this.counts[name] += edges[name] || 0;
    const clamp = (v) => Math.max(-1, Math.min(1, Number.isFinite(v) ? v : 0));
    return this.send({ type: "input", seq: this.seq++, t: performance.now(),
                       axes: [clamp(axes[0]), clamp(axes[1])], buttons: { ...this.counts },
                       enable: Boolean(enable) });
  }

  /** Say what the page can use: {view: bool, input: "gamepad" | "keyboard" | "none", render_fps}. */
  sendPage(report) {
    if (this.state !== "open") return false;
    const fps = Number.isFinite(report.render_fps) ? Math.min(1000, Math.max(0, report.render_fps)) : null;
    return this.send({ type: "page", view: Boolean(report.view), input: report.input, render_fps: fps });
  }

  clearTimers() {
    for (const t of this.timers) { clearInterval(t); clearTimeout(t); }
    this.timers = [];
  }

  close() {
    this.stopped = true;
    this.clearTimers();
    document.removeEventListener("visibilitychange", this.onVisibility);
    window.removeEventListener("pagehide", this.onPageHide);
    const ws = this.ws;
    this.ws = null;
    if (ws) {
      try { ws.close(1000, "page closed"); } catch (err) { /* already closed */ }
    }
    this.setState("closed");
  }
}
