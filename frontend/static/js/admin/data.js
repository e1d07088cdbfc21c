// Data: links to the exports and reports where this installation has them.

import { h, replace } from "../dom.js";
import { adminApi, startPage } from "./common.js";

startPage().then(async () => {
  const tools = await adminApi("GET", "/api/admin/dashboard/data");
  const box = document.getElementById("data-tools");
  const items = [];
  items.push(h("p", {}, tools.export
    ? "The CSV export (questionnaire.csv, trials.csv, participants.csv, events.csv, samples.csv, with a codebook) is installed: run it with teleop-study export."
    : "The CSV export (questionnaire.csv, trials.csv, participants.csv, events.csv, samples.csv, with a codebook) is being built; it will be linked here."));
  items.push(h("p", {}, tools.report
    ? "The analysis report is installed: run it with teleop-study analyze."
    : "The statistics and plots (Dunn post-hoc tests, violin plots, success rates) are being built; they will be linked here."));
  items.push(h("p", {}, "On the command line: ", h("kbd", {}, "teleop-study export --help"), " and ", h("kbd", {}, "teleop-study analyze --help"), "."));
  replace(box, h("h2", {}, "Exports and analysis"), items);
});
