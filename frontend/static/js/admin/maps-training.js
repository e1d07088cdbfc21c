// Train a map from a saved demonstration file (a background job on the server, polled for its
// progress), show its audit, list the maps, and give the YAML of a protocol condition using one.

import { h, replace, announce } from "../dom.js";
import { adminApi, copyText } from "./common.js";

const POLL_MS = 500;
const NAME = /^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$/;
const $ = (id) => document.getElementById(id);

//: the audit's measures (models/evaluation/properties.py), in order, with what they mean
const AUDIT = [
  ["oddness_error", "Oddness error", "‖f(x, a) + f(x, −a)‖ relative to ‖f(x, a)‖: 0 when the opposite stick reverses the motion"],
  ["drift", "Drift", "motion with the stick centred, relative to full deflection: 0 when a let-go stick stops the arm"],
  ["reversibility_error", "Reversibility error", "distance from the start after moving and moving back, relative to the path"],
  ["monotonicity_violation_rate", "Monotonicity violations", "share of states where pushing the stick further moves the arm slower"],
  ["lipschitz_stick_max", "Lipschitz in the stick (max)", "largest change of velocity per unit of stick"],
  ["lipschitz_stick_p99", "Lipschitz in the stick (99th percentile)", ""],
  ["lipschitz_state_max", "Lipschitz in the state (max)", "largest change of velocity per unit of state (in standard deviations)"],
  ["lipschitz_state_p99", "Lipschitz in the state (99th percentile)", ""],
  ["states", "States audited", "held-out states of the demonstrations"],
];

function number(v) {
  if (v === null || v === undefined) return "–";
  if (typeof v !== "number") return String(v);
  if (Number.isInteger(v)) return String(v);
  return Math.abs(v) >= 1e-3 && Math.abs(v) < 1e4 ? v.toPrecision(3) : v.toExponential(2);
}

/** A condition id for a map name (a snake_case identifier of at most 40 characters). */
export function conditionId(name) {
  let id = name.toLowerCase().replace(/[^a-z0-9]+/g, "_").replace(/^_+|_+$/g, "");
  if (!/^[a-z]/.test(id)) id = `map_${id}`;
  return id.slice(0, 40).replace(/_+$/, "");
}

/** The YAML of a protocol condition using the map `reference` (maps/<name>). */
export function conditionYaml(reference) {
  const name = reference.split("/").pop();
  return [
    `  - id: ${conditionId(name)}`,
    "    kind: action_map",
    `    map: ${reference}`,
    "    speed_gain: 1.0",
    "    label: Method E  # what participants see: it must not name the map",
  ].join("\n");
}

export class MapsTraining {
  constructor(showError) {
    this.showError = showError;
    this.files = [];
    this.nameEdited = false;
    this.polling = null;
  }

  start() {
    $("train-form").addEventListener("submit", (e) => { e.preventDefault(); this.train(); });
    $("train-name").addEventListener("input", () => { this.nameEdited = $("train-name").value.trim() !== ""; });
    $("train-demos").addEventListener("change", () => this.suggestName());
    $("train-variant").addEventListener("change", () => this.suggestName());
    this.refreshMaps(true);
  }

  /** The saved files, as the choices of the form. */
  setFiles(files) {
    const select = $("train-demos");
    const before = select.value;
    this.files = files.filter((f) => !f.error);
    if (!this.files.length) {
      replace(select, h("option", { value: "" }, "no demonstration file saved yet"));
      select.disabled = true;
      $("train").disabled = true;
      return;
    }
    select.disabled = false;
    $("train").disabled = false;
    replace(select, this.files.map((f) => h("option", { value: f.name },
      `${f.name} (${f.trajectories} demonstration${f.trajectories === 1 ? "" : "s"})`)));
    if (this.files.some((f) => f.name === before)) select.value = before;
    this.suggestName();
  }

  /** Choose the file `name` in the form (just saved). */
  choose(name) {
    if (this.files.some((f) => f.name === name)) $("train-demos").value = name;
    this.suggestName();
  }

