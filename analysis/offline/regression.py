"""Regression (paper Table I): log10 test MSE per task and variant over seeds, Tukey HSD."""

from __future__ import annotations

import math

import numpy as np
from scipy.stats import tukey_hsd

from analysis.offline.grid import Grid
from models.registry import make_variant

ALPHA = 0.05


def regression_table(grid: Grid) -> dict:
    """``{task: {variant: {log10_mse_mean, log10_mse_std, log10_mse_per_seed, significant_vs_best}}}``.

    ``significant_vs_best`` is True when Tukey's HSD across the task's variants puts
    the variant's log10 MSE apart from the best (lowest mean) one at p < 0.05; the best
    itself is False; None when fewer than two seeds leave nothing to test."""
    return table_of_logs({task: {v: [math.log10(m.test_mse) for m in ms] for v, ms in per_variant.items()}
                          for task, per_variant in grid.items()})


def table_of_logs(logs_by_task: dict[str, dict[str, list[float]]]) -> dict:
    """:func:`regression_table` from each seed's log10 test MSE, ``{task: {variant: [...]}}``
    (as a table's ``log10_mse_per_seed`` keeps them): how parts of a grid are joined."""
    out: dict = {}
    for task, logs in logs_by_task.items():
        names = list(logs)
        best = min(names, key=lambda v: np.mean(logs[v]))
        testable = len(names) > 1 and all(len(x) > 1 for x in logs.values())
        pvalues = tukey_hsd(*[logs[v] for v in names]).pvalue if testable else None
        out[task] = {}
        for i, v in enumerate(names):
            sig = None if pvalues is None else bool(v != best and pvalues[i, names.index(best)] < ALPHA)
            out[task][v] = {
                "log10_mse_mean": float(np.mean(logs[v])),
                "log10_mse_std": float(np.std(logs[v], ddof=1)) if len(logs[v]) > 1 else 0.0,
                "log10_mse_per_seed": logs[v],
                "significant_vs_best": sig,
                "tukey_p_vs_best": None if pvalues is None else float(pvalues[i, names.index(best)]),
                "best": v == best,
            }
    return out


def markdown_table(table: dict, units: str = "normalised velocity units") -> str:
    """Table I's shape: a row per task, a column per variant, ``mean ± std`` of log10 MSE.
    Bold: the best, and every variant not significantly worse than it (Tukey HSD, p < 0.05)."""
    variants = list(dict.fromkeys(v for row in table.values() for v in row))  # a joined grid may lack cells
    names = [make_variant(v, 1, 2, 1).display_name or v for v in variants]
    lines = ["| Task | " + " | ".join(names) + " |", "|---|" + "---|" * len(variants)]
    for task, row in table.items():
        cells = []
        for v in variants:
            if v not in row:
                cells.append("not run")
                continue
            r = row[v]
            cell = f"{r['log10_mse_mean']:.2f} ± {r['log10_mse_std']:.2f}"
            cells.append(f"**{cell}**" if r["best"] or r["significant_vs_best"] is False else cell)
        lines.append(f"| {task} | " + " | ".join(cells) + " |")
    lines.append("")
    lines.append(f"log10 of the test MSE ({units}), mean ± std over seeds; bold: the best "
                 "and the variants not significantly worse than it (Tukey HSD, p < 0.05).")
    return "\n".join(lines)
