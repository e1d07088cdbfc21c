// A participant's personal link as the experimenter is shown it, once (at enrolment, or when a
// new one is issued): the link to copy and a QR code to scan (made by the server, as SVG).

import { h, replace } from "../dom.js";
import { copyText } from "./common.js";

/** The link box of `body` ({code, link}): an element, its QR code filled in when it comes. */
export function linkBox(body) {
  const input = h("input", { type: "text", readonly: true, value: body.link, id: "participant-link", "aria-label": `Link of ${body.code}` });
  const copied = h("span", { role: "status" });
  const copy = h("button", { type: "button", class: "secondary" }, "Copy the link");
  copy.addEventListener("click", async () => {
    copied.textContent = (await copyText(body.link, input)) ? "Copied." : "Select the link and copy it with Ctrl+C.";
  });
  const qr = h("div", { class: "qr" }, "Making the QR code…");
  loadQr(qr, body);
  return h("div", {}, h("div", { class: "link-box" }, input, copy, copied), qr);
}

async function loadQr(box, body) {
  try {
    const response = await fetch("/api/admin/qr", { method: "POST", credentials: "same-origin",
      headers: { "Content-Type": "application/json" }, body: JSON.stringify({ text: body.link }) });
    if (!response.ok) throw new Error(`the server answered ${response.status}`);
    const url = URL.createObjectURL(await response.blob());
    replace(box, h("img", { src: url, alt: `QR code of the link of ${body.code}`, id: "participant-qr" }));
  } catch (err) {
    replace(box, `No QR code: ${err.message}`);
  }
}