  suggestName() {
    if (this.nameEdited) return;
    const demos = $("train-demos").value;
    $("train-name").value = demos ? `${demos}-${$("train-variant").value}`.slice(0, 64) : "";
  }

  async train() {
    const error = $("train-error");
    error.textContent = "";
    const name = $("train-name").value.trim();
    const epochs = Number($("train-epochs").value);
    const fields = { "train-name": NAME.test(name), "train-epochs": Number.isInteger(epochs) && epochs >= 1 && epochs <= 5000 };
    for (const [id, ok] of Object.entries(fields)) {
      if (ok) $(id).removeAttribute("aria-invalid"); else $(id).setAttribute("aria-invalid", "true");
    }
    if (!fields["train-name"]) {
      error.textContent = "Give the map a name: 1 to 64 letters, digits, “-” or “_”, starting with a letter or digit.";
      $("train-name").focus();
      return;
    }
    if (!fields["train-epochs"]) {
      error.textContent = "Epochs must be a whole number from 1 to 5000.";
      $("train-epochs").focus();
      return;
    }
    const button = $("train");
    button.disabled = true;
    try {
      const job = await adminApi("POST", "/api/admin/maps/train",
        { demos: $("train-demos").value, variant: $("train-variant").value, name, epochs });
      this.nameEdited = false;
      this.follow(job);
      $("job-progress").focus();
    } catch (err) {
      error.textContent = `Could not start the training: ${err.message}`;
    } finally {
      button.disabled = this.files.length === 0;
    }
  }

  /** Show `job` and poll it until it is done or failed. */
  follow(job) {
    clearTimeout(this.polling);
    $("job").hidden = false;
    replace($("job-result"));
    const name = job.out.split(/[\\/]/).pop();
    $("job-heading").textContent = `Training maps/${name} (${job.variant}, ${job.epochs} epochs)`;
    $("job-progress").setAttribute("tabindex", "-1");
    let last = null;
    const show = (j) => {
      const pct = Math.round(100 * (j.progress || 0));
      $("job-progress").value = j.progress || 0;
      $("job-progress").setAttribute("aria-valuetext", `${pct} %`);
      $("job-percent").textContent = `${pct} %`;
      const text = j.state === "done" ? `Done: the map is saved as maps/${name}, and audited.`
        : j.state === "failed" ? `Training failed: ${j.message || "no message"}`
        : j.state === "queued" ? "Waiting for the training before it to finish…"
        : j.loss === null || j.loss === undefined ? "Training… (the audit follows)"
        : `Training… epoch ${Math.round(j.progress * j.epochs)} of ${j.epochs}, loss ${j.loss.toPrecision(3)} (the audit follows)`;
      const status = $("job-text");
      status.className = j.state === "failed" ? "error" : j.state === "done" ? "success" : "";
      if (status.textContent !== text) status.textContent = text;
      if (j.state !== last && (j.state === "done" || j.state === "failed")) announce(text);
      last = j.state;
    };
    const poll = async () => {
      let j;
      try {
        j = await adminApi("GET", `/api/admin/maps/jobs/${encodeURIComponent(job.id)}`);
      } catch (err) {
        $("job-text").textContent = `Could not read the training's progress (${err.message}); trying again…`;
        this.polling = setTimeout(poll, 2000);
        return;
      }
      show(j);
      if (j.state === "done") {
        this.showResult(j);
        await this.refreshMaps();
        this.showSnippet(`maps/${name}`);
      } else if (j.state !== "failed") {
        this.polling = setTimeout(poll, POLL_MS);
      }
    };
    show(job);
    poll();
  }

