// The words and limits the pages share with the server (GET /api/meta, app/api/routes/meta.py),
// read once when a page loads instead of copied here: the subtasks ({id, text} in task
// order), the WebSocket's message kinds and buttons, the longest demonstration recording.
// A module that imports META waits for it; while the server cannot be reached it asks again,
// 0.25 s doubling up to 4 s (the page itself came from the server a moment ago).

import { api } from "./api.js";

async function load() {
  for (let waitMs = 250; ; waitMs = Math.min(2 * waitMs, 4000)) {
    try {
      return await api("GET", "/api/meta");
    } catch (err) {
      console.warn(`teleop-study: cannot read /api/meta yet (${err.message}); trying again`);
      await new Promise((resolve) => setTimeout(resolve, waitMs));
    }
  }
}

/** {subtasks: [{id, text}], messages: {client, server, buttons, input_kinds, max_frame_bytes}, max_recording_s} */
export const META = Object.freeze(await load());

/** The subtask ids in task order (grab, pour, dispose). */
export const SUBTASK_IDS = Object.freeze(META.subtasks.map((s) => s.id));

/** The buttons an input message counts presses of: ["gripper", "reset", "mode"]. */
export const BUTTON_NAMES = Object.freeze([...META.messages.buttons]);
