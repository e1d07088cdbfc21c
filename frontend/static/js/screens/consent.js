// The consent screen: what the study is, what is recorded, the right to stop; then consent.

import { h } from "../dom.js";

export function show(root, app) {
  const error = h("p", { class: "error", id: "consent-error", role: "alert" });
  const box = h("input", { type: "checkbox", id: "consent-box", "aria-describedby": "consent-error" });
  const button = h("button", { type: "submit", class: "big" }, "I agree — begin");
  const form = h("form", { novalidate: true },
    h("div", { class: "check" }, box,
      h("label", { for: "consent-box" }, "I have read the information above, and I agree to take part in this study.")),
    error,
    h("div", { class: "actions" }, button));
  form.addEventListener("submit", async (e) => {
    e.preventDefault();
    if (!box.checked) {
      error.textContent = "Please tick the box to say that you agree, or leave the study with the button at the bottom of the page.";
      box.focus();
      return;
    }
    button.disabled = true;
    try {
      await app.step(() => app.api.consent());
    } catch (err) {
      error.textContent = `Could not record your consent: ${err.message}. Please try again.`;
      button.disabled = false;
    }
  });
  root.append(
    h("h1", {}, "Welcome to the robot study"),
    h("p", { class: "lead" }, "Thank you for your interest. Please read this page before you begin."),
    h("h2", {}, "What you will do"),
    h("p", {}, "You will move a simulated robot arm on this screen with a gamepad (or the keyboard). The robot should pick up a cup from the top of a blue box, pour what is in it into the red container in the middle, and then throw the cup into the green bin in the corner."),
    h("p", {}, "You will try several ways of controlling the robot, one after the other. With each, there are short practice trials and then test trials, each with a time limit. After each way of controlling, you answer a few questions about it. There is no time limit on the questions."),
    h("h2", {}, "What is recorded"),
    h("p", {}, "The study records your stick and button input, the robot's motion, the time you take, and your answers. It does not record video, sound or your name: your data are kept under a participant code."),
    h("h2", {}, "Your rights"),
    h("p", {}, "Taking part is voluntary. You may stop at any time without giving a reason, with the “Leave the study” button at the bottom of every page, or by telling the experimenter. You can take a break between trials whenever you like."),
    form);
  return {};
}