  showResult(job) {
    const r = job.result || {};
    const a = job.audit || {};
    const rows = AUDIT.filter(([key]) => key in a).map(([key, label, meaning]) =>
      h("tr", { dataset: { measure: key } }, h("th", { scope: "row" }, label), h("td", { class: "num" }, number(a[key])),
        h("td", { class: "muted" }, meaning)));
    replace($("job-result"),
      h("dl", { class: "card", id: "train-result" },
        h("dt", {}, "Validation MSE"), h("dd", {}, number(r.validation_mse)),
        h("dt", {}, "Test MSE"), h("dd", {}, number(r.test_mse)),
        h("dt", {}, "Training tuples"), h("dd", {}, number(r.tuples)),
        h("dt", {}, "Training time"), h("dd", {}, r.train_seconds === undefined ? "–" : `${r.train_seconds.toFixed(1)} s`)),
      rows.length
        ? h("table", { id: "audit-table" },
          h("caption", {}, "Audit: teleoperation properties of the new map on held-out states"),
          h("thead", {}, h("tr", {}, h("th", { scope: "col" }, "Measure"), h("th", { scope: "col", class: "num" }, "Value"),
            h("th", { scope: "col" }, "Meaning"))),
          h("tbody", {}, rows))
        : h("p", { class: "error" }, "The audit did not run; run it on the command line: teleop-study audit."));
  }

  async refreshMaps(followRunning = false) {
    let data;
    try {
      data = await adminApi("GET", "/api/admin/maps");
    } catch (err) {
      this.showError(`Could not read the maps: ${err.message}`);
      return;
    }
    const box = $("maps");
    if (!data.maps.length) {
      replace(box, h("p", {}, "No map yet under the maps folder."));
    } else {
      replace(box, h("table", { id: "maps-table" }, h("caption", { class: "visually-hidden" }, "Maps"),
        h("thead", {}, h("tr", {}, ["Reference", "Variant", "Epochs", "Validation MSE", "Protocol"]
          .map((c, i) => h("th", { scope: "col", class: i === 2 || i === 3 ? "num" : null }, c)))),
        h("tbody", {}, data.maps.map((m) => h("tr", { dataset: { map: m.reference } },
          h("th", { scope: "row" }, h("code", {}, m.reference)), h("td", {}, m.variant || "–"),
          h("td", { class: "num" }, number(m.epochs)), h("td", { class: "num" }, number(m.validation_mse)),
          h("td", {}, h("button", { type: "button", class: "secondary small", onclick: () => this.showSnippet(m.reference, true) },
            "Use in a protocol", h("span", { class: "visually-hidden" }, `: ${m.reference}`))))))));
    }
    if (followRunning && !this.polling) {
      const running = (data.jobs || []).filter((j) => j.state === "running" || j.state === "queued");
      if (running.length) this.follow(running[running.length - 1]);
    }
  }

  /** The YAML of a condition using `reference`, with a Copy button. */
  showSnippet(reference, focus = false) {
    const box = $("snippet");
    const yaml = conditionYaml(reference);
    const text = h("textarea", { id: "snippet-yaml", class: "snippet", readonly: true, rows: 5, spellcheck: "false",
                                 "aria-describedby": "snippet-help" });
    text.value = yaml;
    const copied = h("span", { role: "status", class: "muted" });
    const copy = h("button", { type: "button", id: "copy-snippet", class: "secondary" }, "Copy");
    copy.addEventListener("click", async () => {
      copied.textContent = (await copyText(yaml, text)) ? "Copied." : "Select the text and copy it (Ctrl+C).";
    });
    replace(box,
      h("h3", { id: "snippet-heading" }, `Use ${reference} in a protocol`),
      h("p", { id: "snippet-help" }, "Add this condition under ", h("code", {}, "conditions:"), " in the protocol's YAML file, "
        + "and its id to ", h("code", {}, "counterbalanced:"), " (or ", h("code", {}, "first:"), "). "
        + "The map reference is relative to the server's map folder, so the protocol works on any machine. "
        + "The label is all participants see: keep it neutral."),
      h("label", { for: "snippet-yaml" }, "Condition (YAML)"),
      text,
      h("div", { class: "actions tight" }, copy, copied));
    box.hidden = false;
    if (focus) text.focus();
  }
}
