// The replay's timeline: the stick's two axes over the trial and a mark at each subtask's
// time, drawn as SVG in a box of TIMELINE_W x TIMELINE_H user units (the time axis maps
// 0..duration to 0..TIMELINE_W; the stick's -1..1 to the box's height, up positive), and
// a cursor at the time shown. Pure drawing: the caller wires the events.

import { SUBTASK_IDS } from "../meta.js";

const SVG = "http://www.w3.org/2000/svg";
export const TIMELINE_W = 1000;
export const TIMELINE_H = 120;
const PAD = 8; // user units kept above and below the traces
const MAX_POINTS = 2000; // a longer trace is thinned to this many points (a 180 s trial has 10,800 samples)
export const SUBTASKS = SUBTASK_IDS; // the server's, in task order (/api/meta)

function svg(tag, attrs = {}, ...children) {
  const el = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs)) if (v !== null && v !== undefined) el.setAttribute(k, String(v));
  for (const c of children) el.append(c);
  return el;
}

/** x in user units of trial time `t` [s]. */
export function timeX(t, duration) {
  return duration > 0 ? (TIMELINE_W * Math.min(Math.max(t, 0), duration)) / duration : 0;
}

function stickY(v) {
  return TIMELINE_H / 2 - (v * (TIMELINE_H / 2 - PAD));
}

function trace(t, values, duration, cls) {
  const every = Math.max(1, Math.ceil(t.length / MAX_POINTS));
  const points = [];
  for (let i = 0; i < t.length; i += every) points.push(`${timeX(t[i], duration).toFixed(1)},${stickY(values[i]).toFixed(1)}`);
  return svg("polyline", { class: cls, points: points.join(" "), fill: "none", "vector-effect": "non-scaling-stroke" });
}

/**
 * The timeline of a replay: `timeline` {t, stick_x, stick_y} (the route's arrays), `subtasks`
 * {grab, pour, dispose: s | null}, `duration` [s]. Returns {element, setTime(t)}.
 */
export function drawTimeline(timeline, subtasks, duration, label) {
  const marks = SUBTASKS.filter((k) => subtasks[k] !== null && subtasks[k] !== undefined).map((k) => {
    const x = timeX(subtasks[k], duration);
    return svg("line", { class: `mark mark-${k}`, x1: x, x2: x, y1: 0, y2: TIMELINE_H, "data-subtask": k,
                         "data-t": subtasks[k], "vector-effect": "non-scaling-stroke" },
      svg("title", {}, document.createTextNode(`${k} at ${Number(subtasks[k]).toFixed(2)} s`)));
  });
  const cursor = svg("line", { id: "replay-cursor", class: "cursor", x1: 0, x2: 0, y1: 0, y2: TIMELINE_H,
                               "vector-effect": "non-scaling-stroke" });
  const element = svg("svg", { id: "replay-timeline", class: "timeline", viewBox: `0 0 ${TIMELINE_W} ${TIMELINE_H}`,
                               preserveAspectRatio: "none", role: "img", "aria-label": label },
    svg("line", { class: "axis", x1: 0, x2: TIMELINE_W, y1: TIMELINE_H / 2, y2: TIMELINE_H / 2, "vector-effect": "non-scaling-stroke" }),
    trace(timeline.t, timeline.stick_x, duration, "stick-x"),
    trace(timeline.t, timeline.stick_y, duration, "stick-y"),
    ...marks, cursor);
  return {
    element,
    setTime(t) {
      const x = timeX(t, duration);
      cursor.setAttribute("x1", x);
      cursor.setAttribute("x2", x);
    },
  };
}
