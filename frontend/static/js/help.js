// What each control does, on the gamepad and on the keyboard (one table, used on several screens).

import { h } from "./dom.js";
import { BUTTONS, ENABLE } from "./gamepad.js";
import { KEY_NAMES } from "./keyboard.js";

const ROWS = [
  ["Move the robot", "left stick (push up to move “up” on the stick)", KEY_NAMES.stick],
  ["Open or close the gripper", `button ${BUTTONS.gripper.names}`, KEY_NAMES.gripper],
  ["Change the mode (only where the screen shows a mode)", `button ${BUTTONS.mode.names}`, KEY_NAMES.mode],
  ["Put the robot back at its start", `button ${BUTTONS.reset.names}`, KEY_NAMES.reset],
];

/** The table of the controls; `robot`: a real robot, which moves only while the enabling
 * button is held (its row comes first). */
export function controlsTable(caption = "The controls", robot = false) {
  const rows = robot ? [["Let the robot move (hold it; let go and the robot stops)", `hold ${ENABLE.names}`,
    `hold ${KEY_NAMES.enable}`], ...ROWS] : ROWS;
  return h("table", { class: "keys-table" },
    h("caption", { class: "visually-hidden" }, caption),
    h("thead", {}, h("tr", {}, h("th", { scope: "col" }, "To"), h("th", { scope: "col" }, "Gamepad"),
      h("th", { scope: "col" }, "Keyboard"))),
    h("tbody", {}, rows.map(([what, pad, keys]) =>
      h("tr", {}, h("th", { scope: "row" }, what), h("td", {}, pad), h("td", {}, keys)))));
}
