// The gamepad, read through the Gamepad API on the page's own 60 Hz timer (input-pump.js).
//
// Axes follow what people expect and what the server takes ([x, y] in [-1, 1]):
//   x = left stick right (+1) / left (-1)            = Gamepad axes[0]
//   y = left stick UP (+1) / down (-1)               = -Gamepad axes[1]  (the API reports down as +)
// A radial deadzone of DEADZONE removes the drift of a centred stick; outside it the
// magnitude is rescaled so that it still goes from 0 to 1 (no jump at the edge).
//
// Buttons ("standard" mapping, https://w3c.github.io/gamepad/#remapping):
//   gripper (open/close) = A / Cross (0) or the right shoulder button (5)
//   mode (next mode)     = B / Circle (1) or the left shoulder button (4)
//   reset (robot to start) = Y / Triangle (3)
//   enable (a real robot moves only while it is held) = either trigger (6, 7)
// A browser reports a pad only after a button press on the page (a privacy rule).

export const DEADZONE = 0.15;
/** The enabling button of a real robot: held, the arm may move; let go, it stops. */
export const ENABLE = { indices: [6, 7], names: "a trigger (LT or RT)" };
export const BUTTONS = {
  gripper: { indices: [0, 5], names: "A (or right shoulder)" },
  mode: { indices: [1, 4], names: "B (or left shoulder)" },
  reset: { indices: [3], names: "Y" },
};

/** (x, y) after a radial deadzone `dz`, rescaled to reach 1 at full deflection; |(x, y)| <= 1. */
export function applyDeadzone(x, y, dz = DEADZONE) {
  const x0 = Number.isFinite(x) ? x : 0;
  const y0 = Number.isFinite(y) ? y : 0;
  const m = Math.hypot(x0, y0);
  if (m <= dz) return [0, 0];
  const scaled = Math.min(1, (m - dz) / (1 - dz));
  return [(x0 / m) * scaled, (y0 / m) * scaled];
}

function pressed(button) {
  if (button === undefined || button === null) return false;
  return typeof button === "object" ? Boolean(button.pressed) || button.value > 0.5 : button > 0.5;
}

export class GamepadInput {
  constructor(nav = navigator) {
    this.nav = nav;
    this.was = { gripper: false, mode: false, reset: false };
    this.pad = null;
  }

  /** The first connected pad, or null. */
  find() {
    if (typeof this.nav.getGamepads !== "function") return null;
    let pads;
    try {
      pads = this.nav.getGamepads() || [];
    } catch (err) {
      return null; // not allowed here (an insecure context, a permissions policy)
    }
    for (const pad of pads) if (pad && pad.connected !== false) return pad;
    return null;
  }

  /**
   * One reading: {connected, id, raw [x, y] as the API reports them, axes [x, y] (server
   * convention, after the deadzone), pressed {gripper, mode, reset}, edges {...} (new presses
   * since the last read)}.
   */
  read() {
    const pad = this.find();
    this.pad = pad;
    const out = { connected: Boolean(pad), id: pad ? pad.id : null, raw: [0, 0], axes: [0, 0],
                  pressed: { gripper: false, mode: false, reset: false },
                  edges: { gripper: 0, mode: 0, reset: 0 }, enable: false };
    if (!pad) {
      this.was = { gripper: false, mode: false, reset: false };
      return out;
    }
    const ax = Number(pad.axes[0]) || 0;
    const ay = Number(pad.axes[1]) || 0;
    out.raw = [ax, ay];
    out.axes = applyDeadzone(ax, -ay);
    for (const [name, spec] of Object.entries(BUTTONS)) {
      const now = spec.indices.some((i) => pressed(pad.buttons[i]));
      out.pressed[name] = now;
      if (now && !this.was[name]) out.edges[name] = 1;
      this.was[name] = now;
    }
    out.enable = ENABLE.indices.some((i) => pressed(pad.buttons[i]));
    return out;
  }
}
