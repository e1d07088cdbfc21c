// The server's JSON API: one fetch wrapper with errors a person can read.

export class ApiError extends Error {
  constructor(status, body) {
    const detail = body && typeof body.detail === "string" ? body.detail
      : body && Array.isArray(body.detail) ? body.detail.map((d) => d.msg).join("; ")
      : `the server answered ${status}`;
    super(detail);
    this.status = status;
    this.body = body;
    this.problems = (body && body.problems) || [];
  }
}

/** A network failure (no answer at all): the server is down or restarting. */
export class OfflineError extends Error {}

/** `api("POST", "/api/...", body)` -> the JSON answer (null for 204). */
export async function api(method, path, body = undefined) {
  const init = { method, headers: { Accept: "application/json" }, credentials: "same-origin", cache: "no-store" };
  if (body !== undefined) {
    init.headers["Content-Type"] = "application/json";
    init.body = JSON.stringify(body);
  }
  let response;
  try {
    response = await fetch(path, init);
  } catch (err) {
    throw new OfflineError(`cannot reach the server (${err.message})`);
  }
  if (response.status === 204) return null;
  const type = response.headers.get("content-type") || "";
  const data = type.includes("json") ? await response.json().catch(() => null) : await response.text();
  if (!response.ok) throw new ApiError(response.status, typeof data === "object" ? data : { detail: data });
  return data;
}

/** The participant's API, for the token of their link. */
export function participantApi(token) {
  const base = `/api/p/${encodeURIComponent(token)}`;
  return {
    state: () => api("GET", `${base}/state`),
    consent: () => api("POST", `${base}/consent`),
    startTrial: (stepId) => api("POST", `${base}/trials/${encodeURIComponent(stepId)}/start`),
    instrument: (id) => api("GET", `${base}/instruments/${encodeURIComponent(id)}`),
    submit: (stepId, answers) => api("POST", `${base}/questionnaires/${encodeURIComponent(stepId)}`, { answers }),
    finish: () => api("POST", `${base}/finish`),
    withdraw: () => api("POST", `${base}/withdraw`),
  };
}
