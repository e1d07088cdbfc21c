// Data: per study, the CSV export (a zip) and the analysis report.

import { h, replace } from "../dom.js";
import { adminApi, startPage } from "./common.js";

startPage().then(async () => {
  const studies = await adminApi("GET", "/api/admin/studies");
  const box = document.getElementById("data-tools");
  const rows = studies.map((s) => h("li", {},
    h("strong", {}, s.name), ` (${s.participants} participants): `,
    h("a", { href: `/api/admin/data/studies/${s.id}/export.zip`, download: "" }, "download the CSV export (zip)"),
    " · ",
    h("a", { href: `/api/admin/data/studies/${s.id}/report`, target: "_blank", rel: "noopener" },
      "open the analysis report"),
  ));
  replace(box, h("h2", {}, "Exports and analysis"),
    h("p", {}, "The export holds participants.csv, trials.csv, questionnaire.csv, events.csv and samples.csv "
      + "with a codebook (pseudonymous codes only). The report holds the paper's Kruskal-Wallis and Dunn tests, "
      + "the within-subject Friedman tests, success rates and the plots; it needs completed trials and questionnaires."),
    h("ul", {}, rows),
    h("p", {}, "On the command line: ", h("kbd", {}, "teleop-study export --help"), " and ",
      h("kbd", {}, "teleop-study analyze --help"), "."));
});
