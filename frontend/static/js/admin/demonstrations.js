// Demonstrations: the experimenter drives the arm under mode switching in a recording session
// of its own (the participant's live view, input loop and socket protocol), records, keeps or
// discards the recordings, saves them to a demonstration file; training and the maps are in
// maps-training.js.

import { h, replace, announce, clock } from "../dom.js";
import { Controls } from "../controls.js";
import { SessionSocket } from "../session-socket.js";
import { BUTTONS, ENABLE } from "../gamepad.js";
import { KEY_NAMES } from "../keyboard.js";
import { SUBTASKS, connectionLine, subtaskList } from "../live-widgets.js";
import { LiveView } from "../live-view.js";
import { META } from "../meta.js";
import { startInputPump } from "../input-pump.js";
import { adminApi, startPage } from "./common.js";
import { confirmAction } from "./confirm-dialog.js";
import { MapsTraining } from "./maps-training.js";

const MAX_RECORDING_S = META.max_recording_s; // the server's limit of one recording
const $ = (id) => document.getElementById(id);

function showError(text) {
  $("demo-error").textContent = text || "";
}

function subtaskCell(t) {
  return t === null || t === undefined ? h("td", { class: "muted" }, "not done") : h("td", {}, `✓ at ${Number(t).toFixed(1)} s`);
}

/** The recording session: its 3-D view, its socket, the Record and Stop buttons, the status. */
class Recorder {
  constructor(page) {
    this.page = page;
    this.controls = new Controls();
    this.socket = null;
    this.recording = false;
    this.busy = false;
    this.padSeen = null;
    this.lastMode = null;
  }

  /** Build the panel and connect (once); `status` is the session's status from the API. */
  open(status) {
    if (this.socket) return;
    const c = this.controls;
    this.view = new LiveView(c, "Live 3-D view of the recording session");
    this.subtasks = subtaskList();
    this.socket = new SessionSocket({ path: `/ws/demo/${encodeURIComponent(status.key)}` });
    this.connection = connectionLine(this.socket);
    this.state = h("p", { class: "rec-state", id: "rec-state" }, "Not recording");
    this.time = h("span", {}, clock(0));
    const time = h("p", { class: "time-left", id: "rec-time" }, h("span", { class: "visually-hidden" }, "Length: "), this.time);
    this.start = h("button", { type: "button", id: "record-start", class: "big", onclick: () => this.command("start") },
      h("span", { class: "rec-dot", "aria-hidden": "true" }), "Record");
    this.stop = h("button", { type: "button", id: "record-stop", class: "big danger", disabled: true,
                              onclick: () => this.command("stop") }, "Stop");
    this.mode = h("span", { class: "mode-now", id: "mode-now" }, "–");
    // on-screen buttons count only while recording (the world holds still in between)
    this.nextMode = h("button", { type: "button", class: "secondary", disabled: true, onclick: () => c.press("mode") }, "Next mode");
    this.gripper = h("button", { type: "button", class: "secondary", disabled: true, onclick: () => c.press("gripper") },
      "Open / close the gripper");
    this.pad = h("p", { id: "pad-state", class: "muted" }, "No gamepad seen yet: press a button on it to connect it.");
    // a real robot: it moves only while the enabling button is held; its error is shown here
    this.robotText = h("span", {});
    this.recover = h("button", { type: "button", id: "recover-robot", hidden: true, onclick: () => this.recoverRobot() },
      "Recover the robot");
    this.robot = h("p", { id: "robot-note", class: "card", role: "status", hidden: true }, this.robotText, " ", this.recover);
    const help = `Press Record, then drive: the stick or the ${KEY_NAMES.stick} (while the page has the focus, `
      + `not while typing in a field). Gripper: button ${BUTTONS.gripper.names} or ${KEY_NAMES.gripper}. Next mode: `
      + `button ${BUTTONS.mode.names} or ${KEY_NAMES.mode}. Each recording starts from the start pose; there is no `
      + "reset while recording: stop, and record again.";
    replace($("session"),
      h("div", { class: "trial-layout demo-view" },
        h("section", { "aria-label": "Live view of the recording session" }, this.view.element,
          h("p", { class: "muted", id: "drive-help" }, help)),
        h("aside", { class: "trial-panel", "aria-label": "Recording status and controls" },
          h("div", { class: "card" }, h("h3", { class: "card-title" }, "Recording"), this.state, time,
            h("div", { class: "actions tight" }, this.start, this.stop)),
          h("div", { class: "card", id: "mode-box" }, h("h3", { class: "card-title" }, "Mode"),
            h("p", {}, this.mode),
            h("div", { class: "actions tight" }, this.nextMode, this.gripper)),
          h("div", { class: "card" }, h("h3", { class: "card-title" }, "Subtasks in this recording"), this.subtasks.element),
          this.pad,
          this.robot,
          this.connection.element,
          h("div", { class: "actions tight" },
            h("button", { type: "button", id: "close-session", class: "secondary", onclick: () => this.close() },
              "Close the recording session")))));
    $("session-closed").hidden = true;
    $("session").hidden = false;
    this.view.show(status.view);
    this.socket.addEventListener("status", (e) => this.onStatus(e.detail));
    this.socket.addEventListener("change", () => this.connection.update());
    this.socket.addEventListener("ended", () => showError("The recording session refused the connection: log in again, or reload the page."));
    this.socket.start();
    setInterval(() => this.connection.update(), 1000);
    // input 60 times a second; a reset would put a jump into the recording: it is not sent
    startInputPump(c, this.socket, this.view, { filter: (input) => {
      this.showPad(input.pad);
      return { ...input, edges: { ...input.edges, reset: 0 } };
    } });
    this.setRecording(Boolean(status.live && status.live.running));
  }

