// Screens with words only: the end of the study, having left it, or a link that is not valid.

import { h } from "../dom.js";

const TEXT = {
  complete: ["Thank you!", "The study is complete. Thank you very much for taking part."],
  withdrawn: ["You have left the study", "Thank you for your time."],
  invalid: ["This link does not work",
            "This study link is not valid. Please check that you used the whole link, or ask the experimenter for a new one."],
};

export function show(root, _app, options) {
  const [title, fallback] = TEXT[options.kind] || TEXT.invalid;
  root.append(h("h1", {}, title), h("p", { class: "lead" }, options.text || fallback));
  if (options.kind !== "invalid") root.append(h("p", {}, "You can close this page now."));
  return {};
}
