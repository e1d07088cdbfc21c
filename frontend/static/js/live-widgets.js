// Pieces of a live session's screen, shared by the participant's trial screen and the
// experimenter's recording page: the 3-D view in a frame, the subtasks done, the connection
// with its latency, and the loop that sends the input every animation frame.

import { h } from "./dom.js";

export const SUBTASKS = [
  ["grab", "Grab the cup"],
  ["pour", "Pour into the red container"],
  ["dispose", "Throw the cup into the green bin"],
];

const CONNECTION = {
  connecting: "Connecting…",
  open: "Connected",
  reconnecting: "Connection lost — the robot is stopped. Reconnecting…",
  closed: "Not connected",
};

/**
 * The live 3-D view (a viser page) in a frame: {element, show(path)}. Keys typed while the
 * frame has the focus still reach `controls` (same origin).
 */
export function liveView(controls, title = "Live 3-D view of the robot and the table") {
  const element = h("div", { class: "view-frame" }, h("div", { class: "view-placeholder" }, "Loading the 3-D view…"));
  let frame = null;
  return {
    element,
    get frame() { return frame; },
    show(path) {
      if (!path || frame) return;
      frame = h("iframe", { src: path, title, allow: "gamepad" });
      frame.addEventListener("load", () => {
        try { controls.keyboard.attach(frame.contentWindow); } catch (err) { /* not reachable */ }
      });
      element.replaceChildren(frame);
    },
  };
}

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

/**
 * Send `controls`' reading to `socket` every animation frame (`filter(input)` may change it
 * first); returns a function that stops it.
 */
export function sendEveryFrame(controls, socket, filter = (input) => input) {
  let raf = requestAnimationFrame(function tick() {
    const input = filter(controls.read());
    if (socket) socket.sendInput(input.axes, input.edges);
    raf = requestAnimationFrame(tick);
  });
  return () => cancelAnimationFrame(raf);
}
