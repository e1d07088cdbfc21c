// The trial screen: the live 3-D view (the session's viser page in a frame), the time left,
// the mode under mode switching, the subtasks done, Reset, and the connection with its
// latency. Input goes to the server every animation frame. When the page is hidden the
// browser stops animation frames and the socket tells the server (the robot stops); when
// the connection drops the server centres the stick, and the socket reconnects by itself.

import { h, announce, clock } from "../dom.js";
import { KEY_NAMES } from "../keyboard.js";
import { BUTTONS } from "../gamepad.js";
import { connectionLine, liveView, sendEveryFrame, subtaskList } from "../live-widgets.js";

export function show(root, app) {
  const state = app.state;
  const step = state.step;
  const controls = app.controls;
  controls.enabled = true;
  const socket = app.socket;
  const kind = step.trial_kind === "training" ? "practice" : "test";

  const view = liveView(controls);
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
  const reset = h("button", { type: "button", class: "big danger", id: "reset-robot",
                              onclick: () => controls.press("reset") }, "Reset the robot");
  const gripper = h("button", { type: "button", class: "secondary", onclick: () => controls.press("gripper") },
    "Open / close the gripper");

  root.append(
    h("h1", { class: "trial-title" }, `${kind[0].toUpperCase()}${kind.slice(1)} trial ${step.trial_index} of ${step.trials_in_condition}`),
    h("div", { class: "trial-layout" },
      h("section", { "aria-label": "Live view of the robot" }, view.element,
        h("p", { class: "muted" }, `Move with the stick or the ${KEY_NAMES.stick}. Gripper: button ${BUTTONS.gripper.names} or ${KEY_NAMES.gripper}. Reset: button ${BUTTONS.reset.names} or ${KEY_NAMES.reset}.`)),
      h("aside", { class: "trial-panel", "aria-label": "Trial status and controls" },
        h("div", { class: "card" }, h("h2", { class: "card-title" }, "Time left"), timeLeft),
        paused,
        modeBox,
        h("div", { class: "card" }, h("h2", { class: "card-title" }, "Done so far"), subtasks.element),
        reset,
        gripper,
        connection.element)));

  // the 3-D view: the session's viser page; keys typed while it has the focus still count
  view.show(state.view);

  // status from the server, about ten times a second
  let wasRunning = false;
  let announced = new Set();
  let lastMode = null;
  function onStatus(event) {
    const s = event.detail;
    if (s.running) {
      wasRunning = true;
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
      app.flash = "That trial is over.";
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

  const onChange = () => connection.update();
  function onOpen() {
    if (!view.frame) app.refresh(); // the view's path exists once the live session does
  }
  if (socket) {
    socket.addEventListener("status", onStatus);
    socket.addEventListener("change", onChange);
    socket.addEventListener("open", onOpen);
    onChange();
  }
  const latencyTimer = setInterval(onChange, 1000);

  // input, every animation frame
  const stopSending = sendEveryFrame(controls, socket);

  return {
    update(s) {
      view.show(s.view);
    },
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
