// Instructions and the controller check: the participant presses a button so the browser
// reports the gamepad (it reports none before), sees the stick and buttons live, or uses
// the keyboard instead. The check runs at the animation rate; nothing is sent to the robot.

import { h, announce } from "../dom.js";
import { controlsTable } from "../help.js";
import { DEADZONE } from "../gamepad.js";

const NAMES = { gripper: "Gripper", mode: "Mode", reset: "Reset" };

export function show(root, app) {
  const controls = app.controls;
  controls.enabled = true;
  const status = h("p", { class: "notice", id: "pad-status", role: "status" },
    "No gamepad found yet. If you have one, press any of its buttons now. No gamepad? Use the keyboard (see the table).");
  const dot = h("div", { class: "stick-dot" });
  const readout = h("p", { class: "readout", id: "stick-readout" }, "x 0.00, y 0.00");
  const counts = { gripper: 0, mode: 0, reset: 0 };
  const items = {};
  const list = h("ul", { class: "buttons-list", "aria-label": "Buttons" },
    Object.keys(NAMES).map((name) => {
      const count = h("span", {}, "0 presses");
      items[name] = { li: h("li", {}, h("span", {}, NAMES[name]), count), count };
      return items[name].li;
    }));
  const continueButton = h("button", { type: "button", class: "big", id: "check-done", onclick: () => app.doneCheck() },
    "The controls work — continue");
  root.append(
    h("h1", {}, "Instructions and controller check"),
    h("p", { class: "lead" }, "In each trial, move the robot to the cup on the blue box, close the gripper around it, lift it, pour its contents into the red container, then throw the cup into the green bin. You can put the robot back at its start at any time."),
    controlsTable("The controls", Boolean(app.state && app.state.robot)),
    h("h2", {}, "Try the controls"),
    status,
    h("div", { class: "check-grid" },
      h("div", {},
        h("div", { class: "stick-box", role: "img", "aria-label": "Stick position" },
          h("div", { class: "cross-h" }), h("div", { class: "cross-v" }), dot),
        readout),
      h("div", {},
        h("p", {}, "Move the stick (or press the arrow keys): the dot follows. Up on the stick is up here. Then press each button once."),
        list,
        h("p", { class: "muted" }, `The stick ignores small movements near the centre (a deadzone of ${Math.round(DEADZONE * 100)}%), so a resting stick does not move the robot.`))),
    h("div", { class: "actions" }, continueButton));

  let padId = null;
  let frame = requestAnimationFrame(function tick() {
    const input = controls.read();
    if (input.pad.connected && input.pad.id !== padId) {
      padId = input.pad.id;
      status.className = "success";
      status.textContent = `Gamepad found: ${padId}. Move the stick and press the buttons to try them.`;
      announce("Gamepad found.");
    } else if (!input.pad.connected && padId !== null) {
      padId = null;
      status.className = "notice";
      status.textContent = "The gamepad was disconnected. Connect it again and press a button, or use the keyboard.";
    }
    const [x, y] = input.axes;
    dot.style.left = `${50 + x * 43}%`;
    dot.style.top = `${50 - y * 43}%`;
    readout.textContent = `x ${x.toFixed(2)}, y ${y.toFixed(2)}${input.source ? ` (${input.source})` : ""}`
      + (app.state && app.state.robot ? `; enabling button ${input.enable ? "held" : "not held"}` : "");
    for (const name of Object.keys(NAMES)) {
      if (input.edges[name]) {
        counts[name] += input.edges[name];
        items[name].count.textContent = `${counts[name]} ${counts[name] === 1 ? "press" : "presses"}`;
        announce(`${NAMES[name]} pressed.`);
      }
      items[name].li.classList.toggle("pressed", input.pad.pressed[name] || input.keys.pressed[name]);
    }
    frame = requestAnimationFrame(tick);
  });
  return { destroy: () => cancelAnimationFrame(frame) };
}
