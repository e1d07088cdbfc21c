"""One self-contained HTML report of a study analysis (opens offline: figures are embedded
as base64 PNG, the style is inline, nothing is fetched).

:func:`build_report` returns the HTML text of an analysis and its figures;
:func:`render_report` analyses tables and builds it in one call (what the
dashboard shows); :func:`write_report` writes ``report.html`` and the figures
as PNG files.
"""

from __future__ import annotations

import base64
import hashlib
from collections.abc import Mapping
from html import escape
from pathlib import Path

from matplotlib.figure import Figure

from analysis.config import DUNN_ALSO_REPORTED, StatsConfig
from analysis.errors import OutputError
from analysis.figures_study import figure_png, save_figures, study_figures
from analysis.labels import condition_label
from analysis.stats import TestResult
from analysis.study import WHY_FRIEDMAN, WHY_ORDER, StudyAnalysis, analyse
from analysis.tables import StudyTables
from study_protocol import OUTCOMES, SUBTASKS

_STYLE = """
body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:.6em 0 1.4em;font-size:.9em}
th,td{border:1px solid #ccc;padding:.25em .5em;text-align:right}
th:first-child,td:first-child{text-align:left}
th{background:#f3f3f3}
.sig{font-weight:bold;color:#a00}
.note{color:#555;font-size:.9em}
.warn{color:#7a4500}
img{max-width:100%;border:1px solid #eee;margin:.4em 0}
"""
#: the Content-Security-Policy the report works under (for a server that serves it): its one
#: inline style by hash and its embedded figures, nothing else (no script, no fetch, no form)
CONTENT_SECURITY_POLICY = (
    "default-src 'none'; "
    f"style-src 'sha256-{base64.b64encode(hashlib.sha256(_STYLE.encode()).digest()).decode()}'; "
    "img-src data:; base-uri 'none'; form-action 'none'; frame-ancestors 'none'")
_CAPTIONS = {
    "tlx_violin": "Raw NASA-TLX per mapping (as the paper's Fig. 6).",
    "likert": "Likert ratings per item, significant pairs marked (as the paper's Fig. 7).",
    "success": "Share of test trials per outcome and per subtask, error bars the Bernoulli "
               "standard deviation (as the paper's Fig. 8).",
    "trajectories": "End-effector paths of the test trials, seen from above.",
}


def _f(value: float | None, digits: int = 4) -> str:
    return "–" if value is None else f"{value:.{digits}g}"


def _p(test: TestResult | None) -> str:
    if test is None or test.p_value is None:
        return "–" if test is None or test.note is None else f'<span class="note">{escape(test.note)}</span>'
    text = f"{test.p_value:.3g}"
    return f'<span class="sig">{text}</span>' if test.significant else text


def _pairs(test: TestResult | None) -> str:
    if test is None:
        return "–"
    return "<br>".join(f"{escape(a)}–{escape(b)}" for a, b in test.significant_pairs) or "none"


