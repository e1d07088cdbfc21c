// What every dashboard page shares: the API with a redirect to the login on 401, the
// logged-in user in the header, logging out, and small formatting helpers.

import { api, ApiError } from "../api.js";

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

/** Check the login, show who is logged in, wire "Log out". */
export async function startPage() {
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
  return ["grab", "pour", "dispose"].map((k) => {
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
