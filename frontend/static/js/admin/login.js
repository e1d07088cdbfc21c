// The experimenter's login: on success, back to the page asked for (?next=) or the studies.

import { api, ApiError } from "../api.js";

const form = document.getElementById("login-form");
const error = document.getElementById("login-error");

function nextPage() {
  const next = new URLSearchParams(location.search).get("next") || "";
  return next.startsWith("/admin/") && !next.startsWith("//") ? next : "/admin/studies";
}

form.addEventListener("submit", async (e) => {
  e.preventDefault();
  const username = document.getElementById("username").value.trim();
  const password = document.getElementById("password").value;
  if (!username || !password) {
    error.textContent = "Enter the user name and the password.";
    document.getElementById(username ? "password" : "username").focus();
    return;
  }
  const button = form.querySelector("button");
  button.disabled = true;
  try {
    await api("POST", "/api/admin/login", { username, password });
    location.assign(nextPage());
  } catch (err) {
    button.disabled = false;
    error.textContent = err instanceof ApiError && err.status === 401 ? "Wrong user name or password."
      : err instanceof ApiError && err.status === 429 ? `Too many failed logins: ${err.message}.`
      : `Could not log in: ${err.message}`;
    document.getElementById("password").select();
  }
});
