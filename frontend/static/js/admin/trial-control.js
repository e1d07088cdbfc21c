// Start, pause, resume and abort a participant's trial, and close their live session, from
// the dashboard (shared by the live table and the participant's page). Buttons are made once and shown or hidden as the
// session's state changes, so the keyboard focus is not lost at each refresh.

import { h, announce } from "../dom.js";
import { adminApi } from "./common.js";
import { confirmAction } from "./confirm-dialog.js";

const COMMANDS = [
  ["start", "Start trial", "", (s) => s.kind === "trial" && !s.running],
  ["pause", "Pause", "secondary", (s) => s.running && !s.paused],
  ["resume", "Resume", "", (s) => s.running && s.paused],
  ["abort", "Abort trial", "danger", (s) => s.running],
  ["close", "Close session", "secondary", () => true],
];

const CONFIRM = {
  abort: (code) => `Abort the running trial of ${code}? It will be offered again.`,
  close: (code) => `Close the live session of ${code}? Its worker stops; a running trial ends and is `
    + "offered again. Their page starts a new session when it comes back.",
};
const CONFIRM_ACTION = { abort: "Abort the trial", close: "Close the session" };

/** {element, update(session)} for participant `id` (`code` names them in messages). */
export function trialControls(id, code, onDone = () => {}) {
  const buttons = {};
  const element = h("div", { class: "row-actions" }, COMMANDS.map(([cmd, label, cls]) => {
    const b = h("button", { type: "button", class: cls || null, "aria-label": `${label} (${code})`, hidden: true }, label);
    b.addEventListener("click", async () => {
      if (CONFIRM[cmd] && !(await confirmAction(CONFIRM[cmd](code), { action: CONFIRM_ACTION[cmd] }))) return;
      b.disabled = true;
      try {
        if (cmd === "start") await adminApi("POST", `/api/admin/participants/${id}/start-trial`);
        else if (cmd === "close") await adminApi("POST", `/api/admin/participants/${id}/live/close`);
        else await adminApi("POST", `/api/admin/participants/${id}/trial/${cmd}`);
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
  return {
    element,
    update(session) {
      for (const [cmd, , , visible] of COMMANDS) buttons[cmd].hidden = !visible(session);
    },
  };
}
