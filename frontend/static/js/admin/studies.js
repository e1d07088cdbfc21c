// The list of studies, with their conditions, and a form for a new study: a bundled protocol,
// or one's own (uploaded or pasted), checked on the server before the study is made.

import { h, replace, announce } from "../dom.js";
import { adminApi, startPage, when } from "./common.js";

const $ = (id) => document.getElementById(id);

async function load() {
  const studies = await adminApi("GET", "/api/admin/studies");
  const box = $("studies");
  if (!studies.length) return replace(box, h("p", {}, "No study yet."));
  replace(box, studies.map((s) => h("section", { class: "card", "aria-labelledby": `study-${s.id}` },
    h("h2", { id: `study-${s.id}` }, h("a", { href: `/admin/studies/${s.id}` }, s.name)),
    h("p", {}, `Protocol “${s.protocol_name}”, created ${when(s.created_at)}; ${s.participants} participant${s.participants === 1 ? "" : "s"}.`),
    h("table", {},
      h("caption", { class: "visually-hidden" }, `Conditions of ${s.name}`),
      h("thead", {}, h("tr", {}, ["Condition id", "Label (what participants see)", "Kind", "Map", "Speed gain"].map((t) => h("th", { scope: "col" }, t)))),
      h("tbody", {}, s.conditions.map((c) => h("tr", {}, h("td", {}, c.id), h("td", {}, c.label), h("td", {}, c.kind),
        h("td", {}, c.map || "–"), h("td", { class: "num" }, String(c.speed_gain)))))),
    h("p", {}, h("a", { class: "button secondary", href: `/admin/studies/${s.id}` }, `Open ${s.name}: participants and enrolment`)))));
}

// --- the protocol of a new study ------------------------------------------------------------
const choice = () => document.querySelector("input[name=protocol]:checked").value;
/** The body naming the chosen protocol, as both the check and the study's creation take it. */
const protocolBody = () => (choice() === "own" ? { protocol_yaml: $("protocol-text").value } : { protocol: choice() });
let checked = null; // {key, ok}: the last check, for the protocol as it was then

const seconds = (s) => (s >= 60 && s % 60 === 0 ? `${s / 60} min` : `${s} s`);
const yesNo = (b) => (b ? "yes" : "no");

function showError(text) {
  const error = $("study-error");
  error.textContent = text;
  error.hidden = !text;
}

function problemsView(errors) {
  return [
    h("h3", {}, `The protocol has ${errors.length} problem${errors.length === 1 ? "" : "s"}`),
    h("ul", { class: "protocol-problems" }, errors.map((e) => h("li", {},
      h("strong", {}, e.line ? `Line ${e.line}` : "The whole text"), e.field ? `, ${e.field}` : "", `: ${e.message}`))),
    h("p", {}, "Correct the text and check it again."),
  ];
}

function previewView(p) {
  const order = [p.first ? `${p.first} first` : null,
    p.counterbalanced.length ? `then ${p.counterbalanced.join(", ")} counterbalanced (${p.counterbalancing.replace("_", " ")})` : null]
    .filter(Boolean).join(", ") || "as listed";
  return [
    h("h3", {}, `The protocol is ready: “${p.name}”`),
    p.description ? h("p", {}, p.description) : null,
    h("table", {},
      h("caption", {}, "Conditions"),
      h("thead", {}, h("tr", {}, ["Condition id", "Label (what participants see)", "Kind", "Map"].map((t) => h("th", { scope: "col" }, t)))),
      h("tbody", {}, p.conditions.map((c) => h("tr", {}, h("td", {}, c.id), h("td", {}, c.label), h("td", {}, c.kind),
        h("td", {}, c.map || "–"))))),
    h("dl", { class: "protocol-plan" },
      h("dt", {}, "Order of the conditions"), h("dd", {}, order),
      h("dt", {}, "Trials in each condition"), h("dd", {}, p.trials.map((t, i) => `${i + 1}. ${t.kind}, ${seconds(t.duration_s)}`).join("; ")),
      h("dt", {}, "Questionnaires after each condition"), h("dd", {}, p.questionnaires.join(", ") || "none"),
      h("dt", {}, "Trial clock"), h("dd", {}, `waits for the page: ${yesNo(p.clock.wait_for_page)}; pauses while the page is away: `
        + `${yesNo(p.clock.pause_when_page_away)}; the page needs: ${p.clock.page_needs.join(" and ") || "nothing"}`),
      h("dt", {}, "A session"), h("dd", {}, `${p.steps} steps, ${seconds(p.trial_time_s)} of trials in all`)),
  ];
}

/** Check the chosen protocol on the server and show the result; true when it is ready. */
async function checkProtocol() {
  const body = protocolBody();
  const key = JSON.stringify(body);
  const box = $("protocol-result");
  showError("");
  if (body.protocol_yaml !== undefined && !body.protocol_yaml.trim()) {
    showError("Upload a protocol file or paste its text first.");
    $("protocol-text").focus();
    return false;
  }
  let result;
  try {
    result = await adminApi("POST", "/api/admin/protocols/check", body);
  } catch (err) {
    showError(`Could not check the protocol: ${err.message}`);
    return false;
  }
  checked = { key, ok: result.ok };
  replace(box, h("div", { class: result.ok ? "success" : "error" }, result.ok ? previewView(result.preview) : problemsView(result.errors)));
  announce(result.ok ? "The protocol is ready; its plan is shown." : `The protocol has ${result.errors.length} problems.`);
  return result.ok;
}

function showChoice() {
  $("own-protocol").hidden = choice() !== "own";
  replace($("protocol-result"));
}

document.querySelectorAll("input[name=protocol]").forEach((r) => r.addEventListener("change", showChoice));
$("protocol-text").addEventListener("input", () => replace($("protocol-result")));
$("protocol-file").addEventListener("change", async (e) => {
  const file = e.target.files[0];
  if (!file) return;
  $("protocol-text").value = await file.text();
  await checkProtocol();
});
$("protocol-check").addEventListener("click", checkProtocol);

$("study-form").addEventListener("submit", async (e) => {
  e.preventDefault();
  const name = $("study-name").value.trim();
  if (!name) {
    showError("Give the study a name.");
    $("study-name").focus();
    return;
  }
  const body = protocolBody();
  // one's own text is made into a study only as it was checked (checked again if it changed)
  if (body.protocol_yaml !== undefined && !(checked && checked.key === JSON.stringify(body) && checked.ok)) {
    if (!(await checkProtocol())) return;
  }
  try {
    const study = await adminApi("POST", "/api/admin/studies", { name, ...body });
    location.assign(`/admin/studies/${study.id}`);
  } catch (err) {
    showError(`Could not make the study: ${err.message}`);
  }
});

startPage().then(load);
