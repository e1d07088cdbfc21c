// One participant: assignment, where they are, the live session (with trial controls and a
// second 3-D view), their trials with outcomes (override with a note) and replays, and withdrawal.

import { h, replace, announce } from "../dom.js";
import { SUBTASK_IDS } from "../meta.js";
import { adminApi, startPage, seconds, subtasksText, when, labelsOf, runningTrialText, sentence } from "./common.js";
import { confirmAction } from "./confirm-dialog.js";
import { linkBox } from "./link-box.js";
import { openReplay } from "./replay.js";
import { trialControls } from "./trial-control.js";

const pid = Number(location.pathname.split("/").filter(Boolean).pop());
const OUTCOMES = [["full", "full success"], ["no_pour", "all but the pour"], ["partial", "partial"], ["none", "none"]];
const OUTCOME_TEXT = Object.fromEntries(OUTCOMES);
/** An outcome as the override menu names it ("all but the pour", not `no_pour`). */
const outcomeText = (outcome) => (outcome ? OUTCOME_TEXT[outcome] || outcome : "–");
let participant = null;
let labels = {};
let controls = null;
let trialsSignature = "";
let viewOpen = false;

async function loadParticipant() {
  participant = await adminApi("GET", `/api/admin/participants/${pid}`);
  document.getElementById("participant-title").textContent = `Participant ${participant.code}`;
  document.getElementById("reissue-link").hidden = participant.status === "withdrawn";
  document.title = `${participant.code} · teleop-study`;
  const order = participant.condition_order.map((id) => `${id} (${labels[id] || "?"})`).join(" → ");
  replace(document.getElementById("participant-info"), h("dl", { class: "card" },
    h("dt", {}, "Status"), h("dd", { id: "p-status" }, participant.status_text),
    h("dt", {}, "Current step"), h("dd", { id: "p-step" }, participant.step_text),
    h("dt", {}, "Condition order"), h("dd", {}, order),
    h("dt", {}, "Assignment"), h("dd", {}, `${participant.assignment_method}${participant.latin_square_row !== null ? `, Latin square row ${participant.latin_square_row}` : ""}, enrolment ${participant.enrolment_index}`)));
  const live = participant.live ? await adminApi("GET", "/api/admin/dashboard/live") : null;
  renderLive(live ? live.sessions.find((x) => x.participant_id === pid) || null : null);
}

function renderLive(live) {
  const panel = document.getElementById("live-panel");
  if (!live) {
    controls = null;
    viewOpen = false;
    return replace(panel, h("p", {}, "No live session: it starts when the participant opens a trial step."));
  }
  if (!controls) {
    controls = trialControls(pid, participant.code, refresh, { hotkeys: true });
    const viewButton = h("button", { type: "button", class: "secondary", id: "toggle-view" }, "Show the 3-D view");
    const viewBox = h("div", { id: "view-box" });
    viewButton.addEventListener("click", () => {
      viewOpen = !viewOpen;
      viewButton.textContent = viewOpen ? "Hide the 3-D view" : "Show the 3-D view";
      replace(viewBox, viewOpen && live.view ? h("iframe", { class: "admin-view", src: live.view, title: `Live 3-D view of ${participant.code}'s scene` }) : null);
    });
    controls.element.append(viewButton);
    replace(panel, h("p", { id: "live-status", role: "status" }), controls.element, viewBox);
  }
  document.getElementById("live-status").textContent = liveText(live);
  controls.update({ running: live.running, paused: live.paused, clock: live.clock, arm: live.arm,
                    kind: live.session_status === "active" ? live.kind : null });
}

/** One line on the live session. With no participant page open, the latency is that of a page
 * gone, and between trials the subtasks are the last trial's: neither is shown as if current. */
function liveText(live) {
  const robot = robotText(live.arm);
  return robot ? `${robot} ${trialLine(live)}` : trialLine(live);
}

