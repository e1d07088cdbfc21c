// The last step: the participant presses Finish.

import { h } from "../dom.js";

export function show(root, app) {
  const error = h("p", { class: "error", role: "alert" });
  const button = h("button", { type: "button", class: "big" }, "Finish");
  button.addEventListener("click", async () => {
    button.disabled = true;
    try {
      await app.step(() => app.api.finish());
    } catch (err) {
      error.textContent = `Could not finish: ${err.message}. Please try again.`;
      button.disabled = false;
    }
  });
  root.append(h("h1", {}, "Nearly done"), h("p", { class: "lead" }, app.state.next),
    error, h("div", { class: "actions" }, button));
  return {};
}