  /** The experimenter's recovery of the robot's error, after a check that the arm is safe. */
  async recoverRobot() {
    if (!(await confirmAction("Recover the robot from its error? First check that the arm and its workspace are clear and safe.",
      { action: "Recover the robot" }))) return;
    try {
      await adminApi("POST", "/api/admin/demos/session/recover");
      announce("The robot is recovered.");
    } catch (err) {
      showError(`Could not recover the robot: ${err.message}`);
    }
  }

  /** Close the session (its runtime stops and frees its slot), then start the page afresh. */
  async close() {
    const pending = this.page.pendingCount || 0;
    const lost = pending ? ` The ${pending} recording${pending === 1 ? "" : "s"} not saved will be lost.` : "";
    if (!(await confirmAction(`Close the recording session?${lost}`, { action: "Close the session" }))) return;
    try {
      await adminApi("POST", "/api/admin/demos/session/close");
    } catch (err) {
      showError(`Could not close the recording session: ${err.message}`);
      return;
    }
    this.socket.close();
    location.reload();
  }

  showPad(pad) {
    const now = pad.connected ? pad.id : null;
    if (now === this.padSeen) return;
    this.padSeen = now;
    this.pad.textContent = now ? `Gamepad: ${now}` : "No gamepad seen yet: press a button on it to connect it.";
    if (now) announce("Gamepad connected.");
  }

  setRecording(on) {
    this.recording = on;
    this.controls.enabled = on; // keys drive the robot only while recording
    this.start.disabled = on || this.busy;
    this.stop.disabled = !on || this.busy;
    this.nextMode.disabled = !on;
    this.gripper.disabled = !on;
    this.state.textContent = on ? "Recording" : "Not recording";
    this.state.classList.toggle("on", on);
    if (!on) { this.mode.textContent = "–"; this.lastMode = null; }
  }

  onStatus(s) {
    const arm = s.arm || {};
    this.robot.hidden = !arm.needs_enable;
    const robot = !arm.needs_enable ? "" : arm.fault
      ? `The robot stopped: ${arm.fault}. See to the arm, then recover it.`
      : `A real robot: it moves only while you hold ${ENABLE.names} or ${KEY_NAMES.enable} (now ${arm.enabled ? "held" : "not held"}). `
        + "A recording first takes the arm to its start pose while the button is held; the subtasks are not detected.";
    if (this.robotText.textContent !== robot) this.robotText.textContent = robot;
    this.recover.hidden = !arm.fault;
    if (s.running) {
      if (!this.recording && !this.busy) this.setRecording(true); // started elsewhere (another tab)
      if (typeof s.t_left === "number") this.time.textContent = clock(MAX_RECORDING_S - s.t_left);
      if (s.mode && s.mode !== this.lastMode) {
        this.mode.textContent = s.mode;
        if (this.lastMode !== null) announce(`Mode: ${s.mode}.`);
        this.lastMode = s.mode;
      }
    } else if (this.recording && !this.busy) {
      this.setRecording(false); // ended by itself (the time limit) or elsewhere
      this.page.refresh();
    }
    for (const [, text] of this.subtasks.update(s.subtasks)) if (s.running) announce(`Done: ${text}.`);
  }

  async command(action) {
    this.busy = true;
    this.start.disabled = true;
    this.stop.disabled = true;
    showError("");
    try {
      const out = await adminApi("POST", `/api/admin/demos/record/${action}`);
      this.busy = false;
      if (action === "start") {
        this.time.textContent = clock(0);
        this.subtasks.update({});
        this.setRecording(true);
        this.stop.focus();
        announce("Recording. Drive the robot now.");
      } else {
        this.setRecording(false);
        this.start.focus();
        const r = out.recording;
        announce(r ? `Recording kept: ${r.duration_s.toFixed(1)} s.` : "That recording was too short to keep.");
        if (!r) showError("That recording was too short to keep: record for at least a fraction of a second.");
      }
      this.page.showPending(out);
    } catch (err) {
      this.busy = false;
      this.setRecording(action === "stop" ? this.recording : false);
      showError(`Could not ${action === "start" ? "start" : "stop"} the recording: ${err.message}`);
    }
  }
}

