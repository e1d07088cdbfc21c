// Start, pause, resume and abort a participant's trial, mark its subtasks as they happen
// (a real robot has no detectors; in simulation a mark corrects one), recover a real robot
// from its error, and close their live session, from the dashboard (shared by the live table
// and the participant's page). Buttons are made once and shown or hidden as the session's
// state changes, so the keyboard focus is not lost at each refresh. With `hotkeys`, keys 1,
// 2 and 3 mark grab, pour and dispose.

import { h, announce } from "../dom.js";
import { adminApi } from "./common.js";
import { confirmAction } from "./confirm-dialog.js";

const clockStarted = (s) => s.running && Boolean(s.clock) && s.clock !== "waiting";
const MARKS = [["grab", "1"], ["pour", "2"], ["dispose", "3"]];
const COMMANDS = [
  ["start", "Start trial", "", (s) => s.kind === "trial" && !s.running],
  ["pause", "Pause", "secondary", (s) => s.running && !s.paused],
  ["resume", "Resume", "", (s) => s.running && s.paused],
  ["abort", "Abort trial", "danger", (s) => s.running],
  ...MARKS.map(([name, key]) => [`mark-${name}`, `Mark ${name} (${key})`, "secondary", clockStarted]),
  ["recover", "Recover the robot", "", (s) => Boolean(s.arm && s.arm.fault)],
  ["close", "Close session", "secondary", () => true],
];
const PATHS = {
  start: (id) => `/api/admin/participants/${id}/start-trial`,
  close: (id) => `/api/admin/participants/${id}/live/close`,
  recover: (id) => `/api/admin/participants/${id}/robot/recover`,
  ...Object.fromEntries(MARKS.map(([name]) => [`mark-${name}`, (id) => `/api/admin/participants/${id}/trial/mark/${name}`])),
};

const CONFIRM = {
  abort: (code) => `Abort the running trial of ${code}? It will be offered again.`,
  close: (code) => `Close the live session of ${code}? Its worker stops; a running trial ends and is `
    + "offered again. Their page starts a new session when it comes back.",
  recover: (code, s) => `Recover the robot of ${code} from its error (${s.arm && s.arm.fault})? First check `
    + "that the arm and its workspace are clear and safe.",
};
const CONFIRM_ACTION = { abort: "Abort the trial", close: "Close the session", recover: "Recover the robot" };

/** {element, update(session)} for participant `id` (`code` names them in messages). */
export function trialControls(id, code, onDone = () => {}, { hotkeys = false } = {}) {
  const buttons = {};
  let session = {};
  const element = h("div", { class: "row-actions" }, COMMANDS.map(([cmd, label, cls]) => {
    const b = h("button", { type: "button", class: cls || null, "aria-label": `${label} (${code})`, hidden: true }, label);
    b.addEventListener("click", async () => {
      if (CONFIRM[cmd] && !(await confirmAction(CONFIRM[cmd](code, session), { action: CONFIRM_ACTION[cmd] }))) return;
      b.disabled = true;
      try {
        await adminApi("POST", cmd in PATHS ? PATHS[cmd](id) : `/api/admin/participants/${id}/trial/${cmd}`);
        announce(`${label}: done for ${code}.`);
      } catch (err) {
        alert(`${label} failed for ${code}: ${err.message}`);
      } finally {
        b.disabled = false;
        onDone();
      }
    });
    buttons[cmd] = b;
    return b;
  }));
  if (hotkeys) {
    document.addEventListener("keydown", (e) => {
      const tag = e.target && e.target.tagName ? e.target.tagName.toLowerCase() : "";
      if (e.repeat || e.ctrlKey || e.metaKey || e.altKey || ["input", "textarea", "select"].includes(tag)) return;
      const mark = MARKS.find(([, key]) => key === e.key);
      const b = mark && buttons[`mark-${mark[0]}`];
      if (b && !b.hidden && !b.disabled) {
        e.preventDefault();
        b.click();
      }
    });
  }
  return {
    element,
    update(s) {
      session = s;
      for (const [cmd, , , visible] of COMMANDS) buttons[cmd].hidden = !visible(s);
    },
  };
}
