// One study: enrol participants (their link, copyable, and a QR code, shown once) and the
// participants with their assignment and where they are.

import { h, replace, announce } from "../dom.js";
import { adminApi, startPage, labelsOf, runningTrialText } from "./common.js";
import { linkBox } from "./link-box.js";

const studyId = Number(location.pathname.split("/").filter(Boolean).pop());
let labels = {};
let signature = "";

function order(ids) {
  return ids.map((id) => `${id} (${labels[id] || "?"})`).join(" → ");
}

async function loadStudy() {
  const studies = await adminApi("GET", "/api/admin/studies");
  const study = studies.find((s) => s.id === studyId);
  if (!study) {
    replace(document.getElementById("study-info"), h("p", { class: "error" }, `There is no study ${studyId}.`));
    return null;
  }
  labels = labelsOf(study);
  document.getElementById("study-title").textContent = study.name;
  document.title = `${study.name} · teleop-study`;
  replace(document.getElementById("study-info"),
    h("p", {}, `Protocol “${study.protocol_name}”. Conditions: ${study.conditions.map((c) => `${c.id} shown as “${c.label}”`).join(", ")}.`));
  return study;
}

async function loadParticipants() {
  const list = await adminApi("GET", `/api/admin/studies/${studyId}/participants`);
  const sig = JSON.stringify(list.map((p) => [p.id, p.status_text, p.step_text, Boolean(p.live), p.live && p.live.running]));
  if (sig === signature) return;
  signature = sig;
  const box = document.getElementById("participants");
  if (!list.length) return replace(box, h("p", {}, "Nobody is enrolled yet."));
  replace(box, h("table", {},
    h("caption", { class: "visually-hidden" }, "Participants of this study"),
    h("thead", {}, h("tr", {}, ["Code", "Status", "Current step", "Condition order", "Assignment", "Live"].map((t) => h("th", { scope: "col" }, t)))),
    h("tbody", {}, list.map((p) => h("tr", {},
      h("td", {}, h("a", { href: `/admin/participants/${p.id}` }, p.code)),
      h("td", {}, p.status_text),
      h("td", {}, p.step_text),
      h("td", {}, order(p.condition_order)),
      h("td", {}, p.assignment_method + (p.latin_square_row !== null ? `, row ${p.latin_square_row}` : "")),
      h("td", {}, p.live ? (p.live.running ? runningTrialText(p.live) : "connected") : "–"))))));
}

let answersSignature = "";

/** One value as the dashboard shows it: "–" for none, else at most one decimal. */
function value(v) {
  return v === null || v === undefined ? "–" : String(Math.round(v * 10) / 10);
}

async function loadAnswers() {
  const rows = await adminApi("GET", `/api/admin/studies/${studyId}/answers`);
  const sig = JSON.stringify(rows);
  if (sig === answersSignature) return;
  answersSignature = sig;
  replace(document.getElementById("answers"), h("table", { id: "answers-table" },
    h("caption", { class: "visually-hidden" }, "Questionnaire medians per condition"),
    h("thead", {}, h("tr", {}, ["Condition", "Questionnaire", "n", "Raw TLX (median)", "Items (median)"].map((t) => h("th", { scope: "col" }, t)))),
    h("tbody", {}, rows.map((r) => h("tr", { dataset: { condition: r.condition_id, instrument: r.instrument } },
      h("td", {}, `${r.condition_id} (${r.label})`),
      h("td", {}, r.title),
      h("td", { class: "num" }, String(r.n)),
      h("td", { class: "num" }, value(r.raw_tlx_median)),
      h("td", {}, r.n ? Object.entries(r.item_medians).map(([item, v]) => `${item} ${value(v)}`).join(", ") : "–"))))));
}

/** Why participants on other machines could not use the links made here (a loopback
 * address; plain http, where their gamepad does not work), from the server. */
async function loadLinkWarnings() {
  const links = await adminApi("GET", "/api/admin/dashboard/links");
  replace(document.getElementById("link-warnings"), links.warnings.map((w) =>
    h("p", { class: "notice link-warning", dataset: { kind: w.kind } }, h("strong", {}, "Links: "), w.message)));
}

function showEnrolled(body) {
  replace(document.getElementById("enrolled"), h("div", { class: "card success", id: "enrolment" },
    h("h3", {}, `Enrolled ${body.code}`),
    h("p", {}, `Condition order: ${order(body.condition_order)}.`),
    h("p", {}, h("strong", {}, "The link is shown only now"), " (only a hash of it is kept). Give it to the participant: copy it, or let them scan the code."),
    linkBox(body)));
  announce(`Enrolled ${body.code}. The link is shown once.`);
}

document.getElementById("enrol-form").addEventListener("submit", async (e) => {
  e.preventDefault();
  const error = document.getElementById("enrol-error");
  error.textContent = "";
  const code = document.getElementById("enrol-code").value.trim();
  if (code && !/^[A-Za-z0-9_-]+$/.test(code)) {
    error.textContent = "A code may have letters, digits, - and _ only.";
    return;
  }
  try {
    const body = await adminApi("POST", `/api/admin/studies/${studyId}/participants`, code ? { code } : {});
    document.getElementById("enrol-code").value = "";
    await showEnrolled(body);
    signature = "";
    await loadParticipants();
  } catch (err) {
    error.textContent = `Could not enrol: ${err.message}`;
  }
});

startPage().then(async () => {
  if (await loadStudy()) {
    await loadParticipants();
    await loadAnswers();
    await loadLinkWarnings();
    setInterval(() => loadParticipants().catch(() => {}), 3000);
    setInterval(() => loadAnswers().catch(() => {}), 10000);
  }
});
