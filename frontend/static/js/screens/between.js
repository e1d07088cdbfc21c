// Between trials and conditions: what comes next in plain words (the server's), the
// condition's label only, and Start. The live connection and the 3-D view open here
// already, so the scene is on the screen when the trial starts.

import { h } from "../dom.js";
import { controlsTable } from "../help.js";

export const view = "between"; // the 3-D view shows beside it: it is loaded before the trial starts

export function show(root, app) {
  const state = app.state;
  const step = state.step;
  const error = h("p", { class: "error", role: "alert" });
  const start = h("button", { type: "button", class: "big", id: "start-trial" }, "Start the trial");
  start.addEventListener("click", async () => {
    start.disabled = true;
    error.textContent = "";
    try {
      await app.step(() => app.api.startTrial(step.id));
    } catch (err) {
      error.textContent = `The trial could not start: ${err.message}. Please try again, or tell the experimenter.`;
      start.disabled = false;
    }
  });
  const kind = step.trial_kind === "training" ? "Practice" : "Test";
  const first = step.trial_index === 1 && step.trial_kind === "training";
  root.append(...[
    h("h1", {}, first ? `Next: ${step.label}` : `${step.label}: ${kind.toLowerCase()} trial ${step.trial_index}`),
    first ? h("p", { class: "lead" }, `You now use ${step.position > 1 ? "a new" : "the first"} way of controlling the robot, called “${step.label}”.${step.position > 1 ? " It may behave differently from the one before." : ""} The practice trials are there to get used to it.`) : null,
    h("p", { class: "lead", id: "next-words" }, state.next),
    h("p", {}, `When you press Start, the scene is set up again and the timer (${Math.round(step.duration_s)} seconds) starts. Take a break first if you like: nothing starts until you press Start.`),
    error,
    h("div", { class: "actions" }, start,
      h("button", { type: "button", class: "secondary", onclick: () => app.recheck() }, "Check the controller again")),
    h("h2", {}, "Reminder: the controls"),
    controlsTable("The controls", Boolean(state.robot))].filter(Boolean));
  return {
    update(s) {
      const words = root.querySelector("#next-words");
      if (words && words.textContent !== s.next) words.textContent = s.next;
    },
  };
}