def _table(header: list[str], rows: list[list[str]]) -> str:
    head = "".join(f"<th>{h}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def _measures_section(a: StudyAnalysis) -> str:
    header = ["measure", *(f"{escape(c)} median" for c in a.conditions),
              "Kruskal-Wallis H", "p", f"Dunn pairs p &lt; {a.config.alpha:g}", "Friedman χ²", "p",
              "Kendall's W", f"paired pairs p &lt; {a.config.alpha:g}"]
    rows = []
    for measure, per_condition in a.measures.items():
        kw, fr = a.test("paper", measure), a.test("within", measure)
        w = fr.effect_size["value"] if fr is not None and fr.effect_size else None
        rows.append([escape(measure), *(_f(per_condition[c]["median"]) for c in a.conditions),
                     _f(kw.statistic if kw else None), _p(kw), _pairs(kw),
                     _f(fr.statistic if fr else None), _p(fr), _f(w), _pairs(fr)])
    return (f"<p>Dunn's pairs corrected with <b>{escape(a.config.correction)}</b>; paired "
            f"post-hoc test <b>{escape(a.config.paired_posthoc)}</b> corrected with "
            f"<b>{escape(a.config.paired_correction)}</b>. nasa_tlx is the raw TLX (mean of six "
            "items, lower is better); Likert 1-7, higher is better; subtasks is the mean number "
            "of subtasks per test trial (0-3). Each measure is tested on its own (no correction "
            "across measures, as in the paper).</p>" + _table(header, rows) + _dunn_corrections(a))


def _dunn_corrections(a: StudyAnalysis) -> str:
    """Dunn's significant pairs (with their p-values) under each reported correction."""
    def cell(test: TestResult | None, correction: str) -> str:
        if test is None or not test.pairs:
            return "–"
        found = [f"{escape(p.a)}–{escape(p.b)} ({_f(p.p_by_correction.get(correction), 3)})"
                 for p in test.pairs if (p.a, p.b) in test.significant_pairs_under(correction)]
        return "<br>".join(found) or "none"

    names = {"none": "uncorrected"}
    header = ["measure", *(f"Dunn pairs p &lt; {a.config.alpha:g}, {names.get(c, c)}" for c in DUNN_ALSO_REPORTED)]
    rows = [[escape(m), *(cell(a.test("paper", m), c) for c in DUNN_ALSO_REPORTED)] for m in a.measures]
    return ("<p>Dunn's pairs under each correction (p-values in brackets): the paper names no "
            "correction, so the uncorrected pairs are its reading; Bonferroni and Holm show which "
            "pairs survive a correction for the pairs.</p>" + _table(header, rows))


def _success_section(a: StudyAnalysis) -> str:
    header = ["mapping", "test trials", *(escape(o) for o in OUTCOMES), *SUBTASKS,
              "time to grab [s]", "time to dispose [s]", "resets per trial"]
    rows = []
    for c in a.conditions:
        b = a.success[c]["test"]

        def cell(r: dict) -> str:
            return "–" if r["rate"] is None else f"{r['rate']:.2f} ± {r['std']:.2f}"
        rows.append([escape(condition_label(c)), str(b["trials"]),
                     *(cell(b["categories"][o]) for o in OUTCOMES),
                     *(cell(b["subtasks"][s]) for s in SUBTASKS),
                     _f(b["time_to_s"]["grab"]["median"]),
                     _f(b["time_to_s"]["dispose"]["median"]),
                     _f(b["resets_per_trial"]["mean"])])
    return ("<p>Rates ± Bernoulli standard deviation over the test trials; times are medians "
            "over the trials that reached the subtask.</p>" + _table(header, rows))


def _learning_section(a: StudyAnalysis) -> str:
    rows = []
    for scope, s in a.learning["training_vs_test"].items():
        t = a.test("learning", f"subtasks.training_vs_test.{scope}")
        rows.append([escape(condition_label(scope) if scope != "all" else "all mappings"),
                     str(s["participants"]), _f(s["subtasks_training"]), _f(s["subtasks_test"]),
                     _p(t)])
    text = _table(["scope", "participants", "subtasks per training trial",
                   "subtasks per test trial", "Wilcoxon p"], rows)
    order_rows = []
    for measure, s in a.learning["position"].items():
        if not s.get("conditions"):
            order_rows.append([escape(measure), escape(s.get("note", "")), "–", "–"])
            continue
        fr = a.test("learning", f"{measure}.by_position")
        rho = a.test("learning", f"{measure}.position_correlation")
        means = ", ".join(f"{p}: {_f(v)}" for p, v in s["mean_by_position"].items())
        order_rows.append([escape(measure), escape(means), _p(fr),
                           f"ρ = {_f(rho.statistic if rho else None)}, p = {_p(rho)}"])
    return (text + "<p>Order effects over the counterbalanced conditions only.</p>"
            + _table(["measure", "mean by position", "Friedman p", "Spearman"], order_rows))


def _all_tests(a: StudyAnalysis) -> str:
    rows = [[escape(t.id), escape(", ".join(t.groups)), str(t.n), _f(t.statistic),
             "–" if t.df is None else str(t.df), _p(t),
             escape(t.effect_size["name"]) + " " + _f(t.effect_size["value"])
             if t.effect_size else "–",
             escape(f"{t.posthoc or ''} {t.correction or ''}".strip() or "–"), _pairs(t)]
            for t in a.tests]
    return _table(["test", "groups", "n", "statistic", "df", "p", "effect size",
                   "post-hoc, correction", "significant pairs"], rows)


#: fewer values than this per mapping: a rank test says little (the report warns)
MIN_GROUP = 5


def _who_used_what(a: StudyAnalysis) -> str:
    """Which mapping each participant used at each position (from their ratings)."""
    if a.ratings is None or a.ratings.empty:
        return '<p class="note">no ratings: the order of the mappings is not known here</p>'
    seen = a.ratings[["participant_id", "position", "condition"]].drop_duplicates()
    order = seen.pivot_table(index="participant_id", columns="position", values="condition", aggfunc="first")
    positions = sorted(order.columns)
    rows = [[escape(str(pid))] + [escape(condition_label(used)) if isinstance(used := order.at[pid, p], str)
                                  else "–" for p in positions] for pid in order.index]
    return _table(["participant"] + [f"position {p}" for p in positions], rows)


def small_groups(a: StudyAnalysis) -> list[str]:
    """One line per measure rated by fewer than MIN_GROUP participants for some mapping."""
    if a.ratings is None or a.ratings.empty:
        return []
    counts = a.ratings.dropna(subset=["value"]).groupby(["measure", "condition"])["participant_id"].nunique()
    measures_by_counts: dict[str, list[str]] = {}  # measures with the same small groups share a line
    for measure, per in counts.groupby(level="measure"):
        few = {c: int(n) for c, n in zip(per.index.get_level_values("condition"), per) if n < MIN_GROUP}
        few.update({c: 0 for c in a.conditions if (measure, c) not in per.index})
        if few:
            listed = ", ".join(f"{condition_label(c)} {n}" for c, n in sorted(few.items()))
            measures_by_counts.setdefault(listed, []).append(str(measure))
    return [f"{', '.join(measures)}: {listed} participant(s)" for listed, measures in measures_by_counts.items()]


def _small_groups_warning(a: StudyAnalysis) -> str:
    lines = small_groups(a)
    if not lines:
        return ""
    items = "".join(f"<li>{escape(line)}</li>" for line in lines)
    return (f'<p class="warn"><b>Groups too small for a test:</b> with fewer than {MIN_GROUP} '
            f"participants for a mapping, a rank test can hardly find a difference, and its "
            f"p-values are rough. Read the tests of these measures with care:</p><ul>{items}</ul>")


def _image(name: str, figure: Figure | bytes) -> str:
    png = figure if isinstance(figure, bytes) else figure_png(figure)
    data = base64.b64encode(png).decode("ascii")
    caption = escape(_CAPTIONS.get(name, name))
    # the caption says what the figure shows; the image's text alternative points to it
    return (f'<figure id="figure-{escape(name)}"><img alt="Figure: {caption}" src="data:image/png;base64,{data}">'
            f"<figcaption>{caption}</figcaption></figure>")


def build_report(analysis: StudyAnalysis, figures: Mapping[str, Figure | bytes] | None = None, *,
                 title: str = "Study analysis", source: str | None = None) -> str:
    """The report as one HTML document (figures embedded, no external assets)."""
    a = analysis
    excluded = ", ".join(f"{escape(k)} ({escape(v)})" for k, v in a.excluded.items()) or "none"
    notes = "".join(f"<li>{escape(n)}</li>" for n in a.notes) or "<li>none</li>"
    images = "".join(_image(n, f) for n, f in (figures or {}).items())
    design = ("" if a.within_subjects else
              "<p><b>Most participants rated only one mapping here, so the paired tests have "
              "little to work with; the Kruskal-Wallis results fit better.</b></p>")
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{escape(title)}</title>
<style>{_STYLE}</style></head><body><main>
<h1>{escape(title)}</h1>
<p>Source: {escape(source or "–")}. Participants analysed: {len(a.participants)}
({escape(", ".join(a.participants))}); left out: {excluded}.
Mappings: {escape(", ".join(condition_label(c) for c in a.conditions))}.</p>
{_small_groups_warning(a)}
<h2>Who used which mapping</h2>{_who_used_what(a)}
<h2>Which test fits</h2><p>{escape(WHY_FRIEDMAN)}</p><p>{escape(WHY_ORDER)}</p>{design}
<h2>Workload and ratings</h2>{_measures_section(a)}
<h2>Figures</h2>{images or '<p class="note">no figures</p>'}
<h2>Task success</h2>{_success_section(a)}
<h2>Learning effects</h2>{_learning_section(a)}
<h2>Every test</h2>{_all_tests(a)}
<h2>Notes</h2><ul>{notes}</ul>
</main></body></html>
"""


def render_report(tables: StudyTables, config: StatsConfig | None = None, *,
                  family: str = "paper", title: str = "Study analysis"
                  ) -> tuple[str, StudyAnalysis, dict[str, Figure]]:
    """Analyse ``tables`` and build the report: (HTML, the analysis, the figures), for the
    dashboard (which may also serve each figure with :func:`figure_png`)."""
    analysis = analyse(tables, config)
    figures = study_figures(analysis, tables, family=family)
    return build_report(analysis, figures, title=title, source=tables.source), analysis, figures


def write_report(analysis: StudyAnalysis, tables: StudyTables | None, folder: str | Path, *,
                 family: str = "paper", title: str = "Study analysis") -> dict[str, Path]:
    """Write ``report.html`` and ``figures/NAME.png`` into ``folder``; returns their paths."""
    folder = Path(folder)
    figures = study_figures(analysis, tables, family=family)
    paths = save_figures(figures, folder / "figures")
    pngs = {name: path.read_bytes() for name, path in paths.items()}
    html = build_report(analysis, pngs, title=title,
                        source=tables.source if tables is not None else None)
    report = folder / "report.html"
    try:
        report.write_text(html, encoding="utf-8")
    except OSError as exc:
        raise OutputError(f"cannot write {report}: {exc.strerror or exc}") from exc
    return {"report": report, **{f"figure_{n}": p for n, p in paths.items()}}
