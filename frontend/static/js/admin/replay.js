// Replay a completed trial: its stored samples in a 3-D view of their own (a viser server the
// route opens for this trial), played, paused, scrubbed and sped up from here, with a
// timeline of the stick input and the subtask times, and the pose on screen in numbers.
//
// The server plays the trial (app/sim/viewer/replay.py); this page sends play, pause, seek
// and speed on the replay's socket and shows the state it sends back. Closing the replay,
// opening another or leaving the page closes the socket, and the server then closes the
// replay's viser server.

import { h, replace, announce } from "../dom.js";
import { adminApi } from "./common.js";
import { viewUrl } from "../live-view.js";
import { drawTimeline, SUBTASKS } from "./replay-timeline.js";

const SPEEDS = [0.25, 0.5, 1, 2, 4];
let current = null;

function socketUrl(path) {
  return `${location.protocol === "https:" ? "wss" : "ws"}://${location.host}${path}`;
}

const fixed = (values, digits) => values.map((v) => v.toFixed(digits)).join(", ");

class Replay {
  constructor(body, panel) {
    this.body = body;
    this.duration = body.duration_s;
    this.closed = false;
    this.dragging = false;
    const trial = body.trial;
    const name = `trial ${trial.id} (${trial.step_id}${trial.attempt > 1 ? `, attempt ${trial.attempt}` : ""})`;
    this.play = h("button", { type: "button", id: "replay-play" }, "Play");
    this.scrub = h("input", { type: "range", id: "replay-scrub", min: "0", max: String(this.duration), step: "any",
                              value: "0" });
    this.time = h("output", { id: "replay-time", for: "replay-scrub" }, this.timeText(0));
    this.speed = h("select", { id: "replay-speed" },
      SPEEDS.map((s) => h("option", { value: String(s), selected: s === 1 }, `${s}×`)));
    this.pose = h("dl", { id: "replay-pose", class: "card replay-pose" });
    this.status = h("p", { id: "replay-status", role: "status" }, "Connecting to the replay…");
    this.timeline = drawTimeline(body.timeline, body.subtasks, this.duration,
      `Stick input of ${name} over its ${this.duration.toFixed(1)} s, with the subtask times`);
    const subtaskList = h("ul", { id: "replay-subtasks", class: "replay-legend" },
      h("li", { class: "key-x" }, "stick x (right +)"), h("li", { class: "key-y" }, "stick y (up +)"),
      SUBTASKS.map((k) => h("li", { class: `key-mark mark-${k}`, dataset: { subtask: k } },
        body.subtasks[k] === null ? `${k}: not done` : `${k} at ${body.subtasks[k].toFixed(2)} s`)));
    const close = h("button", { type: "button", class: "secondary", id: "replay-close" }, "Close the replay");
    this.element = h("section", { id: "replay", class: "card", "aria-labelledby": "replay-title" },
      h("h3", { id: "replay-title" }, `Replay of ${name}: ${trial.condition_id}, ${trial.kind} ${trial.trial_index}`),
      h("iframe", { class: "admin-view", id: "replay-view", src: viewUrl(body.view), title: `3-D replay of ${name}` }),
      h("div", { class: "replay-controls" }, this.play,
        h("label", { for: "replay-scrub" }, "Time"), this.scrub, this.time,
        h("label", { for: "replay-speed" }, "Speed"), this.speed, close),
      this.timeline.element, subtaskList, this.status, this.pose);
    replace(panel, this.element);

    this.play.addEventListener("click", () => this.send({ type: this.state && this.state.playing ? "pause" : "play" }));
    this.speed.addEventListener("change", () => this.send({ type: "speed", speed: Number(this.speed.value) }));
    this.scrub.addEventListener("pointerdown", () => { this.dragging = true; });
    this.scrub.addEventListener("pointerup", () => { this.dragging = false; });
    this.scrub.addEventListener("input", () => this.seek(Number(this.scrub.value)));
    this.timeline.element.addEventListener("click", (e) => {
      const box = this.timeline.element.getBoundingClientRect();
      this.seek(((e.clientX - box.left) / box.width) * this.duration);
    });
    close.addEventListener("click", () => { this.close(); replace(panel, h("p", {}, "The replay is closed.")); });
    this.socket = new WebSocket(socketUrl(body.socket));
    this.socket.addEventListener("message", (e) => this.onMessage(JSON.parse(e.data)));
    this.socket.addEventListener("close", () => {
      if (!this.closed) this.status.textContent = "The replay was closed by the server; open it again from the trials above.";
    });
  }

  timeText(t) {
    return `${t.toFixed(2)} s of ${this.duration.toFixed(2)} s`;
  }

  send(message) {
    if (this.socket.readyState === WebSocket.OPEN) this.socket.send(JSON.stringify(message));
  }

  seek(t) {
    this.send({ type: "seek", t });
  }

  onMessage(m) {
    if (m.type === "error") {
      this.status.textContent = `The replay refused that: ${m.message}`;
      return;
    }
    if (m.type !== "state") return;
    this.state = m;
    this.play.textContent = m.playing ? "Pause" : "Play";
    this.status.textContent = m.playing ? `Playing at ${m.speed}×.` : "Paused.";
    if (!this.dragging) this.scrub.value = String(m.t);
    this.time.textContent = this.timeText(m.t);
    this.time.dataset.t = String(m.t);
    this.timeline.setTime(m.t);
    replace(this.pose,
      h("dt", {}, "Sample"), h("dd", { id: "replay-sample", dataset: { i: m.i, t: m.sample_t } }, `${m.i + 1} of ${this.body.samples}, at ${m.sample_t.toFixed(3)} s`),
      h("dt", {}, "Joints [rad]"), h("dd", { id: "replay-q", dataset: { q: JSON.stringify(m.q) } }, fixed(m.q, 3)),
      h("dt", {}, "Cup position [m]"), h("dd", { id: "replay-cup", dataset: { pos: JSON.stringify(m.cup_pos) } }, fixed(m.cup_pos, 3)),
      h("dt", {}, "Finger opening (estimated)"), h("dd", {}, `${(2 * m.finger * 100).toFixed(1)} cm`));
  }

  close() {
    if (this.closed) return;
    this.closed = true;
    this.socket.close(1000, "closed by the experimenter");
    // the socket's close ends the replay on the server; the DELETE makes sure of it
    fetch(`/api/admin/replays/${this.body.key}`, { method: "DELETE", credentials: "same-origin", keepalive: true })
      .catch(() => {});
  }
}

/** Open the replay of `trial` ({id, ...}) in `panel`, closing the one open. */
export async function openReplay(trial, panel) {
  if (current) current.close();
  current = null;
  replace(panel, h("p", { role: "status" }, `Opening the replay of trial ${trial.id}…`));
  try {
    const body = await adminApi("POST", `/api/admin/trials/${trial.id}/replay`);
    current = new Replay(body, panel);
    announce(`The replay of trial ${trial.id} is open.`);
    panel.scrollIntoView({ block: "start" });
  } catch (err) {
    replace(panel, h("p", { class: "error", role: "alert", id: "replay-error" }, `Cannot replay trial ${trial.id}: ${err.message}`));
  }
}

window.addEventListener("pagehide", () => { if (current) current.close(); });
