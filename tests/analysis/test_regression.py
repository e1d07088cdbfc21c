"""Table I statistics: Tukey HSD as scipy computes it, and the significance flags."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.stats import tukey_hsd

from analysis.offline.regression import markdown_table, regression_table


def _grid(per_variant: dict[str, list[float]]) -> dict:
    return {"task": {v: [SimpleNamespace(test_mse=10 ** x) for x in xs] for v, xs in per_variant.items()}}


def test_clear_difference_is_significant_and_p_values_match_scipy():
    logs = {"scl": [-3.0, -3.02, -2.98, -3.01, -2.99], "noah": [-2.0, -2.03, -1.98, -2.01, -2.02],
            "ae": [-2.99, -3.01, -3.03, -2.97, -3.0]}
    table = regression_table(_grid(logs))["task"]
    best = min(logs, key=lambda v: np.mean(logs[v]))
    assert table[best]["best"] and table[best]["significant_vs_best"] is False
    assert table["noah"]["significant_vs_best"] is True
    assert table["ae" if best == "scl" else "scl"]["significant_vs_best"] is False
    names = list(logs)
    p = tukey_hsd(*logs.values()).pvalue
    assert table["noah"]["tukey_p_vs_best"] == pytest.approx(p[names.index("noah"), names.index(best)])
    assert table["noah"]["log10_mse_std"] == pytest.approx(np.std(logs["noah"], ddof=1))


def test_one_seed_leaves_nothing_to_test():
    table = regression_table(_grid({"scl": [-3.0], "noah": [-2.0]}))["task"]
    assert table["scl"]["significant_vs_best"] is None and table["noah"]["significant_vs_best"] is None


def test_markdown_bolds_the_best_and_its_equals():
    md = markdown_table(regression_table(_grid({"scl": [-3, -3.1, -2.9], "noah": [-1, -1.1, -0.9]})))
    assert "| task | **-3.00 ± 0.10** | -1.00 ± 0.10 |" in md
    assert md.startswith("| Task | SCL | NOAH |")
