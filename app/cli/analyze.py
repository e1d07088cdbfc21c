"""``teleop-study analyze``: statistics, figures and an HTML report of a study."""

from __future__ import annotations

import argparse

from app.cli.common import write_json


def add_parser(sub: argparse._SubParsersAction) -> None:
    from analysis.config import CORRECTIONS, PAIRED_POSTHOCS

    p = sub.add_parser("analyze", help="test, plot and report a study (database or CSV export)",
                       description="Kruskal-Wallis with Dunn's test (the paper's analysis) and "
                                   "the Friedman test with paired post-hoc tests on NASA-TLX and "
                                   "each Likert item; success rates, learning effects, figures "
                                   "and one self-contained report.html in --out.")
    source = p.add_mutually_exclusive_group(required=True)
    source.add_argument("--db", metavar="URL", help="database URL of the study")
    source.add_argument("--csv", metavar="DIR", help="folder written by `teleop-study export`")
    p.add_argument("--out", required=True, metavar="DIR", help="folder for report.html and figures")
    p.add_argument("--json", metavar="OUT", help="also write every test and table as JSON to OUT")
    p.add_argument("--study", metavar="NAME", help="study name (with --db, when there are several)")
    p.add_argument("--correction", default="none", choices=CORRECTIONS,
                   help="correction of Dunn's pairs (default none: the paper names no correction, "
                        "so none is the faithful reading); the pairs under none, bonferroni and "
                        "holm are reported beside it either way")
    p.add_argument("--paired-posthoc", default="wilcoxon", choices=PAIRED_POSTHOCS,
                   help="post-hoc test after Friedman (default wilcoxon signed-rank)")
    p.add_argument("--paired-correction", default="holm", choices=CORRECTIONS,
                   help="correction of the paired post-hoc tests (default holm)")
    p.add_argument("--alpha", type=float, default=0.05, help="significance level (default 0.05)")
    p.add_argument("--marks", default="paper", choices=("paper", "within"),
                   help="whose significant pairs the figures mark: the paper's Dunn tests "
                        "(default) or the paired tests")
    p.add_argument("--include-withdrawn", action="store_true",
                   help="analyse participants who withdrew too")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from analysis.config import StatsConfig
    from analysis.labels import condition_label
    from analysis.report import write_report
    from analysis.study import analyse
    from analysis.tables import load

    config = StatsConfig(alpha=args.alpha, correction=args.correction,
                         paired_posthoc=args.paired_posthoc,
                         paired_correction=args.paired_correction)
    tables = load(db=args.db, csv=args.csv, study=args.study,
                  include_withdrawn=args.include_withdrawn)
    analysis = analyse(tables, config)
    paths = write_report(analysis, tables, args.out, family=args.marks)
    print(f"{len(analysis.participants)} participants, mappings "
          f"{', '.join(condition_label(c) for c in analysis.conditions)}")
    for measure in analysis.measures:
        kw, fr = analysis.test("paper", measure), analysis.test("within", measure)
        print(f"  {measure:20s} Kruskal-Wallis p={_p(kw)}  Friedman p={_p(fr)}  "
              f"pairs: {_pairs(fr)}")
    for note in analysis.notes:
        print(f"  note: {note}")
    print(f"report: {paths['report']}")
    write_json(args.json, {"source": tables.source, "report": str(paths["report"]),
                           **analysis.to_dict()})
    return 0


def _p(test) -> str:
    return "n/a" if test is None or test.p_value is None else f"{test.p_value:.3g}"


def _pairs(test) -> str:
    if test is None:
        return "n/a"
    return ", ".join(f"{a}-{b}" for a, b in test.significant_pairs) or "none"
