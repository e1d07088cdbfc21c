"""Analyse an export: synthetic study CSVs in, statistics and an offline HTML report out.

    python examples/03_analysis/01_analyse_an_export.py [OUT]

The synthetic study follows the paper's design (15 participants, mode switching
first, then NOAH, AE (Loss) and SCL counterbalanced) with a known effect: mode
switching is more demanding and rated lower. A real export from
``teleop-study export --db URL --out DIR`` is analysed the same way, by
``load_csv(DIR)``.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from analysis.config import StatsConfig
from analysis.report import write_report
from analysis.study import analyse
from analysis.synthetic import PAPER_LIKE, write_synthetic_study
from analysis.tables import load_csv


def main(out: str | None = None) -> dict:
    root = Path(out) if out else Path(tempfile.mkdtemp(prefix="teleop-study-example-"))
    export = write_synthetic_study(root / "export", PAPER_LIKE)
    tables = load_csv(export)
    result = analyse(tables, StatsConfig(correction="bonferroni", paired_posthoc="wilcoxon"))
    paths = write_report(result, tables, root / "report")
    for measure in result.measures:
        paper, within = result.test("paper", measure), result.test("within", measure)
        print(f"{measure:18s} Kruskal-Wallis p = {paper.p_value:.3g}   "
              f"Friedman p = {within.p_value:.3g}   pairs: {within.significant_pairs}")
    full = {c: result.success[c]["test"]["categories"]["full"]["rate"] for c in result.conditions}
    print("full success rate per mapping (test trials):", full)
    print("report:", paths["report"])
    return {"analysis": result.to_dict(), "report": str(paths["report"])}


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out", nargs="?", help="folder for the CSVs and the report (default: temporary)")
    main(p.parse_args().out)
