// The keyboard as a stick and buttons, where there is no gamepad.
//   stick: arrow keys or W A S D (up = +y, right = +x; a diagonal is scaled to length 1)
//   gripper: Space or G     mode: M     reset: R
//   enable (held: a real robot may move): Shift
// Keys are only taken while `enabled` (the trial screen and the controller check); then the
// page does not scroll with them. A key held when the window loses focus is let go. `used`
// says a control key was pressed on this page (the keyboard is then a working controller).

const STICK = {
  ArrowUp: [0, 1], KeyW: [0, 1], ArrowDown: [0, -1], KeyS: [0, -1],
  ArrowLeft: [-1, 0], KeyA: [-1, 0], ArrowRight: [1, 0], KeyD: [1, 0],
};
const BUTTON_KEYS = { Space: "gripper", KeyG: "gripper", KeyM: "mode", KeyR: "reset" };
const ENABLE_KEYS = new Set(["ShiftLeft", "ShiftRight"]);
export const KEY_NAMES = {
  stick: "arrow keys or W A S D", gripper: "Space or G", mode: "M", reset: "R", enable: "Shift",
};

function typing(target) {
  if (!target || !target.tagName) return false;
  const tag = target.tagName.toLowerCase();
  if (tag === "textarea" || tag === "select" || target.isContentEditable) return true;
  return tag === "input" && !["checkbox", "radio", "button", "submit", "range"].includes(target.type);
}

export class KeyboardInput {
  constructor() {
    this.enabled = false;
    this.used = false;
    this.held = new Set();
    this.edges = { gripper: 0, mode: 0, reset: 0 };
    this.windows = new Set();
    this.onDown = (e) => this.keydown(e);
    this.onUp = (e) => this.keyup(e);
    this.onBlur = () => this.held.clear();
    this.attach(window);
  }

  /** Listen on `win` too (the 3-D view's frame, so keys work when it has the focus). */
  attach(win) {
    if (!win || this.windows.has(win)) return;
    try {
      win.addEventListener("keydown", this.onDown);
      win.addEventListener("keyup", this.onUp);
      win.addEventListener("blur", this.onBlur);
      this.windows.add(win);
    } catch (err) {
      // another origin's frame: keys reach it, not us (it cannot happen for the view)
    }
  }

  keydown(e) {
    if (!this.enabled || typing(e.target) || e.ctrlKey || e.metaKey || e.altKey) return;
    const code = e.code;
    if (code in STICK) {
      this.held.add(code);
      this.used = true;
      e.preventDefault();
    } else if (ENABLE_KEYS.has(code)) {
      this.held.add(code);
      this.used = true;
    } else if (code in BUTTON_KEYS) {
      if (!e.repeat) this.edges[BUTTON_KEYS[code]] += 1;
      this.held.add(code);
      this.used = true;
      e.preventDefault();
    }
  }

  keyup(e) {
    this.held.delete(e.code);
    if (this.enabled && (e.code in STICK || e.code in BUTTON_KEYS) && !typing(e.target)) e.preventDefault();
  }

  /** {axes [x, y], pressed {...}, edges {...}, active, enable}; edges are new presses since the
   * last read; enable: the enabling key is held. */
  read() {
    let x = 0;
    let y = 0;
    if (this.enabled) {
      for (const code of this.held) {
        if (!(code in STICK)) continue;
        x += STICK[code][0];
        y += STICK[code][1];
      }
    }
    x = Math.max(-1, Math.min(1, x));
    y = Math.max(-1, Math.min(1, y));
    const m = Math.hypot(x, y);
    if (m > 1) { x /= m; y /= m; }
    const edges = this.edges;
    this.edges = { gripper: 0, mode: 0, reset: 0 };
    const pressed = { gripper: false, mode: false, reset: false };
    for (const code of this.held) if (code in BUTTON_KEYS) pressed[BUTTON_KEYS[code]] = true;
    const enable = this.enabled && [...this.held].some((code) => ENABLE_KEYS.has(code));
    return { axes: [x, y], pressed, edges, active: m > 0, enable };
  }

  clear() {
    this.held.clear();
    this.edges = { gripper: 0, mode: 0, reset: 0 };
  }
}