/** A real robot's state for the experimenter: stopped with its message, or the enabling button. */
function robotText(arm) {
  if (!arm || !arm.needs_enable) return null;
  if (arm.fault) return `The robot stopped: ${arm.fault}. See to the arm, then recover it.`;
  return `Robot: ${arm.resetting ? "going to its start pose, " : ""}enabling button ${arm.enabled ? "held" : "not held"}.`;
}

function trialLine(live) {
  const pageOpen = live.pages_open === undefined || live.pages_open > 0;
  const latency = pageOpen && live.latency_ms !== null ? `latency ${Math.round(live.latency_ms)} ms` : null;
  if (live.running) {
    const clock = runningTrialText(live);
    const state = sentence(pageOpen ? clock : `${live.paused ? "trial paused" : "trial held"}: the participant's page is not open`);
    return [`${state}. Time left ${seconds(live.t_left)}`, subtasksText(live.subtasks), latency].filter(Boolean).join("; ") + ".";
  }
  const state = pageOpen ? "The participant's page is open, no trial running" : "No participant page open, no trial running";
  const last = live.last_end ? `last trial: ${subtasksText(live.subtasks)}` : null;
  return [state, last, latency].filter(Boolean).join("; ") + ".";
}

function overrideForm(t) {
  const select = h("select", { "aria-label": `Outcome of trial ${t.id}` },
    OUTCOMES.map(([v, text]) => h("option", { value: v, selected: (t.override_outcome || t.outcome) === v }, text)));
  const note = h("input", { type: "text", maxlength: "2000", placeholder: "note", "aria-label": `Note for trial ${t.id}`, value: t.override_note || "" });
  const form = h("form", { class: "inline" }, select, note, h("button", { type: "submit" }, "Save"));
  form.addEventListener("submit", async (e) => {
    e.preventDefault();
    try {
      await adminApi("POST", `/api/admin/trials/${t.id}/override`, { outcome: select.value, note: note.value || null });
      announce(`Trial ${t.id}: outcome set to ${outcomeText(select.value)}.`);
      trialsSignature = "";
      await loadTrials();
    } catch (err) {
      document.getElementById("trials-error").textContent = `Could not save the outcome of trial ${t.id}: ${err.message}`;
    }
  });
  return form;
}

async function loadTrials() {
  const trials = await adminApi("GET", `/api/admin/participants/${pid}/trials`);
  const sig = JSON.stringify(trials.map((t) => [t.id, t.status, t.outcome, t.override_outcome, t.override_note]));
  if (sig === trialsSignature) return;
  trialsSignature = sig;
  const box = document.getElementById("trials");
  if (!trials.length) return replace(box, h("p", {}, "No trial yet."));
  replace(box, h("table", { id: "trials-table" },
    h("caption", { class: "visually-hidden" }, "Trials"),
    h("thead", {}, h("tr", {}, ["Trial", "Condition", "Kind", "Status", "Started", "Duration", "Resets", "Grab / pour / dispose", "Outcome", "Override", "Replay"].map((c) => h("th", { scope: "col" }, c)))),
    h("tbody", {}, trials.map((t) => h("tr", {},
      h("td", {}, `${t.id} (${t.step_id}${t.attempt > 1 ? `, attempt ${t.attempt}` : ""})`),
      h("td", {}, `${t.condition_id} (${labels[t.condition_id] || "?"}), position ${t.position}`),
      h("td", {}, `${t.kind} ${t.trial_index}`),
      h("td", {}, t.status),
      h("td", {}, when(t.started_at)),
      h("td", { class: "num" }, t.duration_s === null ? "–" : `${t.duration_s.toFixed(1)} s`),
      h("td", { class: "num" }, String(t.resets)),
      h("td", {}, subtasksText(Object.fromEntries(SUBTASK_IDS.map((id) => [id, t[`${id}_s`]])))),
      h("td", {}, t.override_outcome ? `${outcomeText(t.override_outcome)} (set by ${t.override_by}; automatic: ${outcomeText(t.outcome)})` : outcomeText(t.outcome)),
      h("td", {}, t.status === "running" ? "–" : overrideForm(t)),
      h("td", {}, t.status === "completed" ? replayButton(t) : "–"))))));
}

