// A question before an action that cannot be taken back (abort, close, withdraw, a new link),
// as a modal <dialog> instead of the browser's confirm(): the safe choice has the focus, so
// Enter or Escape never does the harm by accident, and the buttons say what they do.

import { h } from "../dom.js";

let asked = 0;

/** Ask `message`; resolves true when `action` (the button's words) is chosen, false for
 * `cancel`, Escape or a click outside. */
export function confirmAction(message, { action, cancel = "Cancel" }) {
  return new Promise((resolve) => {
    const id = `confirm-text-${++asked}`;
    const no = h("button", { type: "button", class: "secondary", "data-choice": "cancel" }, cancel);
    const yes = h("button", { type: "button", class: "danger", "data-choice": "action" }, action);
    const dialog = h("dialog", { class: "confirm", "aria-labelledby": id },
      h("p", { id }, message), h("div", { class: "actions" }, no, yes));
    const done = (answer) => {
      dialog.close();
      dialog.remove();
      resolve(answer);
    };
    no.addEventListener("click", () => done(false));
    yes.addEventListener("click", () => done(true));
    dialog.addEventListener("cancel", (e) => { e.preventDefault(); done(false); }); // Escape
    dialog.addEventListener("click", (e) => { if (e.target === dialog) done(false); }); // the backdrop
    document.body.append(dialog);
    dialog.showModal();
    no.focus();
  });
}
