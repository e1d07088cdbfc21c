// Pieces of a live session's screen, shared by the participant's trial screen and the
// experimenter's recording page: the subtasks done and the connection with its latency (the
// 3-D view is live-view.js, the input loop input-pump.js).

import { h } from "./dom.js";
import { META } from "./meta.js";

/** [id, text] of each subtask, in task order (the server's, /api/meta). */
export const SUBTASKS = META.subtasks.map(({ id, text }) => [id, text]);

const CONNECTION = {
  connecting: "Connecting…",
  open: "Connected",
  reconnecting: "Connection lost — the robot is stopped. Reconnecting…",
  closed: "Not connected",
};

/**
 * The subtasks as a list (ul#subtasks, one li[data-subtask] each): {element, update(subtasks)}
 * where `subtasks` is {grab, pour, dispose: time [s] or null}; update returns the
 * [id, text] pairs that are newly done (to announce them).
 */
export function subtaskList() {
  const marks = {};
  const element = h("ul", { class: "subtasks", id: "subtasks" }, SUBTASKS.map(([id, text]) => {
    const mark = h("span", { class: "mark", "aria-hidden": "true" }, "○");
    const words = h("span", { class: "visually-hidden" }, "not done yet: ");
    const li = h("li", { dataset: { subtask: id } }, mark, words, h("span", {}, text));
    marks[id] = { li, mark, words, done: false };
    return li;
  }));
  return {
    element,
    update(subtasks) {
      const newly = [];
      for (const [id, text] of SUBTASKS) {
        const finished = Boolean(subtasks) && subtasks[id] !== null && subtasks[id] !== undefined;
        const m = marks[id];
        m.li.classList.toggle("done", finished);
        m.mark.textContent = finished ? "✓" : "○";
        m.words.textContent = finished ? "done: " : "not done yet: ";
        if (finished && !m.done) newly.push([id, text]);
        m.done = finished;
      }
      return newly;
    },
  };
}

/** The connection and its round trip (p#connection): {element, update()}; `socket` may be null. */
export function connectionLine(socket) {
  const text = h("span", { class: "text" }, CONNECTION.connecting);
  const element = h("p", { class: "connection connecting", id: "connection", role: "status" },
    h("span", { class: "dot", "aria-hidden": "true" }), text);
  return {
    element,
    update() {
      const st = socket ? socket.state : "closed";
      element.className = `connection ${st}`;
      let words = CONNECTION[st] || st;
      if (st === "open" && socket.rttMs !== null) words = `${words} · ${Math.round(socket.rttMs)} ms`;
      if (text.textContent !== words) text.textContent = words;
    },
  };
}