function replayButton(t) {
  return h("button", { type: "button", class: "secondary", dataset: { trial: t.id },
                       "aria-label": `Replay trial ${t.id}`,
                       onclick: () => openReplay(t, document.getElementById("replay-panel")) }, "Replay");
}

let answersSignature = "";

async function loadQuestionnaires() {
  const list = await adminApi("GET", `/api/admin/participants/${pid}/questionnaires`);
  const sig = JSON.stringify(list);
  if (sig === answersSignature) return;
  answersSignature = sig;
  const box = document.getElementById("questionnaires");
  if (!list.length) return replace(box, h("p", {}, "No questionnaire answered yet."));
  replace(box, h("table", { id: "questionnaires-table" },
    h("caption", { class: "visually-hidden" }, "Questionnaires answered"),
    h("thead", {}, h("tr", {}, ["Condition", "Questionnaire", "Submitted", "Answers", "Raw TLX"].map((c) => h("th", { scope: "col" }, c)))),
    h("tbody", {}, list.map((q) => h("tr", { dataset: { condition: q.condition_id, instrument: q.instrument } },
      h("td", {}, `${q.condition_id} (${q.label}), position ${q.position}`),
      h("td", {}, q.title),
      h("td", {}, when(q.submitted_at)),
      h("td", {}, Object.entries(q.answers).map(([item, v]) => `${item} ${v}`).join(", ")),
      h("td", { class: "num" }, q.raw_tlx === null ? "–" : q.raw_tlx.toFixed(1)))))));
}

async function refresh() {
  try {
    await loadParticipant();
    await loadTrials();
    await loadQuestionnaires();
  } catch (err) {
    document.getElementById("trials-error").textContent = `Could not refresh: ${err.message}`;
  }
}

document.getElementById("reissue-link").addEventListener("click", async () => {
  const code = participant ? participant.code : "this participant";
  if (!(await confirmAction(`Issue a new link for ${code}? Their old link stops working at once.`,
    { action: "Issue a new link" }))) return;
  const error = document.getElementById("link-error");
  error.textContent = "";
  try {
    const body = await adminApi("POST", `/api/admin/participants/${pid}/link`);
    replace(document.getElementById("new-link"), h("div", { class: "success", id: "reissued" },
      h("p", {}, h("strong", {}, "The new link is shown only now"), ` (only a hash of it is kept). Give it to ${body.code}: copy it, or let them scan the code.`),
      linkBox(body)));
    announce(`A new link for ${body.code}. It is shown once.`);
  } catch (err) {
    error.textContent = `Could not issue a new link: ${err.message}`;
  }
});

document.getElementById("withdraw-form").addEventListener("submit", async (e) => {
  e.preventDefault();
  if (!(await confirmAction(`Withdraw ${participant ? participant.code : "this participant"} from the study?`,
    { action: "Withdraw" }))) return;
  const error = document.getElementById("withdraw-error");
  try {
    await adminApi("POST", `/api/admin/participants/${pid}/withdraw`, { reason: document.getElementById("withdraw-reason").value || null });
    announce("The participant is withdrawn.");
    error.textContent = "";
    await refresh();
  } catch (err) {
    error.textContent = `Could not withdraw: ${err.message}`;
  }
});

startPage().then(async () => {
  const studies = await adminApi("GET", "/api/admin/studies");
  const study = await studyOf(studies);
  if (study) {
    labels = labelsOf(study);
    const back = document.getElementById("back-link");
    back.href = `/admin/studies/${study.id}`;
    back.textContent = `← ${study.name}`;
  }
  await refresh();
  setInterval(refresh, 2000);
});

async function studyOf(studies) {
  for (const s of studies) {
    const list = await adminApi("GET", `/api/admin/studies/${s.id}/participants`);
    if (list.some((p) => p.id === pid)) return s;
  }
  return null;
}
