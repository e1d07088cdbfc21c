// Live sessions, refreshed every second: state, condition, trial, time left, resets,
// subtasks, latency, the participant's page (its view's render rate and the share of stale
// input, flagged when a slow page would spoil the trial) and loop rate; trial controls; a
// second 3-D view of a scene.

import { h, replace } from "../dom.js";
import { adminApi, startPage, seconds, runningTrialText, subtasksText } from "./common.js";
import { trialControls } from "./trial-control.js";

const COLUMNS = ["Participant", "State", "Condition", "Trial", "Time left", "Resets", "Subtasks", "Latency", "Page", "Loop", "Actions"];
const PAGE_COLUMN = COLUMNS.indexOf("Page");
const rows = new Map();
let tbody = null;
let viewing = null;

function stateText(s) {
  if (s.arm && s.arm.fault) return `robot stopped: ${s.arm.fault}`;
  if (s.session_status !== "active") return s.session_status;
  if (s.running) return runningTrialText(s);
  return s.kind === "trial" ? "waiting to start" : s.kind || "–";
}

function trialText(s) {
  if (s.kind !== "trial") return s.kind ? `${s.kind} (${s.step})` : "–";
  const attempt = s.running ? s.attempt : s.attempt + 1;  // state.attempt: the attempts started so far
  return `${s.trial_kind} ${s.trial_index} of ${s.trials_in_condition}${attempt > 1 ? `, attempt ${attempt}` : ""}`;
}

function showView(s) {
  viewing = s.participant_id;
  const section = document.getElementById("second-view");
  replace(section, h("h2", {}, `Second view: ${s.code}`),
    h("iframe", { class: "admin-view", src: s.view, title: `Live 3-D view of ${s.code}'s scene` }),
    h("div", { class: "actions" }, h("button", { type: "button", class: "secondary", onclick: closeView }, "Close the view")));
}

function closeView() {
  viewing = null;
  replace(document.getElementById("second-view"));
}

/** The page's render rate and stale input share, and whether either is past its limit. */
function pageText(stats, pagesOpen) {
  if (pagesOpen === 0) return ["no page open", false];
  if (!stats || stats.page_input === undefined || stats.page_input === null) return ["no page", false];
  const fps = stats.render_fps === null ? "view –" : `view ${Number(stats.render_fps).toFixed(0)} fps`;
  const stale = stats.stale_share === null ? "" : `, stale input ${(100 * stats.stale_share).toFixed(1)}%`;
  const input = stats.page_input === "none" ? ", no controller" : `, ${stats.page_input}`;
  const warned = (stats.page_warnings || []).length > 0;
  return [`${warned ? "⚠ " : ""}${fps}${stale}${input}`, warned];
}

function row(s) {
  const cells = COLUMNS.slice(0, -1).map(() => h("td", {}));
  cells[0].append(h("a", { href: `/admin/participants/${s.participant_id}` }, s.code));
  const controls = trialControls(s.participant_id, s.code, refresh);
  const view = h("button", { type: "button", class: "secondary", "aria-label": `View the scene of ${s.code}` }, "View");
  view.addEventListener("click", () => showView(rows.get(s.participant_id).session));
  controls.element.append(view);
  const tr = h("tr", { dataset: { participant: s.participant_id } }, cells, h("td", {}, controls.element));
  return { tr, cells, controls, session: s };
}

function update(r, s) {
  r.session = s;
  const values = [null, stateText(s), s.condition_id ? `${s.condition_id} (${s.label})` : "–", trialText(s),
    s.running ? seconds(s.t_left) : "–", s.resets === null || s.resets === undefined ? "–" : String(s.resets),
    subtasksText(s.subtasks), s.pages_open === 0 || s.latency_ms === null || s.latency_ms === undefined ? "–" : `${Math.round(s.latency_ms)} ms`,
    null, s.stats && s.stats.rate_hz ? `${Number(s.stats.rate_hz).toFixed(0)} Hz` : "–"];
  const [page, warned] = pageText(s.stats, s.pages_open);
  values[PAGE_COLUMN] = page;
  r.cells[PAGE_COLUMN].classList.toggle("warn", warned);
  values.forEach((v, i) => { if (v !== null && r.cells[i].textContent !== v) r.cells[i].textContent = v; });
  r.controls.update(s);
}

async function refresh() {
  let data;
  try {
    data = await adminApi("GET", "/api/admin/dashboard/live");
    document.getElementById("live-error").textContent = "";
  } catch (err) {
    document.getElementById("live-error").textContent = `Could not read the live sessions: ${err.message}`;
    return;
  }
  const box = document.getElementById("live");
  if (!data.sessions.length) {
    rows.clear();
    tbody = null;
    replace(box, h("p", { id: "no-sessions" }, "No live session now. A session starts when a participant opens a trial step."));
  } else {
    if (!tbody) {
      tbody = h("tbody", {});
      replace(box, h("table", { id: "live-table" }, h("caption", { class: "visually-hidden" }, "Live sessions"),
        h("thead", {}, h("tr", {}, COLUMNS.map((c) => h("th", { scope: "col" }, c)))), tbody));
    }
    const seen = new Set();
    for (const s of data.sessions) {
      seen.add(s.participant_id);
      if (!rows.has(s.participant_id)) {
        const r = row(s);
        rows.set(s.participant_id, r);
        tbody.append(r.tr);
      }
      update(rows.get(s.participant_id), s);
    }
    for (const [id, r] of rows) if (!seen.has(id)) { r.tr.remove(); rows.delete(id); }
  }
  if (viewing !== null && !rows.has(viewing)) closeView();
  const w = data.sample_writer;
  document.getElementById("writer").textContent =
    `Sample writer: ${w.state}, ${w.written} samples written, ${w.pending} pending${w.last_error ? `, last error: ${w.last_error}` : ""}.`;
}

startPage().then(() => {
  refresh();
  setInterval(refresh, 1000);
});
