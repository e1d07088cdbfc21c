// The participant's page: one page for the whole study. The server's state endpoint is the
// truth: the page asks it where the participant is (at load, after every step, when the
// connection comes back, and every few seconds), and shows the screen for that step. A
// reload, a closed tab or a server restart therefore brings the participant back to where
// they were. The 3-D view lives beside the screens (#stage), opened once per live session and
// kept across trials: a screen that shows it says so (`view: "trial" | "between"`), so that a
// new trial never loads the scene again.

import { ApiError, OfflineError, participantApi } from "./api.js";
import { Controls } from "./controls.js";
import { SessionSocket } from "./session-socket.js";
import { LiveView } from "./live-view.js";
import { KEY_NAMES } from "./keyboard.js";
import { BUTTONS } from "./gamepad.js";
import { h, replace, focusHeading, announce } from "./dom.js";
import * as consent from "./screens/consent.js";
import * as check from "./screens/check.js";
import * as between from "./screens/between.js";
import * as trial from "./screens/trial.js";
import * as questionnaire from "./screens/questionnaire.js";
import * as finalStep from "./screens/final.js";
import * as message from "./screens/message.js";

const POLL_MS = 2000;
const token = decodeURIComponent(location.pathname.split("/").filter(Boolean).pop() || "");
const checkedKey = `teleop-study:checked:${token}`;

class App {
  constructor() {
    this.token = token;
    this.api = participantApi(token);
    this.controls = new Controls();
    this.main = document.getElementById("main");
    this.layout = document.getElementById("layout");
    this.stage = document.getElementById("stage");
    this.view = new LiveView(this.controls);
    this.stage.append(this.view.element,
      h("p", { class: "muted" }, `Move with the stick or the ${KEY_NAMES.stick}. Gripper: button ${BUTTONS.gripper.names} or ${KEY_NAMES.gripper}. Reset: button ${BUTTONS.reset.names} or ${KEY_NAMES.reset}.`));
    this.state = null;
    this.screen = null;
    this.screenKey = null;
    this.socket = null;
    this.flash = null;
    this.wantCheck = false;
    this.offline = false;
    this.version = 0; // counts the steps taken, so that a slower, older state is dropped
    this.stepping = false;
  }

  async start() {
    document.getElementById("leave").addEventListener("click", () => this.askLeave());
    document.getElementById("leave-no").addEventListener("click", () => document.getElementById("leave-dialog").close());
    document.getElementById("leave-yes").addEventListener("click", () => this.leave());
    window.addEventListener("pageshow", (e) => { if (e.persisted) location.reload(); });
    await this.refresh();
    setInterval(() => this.refresh(), POLL_MS);
  }

  // --- the state -------------------------------------------------------------------------
  async refresh() {
    // a state asked for before a step was taken must not undo that step on the screen
    const version = this.version;
    let state;
    try {
      state = await this.api.state();
      if (version !== this.version || this.stepping) return;
    } catch (err) {
      if (err instanceof ApiError && err.status === 404) return this.show("invalid", message, { kind: "invalid" });
      this.setOffline(true);
      return;
    }
    this.setOffline(false);
    this.apply(state);
  }

  /** Show the screen of `state` (a new screen only when the step changes). */
  apply(state) {
    this.state = state;
    this.updateSocket(state);
    const step = state.step;
    document.getElementById("footer").hidden = state.status !== "active";
    const header = document.getElementById("header-step");
    header.textContent = step && step.label && step.position ? `Part ${step.position} of ${step.conditions} · ${step.label}` : "";
    if (state.status !== "active" || !step) {
      return this.show(`done:${state.status}`, message, { kind: state.status, text: state.next });
    }
    if (step.kind === "consent") return this.show("consent", consent);
    if (step.kind === "trial") {
      if (state.running) return this.show(`trial:${step.id}:${state.attempt}`, trial);
      if (this.wantCheck || !localStorage.getItem(checkedKey)) return this.show("check", check);
      return this.show(`between:${step.id}:${state.attempt}`, between);
    }
    if (step.kind === "questionnaire") return this.show(`questionnaire:${step.id}`, questionnaire);
    return this.show("final", finalStep);
  }

