// The list of studies, with their conditions, and a form for a new study.

import { h, replace } from "../dom.js";
import { adminApi, startPage, when } from "./common.js";

async function load() {
  const studies = await adminApi("GET", "/api/admin/studies");
  const box = document.getElementById("studies");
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

document.getElementById("study-form").addEventListener("submit", async (e) => {
  e.preventDefault();
  const error = document.getElementById("study-error");
  const name = document.getElementById("study-name").value.trim();
  if (!name) {
    error.textContent = "Give the study a name.";
    document.getElementById("study-name").focus();
    return;
  }
  try {
    const study = await adminApi("POST", "/api/admin/studies", { name, protocol: document.getElementById("study-protocol").value });
    location.assign(`/admin/studies/${study.id}`);
  } catch (err) {
    error.textContent = `Could not create the study: ${err.message}`;
  }
});

startPage().then(load);
