// Data: per study, the CSV export (a zip) and the analysis report.

import { h, replace } from "../dom.js";
import { adminApi, startPage } from "./common.js";

const exportHref = (study, withWithdrawn) =>
  `/api/admin/data/studies/${study.id}/export.zip${withWithdrawn ? "?include_withdrawn=true" : ""}`;

startPage().then(async () => {
  const studies = await adminApi("GET", "/api/admin/studies");
  const box = document.getElementById("data-tools");
  const exportLinks = studies.map((s) =>
    h("a", { href: exportHref(s, false), download: "", dataset: { study: s.id } },
      "download the CSV export (zip)"));
  const rows = studies.map((s, i) => h("li", {},
    h("strong", {}, s.name), ` (${s.participants} participants): `,
    exportLinks[i],
    " · ",
    h("a", { href: `/api/admin/data/studies/${s.id}/report`, target: "_blank", rel: "noopener" },
      "open the analysis report"),
  ));
  // one choice for every study's export link: the link itself carries it, so a plain
  // download (or "save link as") gets the same files
  const withdrawn = h("input", { type: "checkbox", id: "include-withdrawn",
    "aria-describedby": "include-withdrawn-help",
    onchange: () => exportLinks.forEach((a, i) => { a.href = exportHref(studies[i], withdrawn.checked); }) });
  replace(box, h("h2", {}, "Exports and analysis"),
    h("p", {}, "The export holds participants.csv, trials.csv, questionnaire.csv, events.csv and samples.csv "
      + "with a codebook (pseudonymous codes only). The report holds the paper's Kruskal-Wallis and Dunn tests, "
      + "the within-subject Friedman tests, success rates and the plots; it needs completed trials and questionnaires."),
    h("label", { class: "check", for: "include-withdrawn" }, withdrawn,
      "Include the data of participants who withdrew"),
    h("p", { id: "include-withdrawn-help", class: "muted" },
      "Without it, a participant who withdrew keeps only their row in participants.csv (with the reason). "
      + "With it, their trials, answers, events and samples are exported too, each row marked withdrawn = 1."),
    h("ul", {}, rows),
    h("p", {}, "On the command line: ", h("kbd", {}, "teleop-study export --help"), " and ",
      h("kbd", {}, "teleop-study analyze --help"), "."));
});