  show(key, screen, options = {}) {
    if (key === this.screenKey && this.screen) {
      this.showStage(screen.view);
      if (this.screen.update) this.screen.update(this.state);
      return;
    }
    if (this.screen && this.screen.destroy) this.screen.destroy();
    this.controls.enabled = false;
    this.screenKey = key;
    replace(this.main);
    this.showStage(screen.view);
    this.screen = screen.show(this.main, this, options) || {};
    const flash = this.flash;
    this.flash = null;
    if (flash) this.main.prepend(h("p", { class: "success", role: "status" }, flash));
    focusHeading(this.main);
  }

  /** The 3-D view beside the screen (`kind` "trial" or "between"), or not (undefined). The
   * frame is opened only where it is seen, and kept (hidden) once open. */
  showStage(kind) {
    const on = Boolean(kind);
    this.layout.classList.toggle("with-view", on);
    this.layout.classList.toggle("roomy", kind === "between");
    this.stage.hidden = !on;
    if (on && this.state && this.state.view) this.view.show(this.state.view);
  }

  /** A step was taken: show what the server says comes next. */
  async step(action, thenFlash = null) {
    this.version += 1;
    this.stepping = true;
    try {
      const state = await action();
      this.version += 1;
      this.flash = thenFlash;
      this.apply(state);
      return state;
    } catch (err) {
      if (err instanceof OfflineError) this.setOffline(true);
      throw err;
    } finally {
      this.stepping = false;
    }
  }

  setOffline(offline) {
    if (offline === this.offline) return;
    this.offline = offline;
    let banner = document.getElementById("offline");
    if (offline && !banner) {
      banner = h("p", { id: "offline", class: "error", role: "alert" },
        "The connection to the study server is lost. The robot is stopped. This page reconnects by itself; please wait.");
      document.body.insertBefore(banner, this.layout);
    } else if (!offline && banner) {
      banner.remove();
      announce("Connected again.");
      this.refresh();
    }
  }

  // --- the live connection ---------------------------------------------------------------
  /** The live connection is open from the first trial to the last questionnaire: it is how
   * the server knows the page is there (a session without it for a while is closed), and it
   * keeps the session, and so the 3-D view, alive between trials. */
  updateSocket(state) {
    const need = state.status === "active" && state.step && ["trial", "questionnaire"].includes(state.step.kind);
    if (need && !this.socket) {
      this.socket = new SessionSocket(this.token);
      this.socket.addEventListener("open", () => this.refresh());
      this.socket.addEventListener("ended", () => this.refresh());
      this.socket.addEventListener("control", (event) => this.setOtherTab(event.detail));
      this.socket.start();
    } else if (!need && this.socket) {
      this.socket.close();
      this.socket = null;
      this.setOtherTab({ active: true, message: null });
    }
  }

  /** Another tab of this link controls the robot (the server's "control" message): say so
   * above the page until this tab has control again. */
  setOtherTab({ active, message }) {
    let banner = document.getElementById("other-tab");
    if (!active) {
      if (!banner) {
        banner = h("p", { id: "other-tab", class: "error", role: "alert" });
        document.body.insertBefore(banner, this.layout);
      }
      banner.textContent = message;
    } else if (banner) {
      banner.remove();
      if (message) announce(message);
    }
  }

  doneCheck() {
    localStorage.setItem(checkedKey, "1");
    this.wantCheck = false;
    this.apply(this.state);
  }

  recheck() {
    this.wantCheck = true;
    this.apply(this.state);
  }

  // --- leaving ---------------------------------------------------------------------------
  askLeave() {
    document.getElementById("leave-dialog").showModal();
    document.getElementById("leave-no").focus(); // the safe choice (autofocus too, for older browsers)
  }

  async leave() {
    document.getElementById("leave-dialog").close();
    try {
      await this.step(() => this.api.withdraw());
    } catch (err) {
      alert(`Could not leave the study: ${err.message}. Please tell the experimenter.`);
    }
  }
}

const app = new App();
window.teleopStudy = app; // for the experimenter's console and the browser tests
app.start();
