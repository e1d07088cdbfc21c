// A questionnaire (NASA-TLX: six scales 0-100 in steps of 5; the Likert items: 1-7), as
// groups of radio buttons with the anchors shown. Nothing is sent incomplete: a missing
// answer is named at the top (with a link to it) and at its question. Answers are kept in
// localStorage (by token and step) as they are given, so a reload keeps them; there is
// no time limit.

import { h, announce } from "../dom.js";
import { ApiError } from "../api.js";

function draftKey(app, stepId) {
  return `teleop-study:answers:${app.token}:${stepId}`;
}

function loadDraft(key) {
  try {
    const value = JSON.parse(localStorage.getItem(key) || "{}");
    return value && typeof value === "object" ? value : {};
  } catch (err) {
    return {};
  }
}

export function show(root, app) {
  const step = app.state.step;
  const key = draftKey(app, step.id);
  const heading = h("h1", {}, "Questions");
  const body = h("div", {}, h("p", {}, "Loading the questions…"));
  root.append(heading, body);
  let destroyed = false;
  app.api.instrument(step.instrument).then((instrument) => {
    if (!destroyed) render(root, app, step, instrument, key, heading, body);
  }).catch((err) => {
    body.replaceChildren(h("p", { class: "error", role: "alert" },
      `The questions could not be loaded: ${err.message}. Reload the page to try again.`));
  });
  return { destroy: () => { destroyed = true; } };
}

function render(root, app, step, instrument, key, heading, body) {
  const answers = loadDraft(key);
  const values = [];
  for (let v = instrument.minimum; v <= instrument.maximum; v += instrument.step) values.push(v);
  const tlx = values.length > 10;
  heading.textContent = instrument.title;
  const summary = h("div", { class: "error", id: "form-errors", tabindex: "-1", role: "alert" });
  const progress = h("p", { class: "progress-note", id: "progress", "aria-live": "polite" });
  const errors = {};
  const sets = {};

  function count() {
    return instrument.items.filter((item) => answers[item.id] !== undefined).length;
  }
  function updateProgress() {
    progress.textContent = `${count()} of ${instrument.items.length} answered.`;
  }

  const fieldsets = instrument.items.map((item, index) => {
    const id = `q-${item.id}`;
    const err = h("p", { class: "item-error", id: `${id}-error` });
    errors[item.id] = err;
    const anchors = h("div", { class: "anchors", id: `${id}-anchors` },
      h("span", {}, tlx ? `${instrument.minimum} = ${item.low_anchor}` : item.low_anchor),
      h("span", {}, tlx ? `${instrument.maximum} = ${item.high_anchor}` : item.high_anchor));
    const scale = h("div", { class: `scale ${tlx ? "tlx" : "likert"}` }, values.map((v) => {
      const input = h("input", { type: "radio", name: item.id, value: String(v), id: `${id}-${v}`,
                                 checked: answers[item.id] === v });
      input.addEventListener("change", () => {
        answers[item.id] = v;
        localStorage.setItem(key, JSON.stringify(answers));
        err.textContent = "";
        sets[item.id].removeAttribute("aria-invalid");
        updateProgress();
      });
      return h("label", { for: `${id}-${v}` }, input, h("span", {}, String(v)));
    }));
    const fs = h("fieldset", { class: "item", id, "aria-describedby": `${id}-text ${id}-anchors ${id}-error` },
      h("legend", {}, `${index + 1}. ${item.title}`),
      h("p", { class: "question", id: `${id}-text` }, item.text),
      scale, anchors, err);
    sets[item.id] = fs;
    return fs;
  });

  const submit = h("button", { type: "submit", class: "big" }, "Submit the answers");
  const form = h("form", { novalidate: true, id: "questionnaire" },
    h("p", { class: "lead" }, instrument.instructions),
    h("p", {}, tlx
      ? `Each scale goes from ${instrument.minimum} to ${instrument.maximum} in steps of ${instrument.step}. Choose one value per scale; use the arrow keys or click. Take as long as you need.`
      : `Choose one number from ${instrument.minimum} to ${instrument.maximum} for each statement. Take as long as you need.`),
    summary, fieldsets, progress, h("div", { class: "actions" }, submit));

  function showProblems(problems) {
    summary.replaceChildren(h("p", {}, problems.length === 1 ? "One question needs an answer:" : `${problems.length} questions need an answer:`),
      h("ul", {}, problems.map(([itemId, message]) =>
        h("li", {}, h("a", { href: `#q-${itemId}` }, `${instrument.items.find((i) => i.id === itemId)?.title || itemId}: ${message}`)))));
    for (const [itemId, message] of problems) {
      if (!errors[itemId]) continue;
      errors[itemId].textContent = message;
      sets[itemId].setAttribute("aria-invalid", "true");
    }
    summary.focus();
  }

  form.addEventListener("submit", async (e) => {
    e.preventDefault();
    const missing = instrument.items.filter((item) => answers[item.id] === undefined)
      .map((item) => [item.id, "please choose a value"]);
    if (missing.length) return showProblems(missing);
    summary.replaceChildren();
    submit.disabled = true;
    const payload = {};
    for (const item of instrument.items) payload[item.id] = answers[item.id];
    try {
      await app.step(() => app.api.submit(step.id, payload), "Thank you, your answers are saved.");
      localStorage.removeItem(key);
    } catch (err) {
      submit.disabled = false;
      if (err instanceof ApiError && err.status === 409) {
        app.refresh(); // already submitted (from another tab), or the step moved on
      } else if (err instanceof ApiError && err.problems.length) {
        showProblems(err.problems.map((p) => [p.item, p.message]));
      } else {
        summary.replaceChildren(h("p", {}, `The answers could not be sent: ${err.message}. They are kept on this page; please try again.`));
        summary.focus();
      }
    }
  });
  body.replaceChildren(form);
  updateProgress();
  if (count()) announce(`${count()} answers were kept from before.`);
}
