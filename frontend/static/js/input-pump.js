// The input loop of a live page: reads the controls and sends them on the page's own steady
// timer (never requestAnimationFrame: a slow renderer must not starve the input), and tells
// the server what the page can use (a "page" message: the view shows the scene, which
// controller is in use, the view's render rate) when that changes and once a second.
//
// Which controller: "gamepad" while a pad is seen, else "keyboard" once a key was used on
// this page, else "none" (a browser reports a pad only after a button press on the page, so
// after a reload the pad is "none" until a press). A trial's clock waits for a page with the
// view and a controller, and pauses without them (the protocol's clock rules).

export const SEND_EVERY_MS = 1000 / 60;
const REPORT_EVERY_MS = 1000;
const CHECK_EVERY_MS = 100; // how often the report is looked at (the view's state is a layout read)

/** What the page can use now: {view, input, render_fps} as the "page" message carries it;
 * `reading` is the controls' latest reading (its pad says whether a gamepad is seen). */
export function pageReport(controls, reading, view) {
  const input = reading.pad.connected ? "gamepad" : controls.keyboard.used ? "keyboard" : "none";
  const fps = view ? view.fps : null;
  return { view: view ? view.shown : false, input,
           render_fps: fps === null ? null : Math.round(fps * 10) / 10 };
}

/**
 * Send `controls`' reading to `socket` every SEND_EVERY_MS (`filter(input)` may change it
 * first) and the page report of `view` (a LiveView, or null); `onReport(report)` hears each
 * new report. Returns a function that stops it.
 */
export function startInputPump(controls, socket, view, { filter = (input) => input, onReport = () => {} } = {}) {
  let last = null;
  let lastSentAt = -Infinity;
  let lastCheckAt = -Infinity;
  // until the first tick's reading (not a read here: a read takes the presses made since the last)
  let reading = { pad: { connected: Boolean(controls.gamepad.find()) } };
  const report = () => {
    lastCheckAt = performance.now();
    const now = pageReport(controls, reading, view);
    const key = `${now.view}|${now.input}`;
    const due = performance.now() - lastSentAt >= REPORT_EVERY_MS;
    if (socket && (key !== last || due) && socket.sendPage(now)) {
      last = key;
      lastSentAt = performance.now();
    }
    onReport(now);
  };
  const timer = setInterval(() => {
    reading = controls.read();
    const input = filter(reading);
    if (socket) socket.sendInput(input.axes, input.edges, input.enable);
    if (performance.now() - lastCheckAt >= CHECK_EVERY_MS) report();
  }, SEND_EVERY_MS);
  // a new connection has not heard this page yet
  const onOpen = () => { last = null; report(); };
  if (socket) socket.addEventListener("open", onOpen);
  report();
  return () => {
    clearInterval(timer);
    if (socket) socket.removeEventListener("open", onOpen);
  };
}
