// The trial screen: the live 3-D view (the session's viser page in a frame), the time left,
// the mode under mode switching, the subtasks done, Reset, and the connection with its
// latency. Input goes to the server every animation frame. When the page is hidden the
// browser stops animation frames and the socket tells the server (the robot stops); when
// the connection drops the server centres the stick, and the socket reconnects by itself.

import { h, announce, clock } from "../dom.js";
import { KEY_NAMES } from "../keyboard.js";
import { BUTTONS } from "../gamepad.js";

const SUBTASKS = [["grab", "Grab the cup"], ["pour", "Pour into the red container"], ["dispose", "Throw the cup into the green bin"]];
const CONNECTION = {
  connecting: "Connecting…",
  open: "Connected",
  reconnecting: "Connection lost — the robot is stopped. Reconnecting…",
  closed: "Not connected",
};

export function show(root, app) {
  const state = app.state;
  const step = state.step;
  const controls = app.controls;
  controls.enabled = true;
  const socket = app.socket;
  const kind = step.trial_kind === "training" ? "practice" : "test";

  const frameBox = h("div", { class: "view-frame" }, h("div", { class: "view-placeholder" }, "Loading the 3-D view…"));
  const timeLeft = h("p", { class: "time-left", id: "time-left" }, clock(step.duration_s));
  const modeValue = h("span", { class: "mode-now", id: "mode-now" }, "");
  const modeBox = h("div", { class: "card", id: "mode-box", hidden: true },
    h("h2", { class: "visually-hidden" }, "Mode"), h("p", {}, "Mode: ", modeValue),
    h("div", { class: "actions tight" },
      h("button", { type: "button", class: "secondary", onclick: () => controls.press("mode"),
                    "aria-describedby": "mode-keys" }, "Next mode"),
      h("span", { class: "muted", id: "mode-keys" }, `or button ${BUTTONS.mode.names.split(" ")[0]}, key ${KEY_NAMES.mode}`)));
  const marks = {};
  const subtasks = h("ul", { class: "subtasks", id: "subtasks" }, SUBTASKS.map(([id, text]) => {
    const mark = h("span", { class: "mark", "aria-hidden": "true" }, "○");
    const words = h("span", { class: "visually-hidden" }, "not done yet: ");
    const li = h("li", { dataset: { subtask: id } }, mark, words, h("span", {}, text));
    marks[id] = { li, mark, words };
    return li;
  }));
  const connection = h("p", { class: "connection connecting", id: "connection", role: "status" },
    h("span", { class: "dot", "aria-hidden": "true" }), h("span", { class: "text" }, CONNECTION.connecting));
  const paused = h("p", { class: "paused-banner", role: "status", hidden: true }, "Paused by the experimenter: the robot and the timer wait.");
  const reset = h("button", { type: "button", class: "big danger", id: "reset-robot",
                              onclick: () => controls.press("reset") }, "Reset the robot");
  const gripper = h("button", { type: "button", class: "secondary", onclick: () => controls.press("gripper") },
    "Open / close the gripper");

  root.append(
    h("h1", { class: "trial-title" }, `${kind[0].toUpperCase()}${kind.slice(1)} trial ${step.trial_index} of ${step.trials_in_condition}`),
    h("div", { class: "trial-layout" },
      h("section", { "aria-label": "Live view of the robot" }, frameBox,
        h("p", { class: "muted" }, `Move with the stick or the ${KEY_NAMES.stick}. Gripper: button ${BUTTONS.gripper.names} or ${KEY_NAMES.gripper}. Reset: button ${BUTTONS.reset.names} or ${KEY_NAMES.reset}.`)),
      h("aside", { class: "trial-panel", "aria-label": "Trial status and controls" },
        h("div", { class: "card" }, h("h2", { class: "card-title" }, "Time left"), timeLeft),
        paused,
        modeBox,
        h("div", { class: "card" }, h("h2", { class: "card-title" }, "Done so far"), subtasks),
        reset,
        gripper,
        connection)));

  // the 3-D view: the session's viser page; keys typed while it has the focus still count
  let frame = null;
  function showView(path) {
    if (!path || frame) return;
    frame = h("iframe", { src: path, title: "Live 3-D view of the robot and the table", allow: "gamepad" });
    frame.addEventListener("load", () => {
      try { controls.keyboard.attach(frame.contentWindow); } catch (err) { /* not reachable */ }
    });
    frameBox.replaceChildren(frame);
  }
  showView(state.view);

  // status from the server, about ten times a second
  let wasRunning = false;
  let announced = new Set();
  let lastMode = null;
  const done = new Set();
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
      for (const [id, text] of SUBTASKS) {
        const finished = s.subtasks && s.subtasks[id] !== null && s.subtasks[id] !== undefined;
        marks[id].li.classList.toggle("done", finished);
        marks[id].mark.textContent = finished ? "✓" : "○";
        marks[id].words.textContent = finished ? "done: " : "not done yet: ";
        if (finished && !done.has(id)) {
          done.add(id);
          announce(`Done: ${text}.`);
        }
      }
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

  function onChange() {
    const st = socket ? socket.state : "closed";
    connection.className = `connection ${st}`;
    let text = CONNECTION[st] || st;
    if (st === "open" && socket.rttMs !== null) text = `${text} · ${Math.round(socket.rttMs)} ms`;
    connection.querySelector(".text").textContent = text;
  }
  function onOpen() {
    if (!frame) app.refresh(); // the view's path exists once the live session does
  }
  if (socket) {
    socket.addEventListener("status", onStatus);
    socket.addEventListener("change", onChange);
    socket.addEventListener("open", onOpen);
    onChange();
  }
  const latencyTimer = setInterval(onChange, 1000);

  // input, every animation frame
  let raf = requestAnimationFrame(function tick() {
    const input = controls.read();
    if (socket) socket.sendInput(input.axes, input.edges);
    raf = requestAnimationFrame(tick);
  });

  return {
    update(s) {
      showView(s.view);
    },
    destroy() {
      cancelAnimationFrame(raf);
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
