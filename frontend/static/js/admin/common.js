// What every dashboard page shares: the API with a redirect to the login on 401, the
// logged-in user in the header, logging out, a banner while the server or its database is
// away (polling /api/health), and small formatting helpers.

import { api, ApiError } from "../api.js";
import { SUBTASK_IDS } from "../meta.js";

export function toLogin() {
  const next = location.pathname + location.search;
  location.assign(`/admin/login?next=${encodeURIComponent(next)}`);
}

/** The admin API; a 401 (not logged in, or the login expired) goes to the login page. */
export async function adminApi(method, path, body = undefined) {
  try {
    return await api(method, path, body);
  } catch (err) {
    if (err instanceof ApiError && err.status === 401) toLogin();
    throw err;
  }
}

const HEALTH_EVERY_MS = 2000;

/** What the experimenter should know of the server's health now, or null when all is well. */
export function healthProblem(health) {
  if (health === null) {
    return "The study server does not answer. Live sessions on it may have stopped; this page keeps trying.";
  }
  const pending = health.samples_pending ? ` ${health.samples_pending} samples are waiting to be written.` : "";
  const since = health.failing_since ? ` (since ${new Date(health.failing_since).toLocaleTimeString()})` : "";
  if (!health.database_reachable) {
    return `The database cannot be reached${since}. Running trials go on: their samples are kept in memory ` +
      `and written when it is back; nothing else can be saved meanwhile.${pending}`;
  }
  if (health.sample_writer !== "ok") {
    return `The sample writer is ${health.sample_writer}${since}: the database does not take samples yet.${pending}`;
  }
  return null;
}

/** A banner above the page while /api/health reports a problem (polled every 2 s). */
export function watchHealth() {
  let banner = null;
  const show = (text) => {
    if (text && !banner) {
      banner = document.createElement("p");
      banner.id = "health";
      banner.className = "error";
      banner.setAttribute("role", "alert");
      const main = document.getElementById("main");  // below the header, above the page
      document.body.insertBefore(banner, main && main.parentNode === document.body ? main : document.body.firstChild);
    }
    if (text) banner.textContent = text;
    else if (banner) { banner.remove(); banner = null; }
  };
  const poll = async () => {
    let health = null;
    try {
      const r = await fetch("/api/health", { cache: "no-store" });
      if (r.ok) health = await r.json();
    } catch (err) { /* the server is away: health stays null */ }
    show(healthProblem(health));
  };
  poll();
  return setInterval(poll, HEALTH_EVERY_MS);
}

/** Check the login, show who is logged in, wire "Log out", watch the server's health. */
export async function startPage() {
  watchHealth();
  const me = await adminApi("GET", "/api/admin/me");
  const who = document.getElementById("who");
  if (who) who.textContent = me.username;
  const logout = document.getElementById("logout");
  if (logout) {
    logout.addEventListener("click", async () => {
      try { await api("POST", "/api/admin/logout"); } catch (err) { /* gone already */ }
      location.assign("/admin/login");
    });
  }
  return me;
}

/** Seconds as "1:05" or "-". */
export function seconds(value) {
  if (value === null || value === undefined) return "–";
  const s = Math.max(0, Math.round(value));
  return `${Math.floor(s / 60)}:${String(s % 60).padStart(2, "0")}`;
}

/** A date-time of the API in the browser's local time. */
export function when(iso) {
  if (!iso) return "–";
  const d = new Date(iso);
  return Number.isNaN(d.getTime()) ? iso : d.toLocaleString();
}

/** "grab ✓ pour – dispose –" from {grab: t|null, ...}. */
export function subtasksText(subtasks) {
  if (!subtasks) return "–";
  return SUBTASK_IDS.map((k) => {
    const t = subtasks[k];
    return t === null || t === undefined ? `${k} –` : `${k} ✓ ${Number(t).toFixed(1)} s`;
  }).join(", ");
}

/** Labels of the study's conditions: {id: label}. */
export function labelsOf(study) {
  const out = {};
  for (const c of (study && study.conditions) || []) out[c.id] = c.label;
  return out;
}

/** Copy text to the clipboard (falls back to selecting it in `input`). */
export async function copyText(text, input) {
  try {
    await navigator.clipboard.writeText(text);
    return true;
  } catch (err) {
    if (input) {
      input.focus();
      input.select();
      try { return document.execCommand("copy"); } catch (e) { return false; }
    }
    return false;
  }
}

/** Why a running trial's clock is held, in words: the clock states of the session's status. */
const CLOCK_TEXT = { waiting: "waiting for the participant's view and controller",
                     page_away: "paused: the participant's view or controller is gone" };

/** A running trial in words ("trial running", "trial paused", or why its clock is held), from a
 *  session's live status (`paused`, `clock`): every page of the dashboard says the same. */
export function runningTrialText(live) {
  if (live.paused) return "trial paused";
  return CLOCK_TEXT[live.clock] || "trial running";
}

/** The text with its first letter upper-case. */
export function sentence(text) {
  return text ? text[0].toUpperCase() + text.slice(1) : text;
}
