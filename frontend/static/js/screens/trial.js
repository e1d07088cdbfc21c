// The trial screen, beside the live 3-D view (the app's, kept across trials): the time left,
// what the clock waits for, the mode under mode switching, the subtasks done, Reset, and the
// connection with its latency. Input goes to the server 60 times a second on the page's own
// timer (input-pump.js), with the page's report of itself: the server's clock starts once
// the view shows the scene and a controller works, and pauses while either is gone, the page
// is hidden or the connection is lost (the protocol's clock rules). When the connection drops
// the server centres the stick, and the socket reconnects by itself.

import { h, announce, clock } from "../dom.js";
import { KEY_NAMES } from "../keyboard.js";
import { BUTTONS, ENABLE } from "../gamepad.js";
import { connectionLine, subtaskList } from "../live-widgets.js";
import { startInputPump } from "../input-pump.js";

const ENDED = {
  completed: "That trial is over.",
  aborted: "The experimenter stopped that trial. It will be repeated: you will do it again from the start.",
  robot_stopped: "The robot stopped for safety, which ended that trial. The experimenter will see to it; "
    + "the trial will be repeated from the start.",
};

const MISSING = {
  page: "this page is not connected yet",
  visible: "this page is hidden",
  view: "the 3-D view is still loading",
  input: "no controller works yet: press any button on your controller, or use the keys",
  arm: `the robot is going back to its start position: hold ${ENABLE.names} or ${KEY_NAMES.enable} while it moves`,
};
const HOLD_TO_MOVE = `This is a real robot: it moves only while you hold ${ENABLE.names} or the ${KEY_NAMES.enable} key. Let go and it stops at once.`;

/** What the clock waits for, in words, from the server's status (clock, waiting_for). */
function clockWords(status) {
  if (!status || (status.clock !== "waiting" && status.clock !== "page_away")) return null;
  const missing = (status.waiting_for || []).map((m) => MISSING[m]).filter(Boolean);
  const what = missing.length ? ` (${missing.join("; ")})` : "";
  return status.clock === "waiting"
    ? `The timer starts as soon as you can see the robot and your controller works${what}.`
    : `Paused: the timer waits until you can see the robot and your controller works${what}.`;
}

export const view = "trial";

