// The participant's input, from the gamepad and the keyboard together, plus the
// on-screen buttons (Reset, Gripper, Mode): one reading per tick of the input pump (60 Hz).

import { GamepadInput } from "./gamepad.js";
import { KeyboardInput } from "./keyboard.js";
import { BUTTON_NAMES } from "./meta.js";

const noPresses = () => Object.fromEntries(BUTTON_NAMES.map((name) => [name, 0]));

export class Controls {
  constructor() {
    this.gamepad = new GamepadInput();
    this.keyboard = new KeyboardInput();
    this.extra = noPresses();
  }

  /** Take keys (and count on-screen presses) or not. */
  set enabled(on) {
    this.keyboard.enabled = on;
    if (!on) this.keyboard.clear();
  }

  get enabled() {
    return this.keyboard.enabled;
  }

  /** An on-screen button was pressed (counts like a gamepad button). */
  press(name) {
    this.extra[name] += 1;
  }

  /**
   * {axes [x, y], source "gamepad" | "keyboard" | null, pad {connected, id, raw, pressed},
   *  edges {gripper, mode, reset}, enable}. The stick of the pad wins when it is off centre;
   * enable: the enabling button (a trigger, or Shift) is held (a real robot moves only then).
   */
  read() {
    const pad = this.gamepad.read();
    const keys = this.keyboard.read();
    let axes = [0, 0];
    let source = null;
    if (pad.axes[0] !== 0 || pad.axes[1] !== 0) {
      axes = pad.axes;
      source = "gamepad";
    } else if (keys.active) {
      axes = keys.axes;
      source = "keyboard";
    }
    const edges = {};
    for (const name of BUTTON_NAMES) {
      edges[name] = pad.edges[name] + keys.edges[name] + this.extra[name];
    }
    this.extra = noPresses();
    return { axes, source, pad, keys, edges, enable: Boolean(pad.enable || keys.enable) };
  }
}