class DemonstrationsPage {
  constructor() {
    this.recorder = new Recorder(this);
    this.training = new MapsTraining(showError);
  }

  async start() {
    $("open-session").addEventListener("click", () => this.openSession());
    $("save-form").addEventListener("submit", (e) => { e.preventDefault(); this.save(); });
    $("discard").addEventListener("click", () => this.discard());
    this.training.start();
    await this.refresh();
  }

  async refresh() {
    let data;
    try {
      data = await adminApi("GET", "/api/admin/demos");
    } catch (err) {
      showError(`Could not read the demonstrations: ${err.message}`);
      return;
    }
    this.showFiles(data.files);
    if (data.session) {
      this.recorder.open(data.session); // open already (another tab, or before a reload)
      this.showPending(data.session);
    }
  }

  async openSession() {
    const button = $("open-session");
    button.disabled = true;
    button.textContent = "Opening…";
    showError("");
    try {
      const status = await adminApi("POST", "/api/admin/demos/session");
      this.recorder.open(status);
      this.showPending(status);
      this.recorder.start.focus();
      announce("The recording session is open.");
    } catch (err) {
      button.disabled = false;
      button.textContent = "Open the recording session";
      showError(`Could not open the recording session: ${err.message}`);
    }
  }

  /** The pending recordings of a session status ({pending, pending_complete, recordings}). */
  showPending(status) {
    const list = status.recordings || [];
    this.pendingCount = list.length;
    const box = $("pending");
    $("discard").disabled = list.length === 0;
    $("save").disabled = list.length === 0;
    if (!list.length) {
      replace(box, h("p", { id: "no-pending" }, "No recordings waiting to be saved."));
      return;
    }
    const complete = list.filter((r) => r.complete).length;
    replace(box, h("table", { id: "pending-table" },
      h("caption", {}, `${list.length} recording${list.length === 1 ? "" : "s"} waiting to be saved, ${complete} with every subtask done`),
      h("thead", {}, h("tr", {}, ["Recording", "Length", "Samples", ...SUBTASKS.map(([id]) => id[0].toUpperCase() + id.slice(1))]
        .map((c, i) => h("th", { scope: "col", class: i === 1 || i === 2 ? "num" : null }, c)))),
      h("tbody", {}, list.map((r, i) => h("tr", {},
        h("th", { scope: "row" }, String(i + 1)), h("td", { class: "num" }, `${r.duration_s.toFixed(1)} s`),
        h("td", { class: "num" }, String(r.samples)),
        SUBTASKS.map(([id]) => subtaskCell(r.events ? r.events[id] : null)))))));
  }

  showFiles(files) {
    const box = $("files");
    this.training.setFiles(files);
    if (!files.length) {
      replace(box, h("p", { id: "no-files" }, "No demonstration file saved yet."));
      return;
    }
    replace(box, h("table", { id: "files-table" }, h("caption", { class: "visually-hidden" }, "Saved demonstration files"),
      h("thead", {}, h("tr", {}, ["File", "Demonstrations", "With every subtask", "Samples", "Sample period"]
        .map((c, i) => h("th", { scope: "col", class: i ? "num" : null }, c)))),
      h("tbody", {}, files.map((f) => f.error
        ? h("tr", {}, h("th", { scope: "row" }, f.name), h("td", { colspan: 4, class: "bad-text" }, `cannot be read: ${f.error}`))
        : h("tr", { dataset: { file: f.name } }, h("th", { scope: "row" }, f.name),
          h("td", { class: "num" }, String(f.trajectories)), h("td", { class: "num" }, String(f.complete)),
          h("td", { class: "num" }, String(f.samples)),
          h("td", { class: "num" }, `${(f.sample_period_s * 1000).toFixed(1)} ms`))))));
  }

  async save() {
    const input = $("save-name");
    const name = input.value.trim();
    $("save-done").textContent = "";
    if (!/^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$/.test(name)) {
      input.setAttribute("aria-invalid", "true");
      input.focus();
      showError("Give the file a name: 1 to 64 letters, digits, “-” or “_”, starting with a letter or digit.");
      return;
    }
    input.removeAttribute("aria-invalid");
    showError("");
    try {
      const out = await adminApi("POST", "/api/admin/demos/save", { name });
      this.showFiles(out.files);
      this.showPending({ recordings: [] });
      this.training.choose(name);
      $("save-done").textContent = `Saved to the demonstration file “${name}”. Train a map from it below.`;
    } catch (err) {
      showError(`Could not save: ${err.message}`);
    }
  }

  async discard() {
    if (!(await confirmAction("Discard every recording that is not saved yet?", { action: "Discard them" }))) return;
    try {
      this.showPending(await adminApi("POST", "/api/admin/demos/record/discard"));
      announce("The pending recordings are discarded.");
    } catch (err) {
      showError(`Could not discard: ${err.message}`);
    }
  }
}

startPage().then(() => {
  const page = new DemonstrationsPage();
  window.teleopDemos = page; // for the browser tests
  return page.start();
});