export function show(root, app) {
  const state = app.state;
  const step = state.step;
  const controls = app.controls;
  controls.enabled = true;
  const socket = app.socket;
  const kind = step.trial_kind === "training" ? "practice" : "test";

  const timeLeft = h("p", { class: "time-left", id: "time-left" }, clock(step.duration_s));
  const modeValue = h("span", { class: "mode-now", id: "mode-now" }, "");
  const modeBox = h("div", { class: "card", id: "mode-box", hidden: true },
    h("h2", { class: "visually-hidden" }, "Mode"), h("p", {}, "Mode: ", modeValue),
    h("div", { class: "actions tight" },
      h("button", { type: "button", class: "secondary", onclick: () => controls.press("mode"),
                    "aria-describedby": "mode-keys" }, "Next mode"),
      h("span", { class: "muted", id: "mode-keys" }, `or button ${BUTTONS.mode.names.split(" ")[0]}, key ${KEY_NAMES.mode}`)));
  const subtasks = subtaskList();
  const connection = connectionLine(socket);
  const paused = h("p", { class: "paused-banner", role: "status", hidden: true }, "Paused by the experimenter: the robot and the timer wait.");
  // a real robot: the enabling button, whether it is held now, and a stop for safety
  const enableState = h("strong", { id: "enable-state" }, "");
  const enableNote = h("p", { class: "card enable-note", id: "enable-note", hidden: true }, HOLD_TO_MOVE, " ", enableState);
  const faultNote = h("p", { class: "paused-banner", id: "robot-fault", role: "alert", hidden: true },
    "The robot stopped for safety. The experimenter will see to it; this trial will be repeated.");
  const clockNote = h("p", { class: "clock-note", id: "clock-note", role: "status", hidden: true });
  const padPrompt = h("p", { class: "pad-prompt", id: "pad-prompt", role: "alert", hidden: true },
    `No controller seen: press any button on your controller. The keys work too (${KEY_NAMES.stick}).`);
  const reset = h("button", { type: "button", class: "big danger", id: "reset-robot",
                              onclick: () => controls.press("reset") }, "Reset the robot");
  const gripper = h("button", { type: "button", class: "secondary", onclick: () => controls.press("gripper") },
    "Open / close the gripper");

  root.append(
    h("h1", { class: "trial-title" }, `${kind[0].toUpperCase()}${kind.slice(1)} trial ${step.trial_index} of ${step.trials_in_condition}`),
    h("aside", { class: "trial-panel", "aria-label": "Trial status and controls" },
      h("div", { class: "card" }, h("h2", { class: "card-title" }, "Time left"), timeLeft),
      clockNote,
      padPrompt,
      paused,
      faultNote,
      enableNote,
      modeBox,
      h("div", { class: "card" }, h("h2", { class: "card-title" }, "Done so far"), subtasks.element),
      reset,
      gripper,
      connection.element));

  // what the clock waits for, and the prompt for a pad not seen (the keyboard keeps working)
  let clockStatus = null;
  let report = { view: false, input: "none", render_fps: null };
  function showWaits() {
    const lost = socket && socket.state !== "open";
    const words = lost ? "Paused: the connection to the study server is lost. The timer waits; this page reconnects by itself."
      : clockWords(clockStatus);
    clockNote.hidden = words === null;
    if (words !== null && clockNote.textContent !== words) clockNote.textContent = words;
    const noPad = report.input !== "gamepad";
    if (padPrompt.hidden !== !noPad) {
      padPrompt.hidden = !noPad;
    }
  }

  // status from the server, about ten times a second
  let wasRunning = false;
  let announced = new Set();
  let lastMode = null;
  function onStatus(event) {
    const s = event.detail;
    if (s.running) {
      wasRunning = true;
      const key = `${s.clock}|${(s.waiting_for || []).join(",")}`;
      if (!clockStatus || key !== `${clockStatus.clock}|${(clockStatus.waiting_for || []).join(",")}`) {
        clockStatus = s;
        showWaits();
      }
      if (typeof s.t_left === "number") {
        timeLeft.textContent = clock(s.t_left);
        for (const mark of [60, 30, 10]) {
          if (s.t_left <= mark && step.duration_s > mark + 5 && !announced.has(mark)) {
            announced.add(mark);
            announce(`${mark === 60 ? "One minute" : `${mark} seconds`} left.`);
          }
        }
      }
      paused.hidden = !s.paused;
      const arm = s.arm || {};
      enableNote.hidden = !arm.needs_enable;
      faultNote.hidden = !arm.fault;
      const held = (arm.enabled ? "Held: the robot may move." : "Not held: the robot stays still.")
        + (arm.resetting ? " It is going back to its start position while the button is held." : "");
      if (arm.needs_enable && enableState.textContent !== held) enableState.textContent = held;
      modeBox.hidden = !s.mode;
      if (s.mode && s.mode !== lastMode) {
        modeValue.textContent = s.mode;
        if (lastMode !== null) announce(`Mode: ${s.mode}.`);
        lastMode = s.mode;
      }
      for (const [, text] of subtasks.update(s.subtasks)) announce(`Done: ${text}.`);
    } else if (wasRunning) {
      wasRunning = false;
      timeLeft.textContent = clock(0);
      const reason = s.last_end && (s.last_end.robot_stopped ? "robot_stopped" : s.last_end.reason);
      app.flash = ENDED[reason] || ENDED.completed;
      followEnd();
    }
  }
  // the server stores the trial's end a moment after it stops the robot: ask until it has
  let ended = null;
  function followEnd(tries = 20) {
    app.refresh().then(() => {
      if (app.screenKey === screenKey && tries > 0) ended = setTimeout(() => followEnd(tries - 1), 250);
    });
  }
  const screenKey = app.screenKey;

  const onChange = () => {
    connection.update();
    showWaits();
  };
  function onOpen() {
    if (!app.view.frame) app.refresh(); // the view's path exists once the live session does
  }
  if (socket) {
    socket.addEventListener("status", onStatus);
    socket.addEventListener("change", onChange);
    socket.addEventListener("open", onOpen);
    onChange();
  }
  const latencyTimer = setInterval(onChange, 1000);

  // input on the page's own timer, with the page's report of itself
  const stopSending = startInputPump(controls, socket, app.view, { onReport(now) {
    if (now.view !== report.view || now.input !== report.input) {
      report = now;
      showWaits();
    }
  } });

  return {
    destroy() {
      stopSending();
      clearInterval(latencyTimer);
      clearTimeout(ended);
      if (socket) {
        socket.removeEventListener("status", onStatus);
        socket.removeEventListener("change", onChange);
        socket.removeEventListener("open", onOpen);
      }
    },
  };
}
