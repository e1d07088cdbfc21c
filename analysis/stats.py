"""Rank tests across the mappings: the paper's, and the ones that fit a within-subjects design.

The paper's Kruskal-Wallis then Dunn's test, uncorrected by default as in the paper
(the Bonferroni and Holm p-values kept beside); and, since every participant used every
mapping, the Friedman test then paired post-hoc tests (Wilcoxon signed-rank with Holm, the
default, or Conover's), with Kendall's W and rank-biserial effect sizes. Input is a
participants x conditions table (:func:`analysis.measures.wide`); a test that cannot be
computed gives ``p_value=None`` and a ``note``. Why Wilcoxon: docs/design.md, "analysis/stats.py".
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from itertools import combinations
from typing import NotRequired, SupportsFloat, TypedDict

import numpy as np
import pandas as pd
import scikit_posthocs as sp
from scipy import stats as st

from analysis.config import DUNN_ALSO_REPORTED, StatsConfig
from analysis.effect_sizes import epsilon_squared, kendalls_w, paired_rank_biserial, rank_biserial


@dataclass(frozen=True)
class PairResult:
    """One pair of conditions: its p-value under the test's correction, its effect size
    (positive: a higher) and, for Dunn's pairs, its p-value under each correction of
    :data:`analysis.config.DUNN_ALSO_REPORTED` (by name: ``none``, ``bonferroni``, ...)."""

    a: str
    b: str
    p_value: float | None
    effect_size: float | None = None
    p_by_correction: dict[str, float | None] = field(default_factory=dict)

    def to_dict(self) -> dict:
        out: dict[str, object] = {"a": self.a, "b": self.b, "p_value": self.p_value, "effect_size": self.effect_size}
        if self.p_by_correction:
            out["p_by_correction"] = dict(self.p_by_correction)
        return out


@dataclass(frozen=True)
class TestResult:
    """One test of one measure, with its post-hoc pairs.

    family: ``paper`` (Kruskal-Wallis + Dunn), ``within`` (Friedman + paired
    post-hoc) or ``learning``. correction: the correction of the pairs' p-values.
    effect_size: name and value (``kendalls_w``, ``epsilon_squared``, ...);
    the pairs' effect sizes are named by ``pair_effect``.
    """

    __test__ = False  # not a pytest test class

    family: str
    measure: str
    test: str
    groups: tuple[str, ...]
    n: int
    statistic: float | None
    p_value: float | None
    alpha: float
    df: int | None = None
    posthoc: str | None = None
    correction: str | None = None
    effect_size: dict | None = None
    pair_effect: str | None = None
    pairs: tuple[PairResult, ...] = field(default_factory=tuple)
    note: str | None = None

    @property
    def id(self) -> str:
        return f"{self.family}.{self.test}.{self.measure}"

    @property
    def significant(self) -> bool:
        return self.p_value is not None and self.p_value < self.alpha

    @property
    def significant_pairs(self) -> list[tuple[str, str]]:
        """The pairs whose corrected p-value is below alpha."""
        return [(p.a, p.b) for p in self.pairs if p.p_value is not None and p.p_value < self.alpha]

    def significant_pairs_under(self, correction: str) -> list[tuple[str, str]]:
        """The pairs whose p-value under ``correction`` (one of ``p_by_correction``) is below alpha."""
        return [(p.a, p.b) for p in self.pairs
                if (q := p.p_by_correction.get(correction)) is not None and q < self.alpha]

    def to_dict(self) -> dict:
        return {"id": self.id, "family": self.family, "measure": self.measure, "test": self.test,
                "groups": list(self.groups), "n": self.n, "statistic": self.statistic,
                "df": self.df, "p_value": self.p_value, "alpha": self.alpha,
                "significant": self.significant, "effect_size": self.effect_size,
                "posthoc": self.posthoc, "correction": self.correction,
                "pair_effect": self.pair_effect, "pairs": [p.to_dict() for p in self.pairs],
                "significant_pairs": [list(p) for p in self.significant_pairs],
                **({"significant_pairs_by_correction": {
                    c: [list(p) for p in self.significant_pairs_under(c)]
                    for c in self.pairs[0].p_by_correction}} if self.pairs and self.pairs[0].p_by_correction
                   else {}),
                "note": self.note}


class _Common(TypedDict):
    """The fields of :class:`TestResult` that a test function fixes before it knows its outcome."""

    family: str
    measure: str
    test: str
    groups: tuple[str, ...]
    n: int
    alpha: float
    posthoc: NotRequired[str | None]
    correction: NotRequired[str | None]
    pair_effect: NotRequired[str | None]


def _p_adjust(correction: str) -> str | None:
    return None if correction == "none" else correction


def _num(value: SupportsFloat) -> float | None:
    value = float(value)
    return value if np.isfinite(value) else None


@contextmanager
def _quiet() -> Iterator[None]:
    """Silence the runtime warnings of degenerate inputs (they become notes instead)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        yield


def kruskal_dunn(table: pd.DataFrame, measure: str, config: StatsConfig) -> TestResult:
    """Kruskal-Wallis across the columns of ``table`` (every value, unpaired), then Dunn's test."""
    groups = {c: table[c].dropna().to_numpy(dtype=float) for c in table.columns}
    empty = [c for c, v in groups.items() if v.size == 0]
    groups = {c: v for c, v in groups.items() if v.size}
    n = int(sum(v.size for v in groups.values()))
    base = _Common(family="paper", measure=measure, test="kruskal_wallis", groups=tuple(groups), n=n,
                   alpha=config.alpha, posthoc="dunn", correction=config.correction,
                   pair_effect="rank_biserial")
    note = f"no values for {', '.join(empty)}" if empty else None
    if len(groups) < 2:
        return TestResult(**base, statistic=None, p_value=None,
                          note=_join(note, "fewer than two conditions have values"))
    values = np.concatenate(list(groups.values()))
    if np.all(values == values[0]):
        return TestResult(**base, statistic=None, p_value=None,
                          note=_join(note, "every value is equal: nothing to test"))
    with _quiet():
        h, p = st.kruskal(*groups.values())
        long = pd.DataFrame({"value": values,
                             "condition": np.repeat(list(groups), [v.size for v in groups.values()])})
        matrices = {c: sp.posthoc_dunn(long, val_col="value", group_col="condition", p_adjust=_p_adjust(c))
                    for c in dict.fromkeys((config.correction, *DUNN_ALSO_REPORTED))}
    pairs = tuple(PairResult(a, b, _num(matrices[config.correction].loc[a, b]),
                             rank_biserial(groups[a], groups[b]),
                             {c: _num(m.loc[a, b]) for c, m in matrices.items()})
                  for a, b in combinations(groups, 2))
    return TestResult(**base, statistic=_num(h), p_value=_num(p), df=len(groups) - 1,
                      effect_size={"name": "epsilon_squared", "value": epsilon_squared(h, n)},
                      pairs=pairs, note=note)


def friedman_paired(table: pd.DataFrame, measure: str, config: StatsConfig,
                    family: str = "within") -> TestResult:
    """Friedman across the columns of ``table`` on the participants with every value, then
    the paired post-hoc test of ``config``; with two columns, one Wilcoxon signed-rank test."""
    columns = [c for c in table.columns if table[c].notna().any()]
    complete = table[columns].dropna()
    dropped = sorted(set(table.dropna(how="all").index) - set(complete.index))
    note = (f"left out (a value missing): {', '.join(map(str, dropped))}" if dropped else None)
    n, k = len(complete), len(columns)
    if k == 2:
        return wilcoxon_pair(complete[columns[0]], complete[columns[1]], measure, config,
                             family=family, note=note)
    base = _Common(family=family, measure=measure, test="friedman", groups=tuple(columns), n=n,
                   alpha=config.alpha, posthoc=config.paired_posthoc,
                   correction=config.paired_correction, pair_effect="paired_rank_biserial")
    if k < 2 or n < 2:
        return TestResult(**base, statistic=None, p_value=None, note=_join(
            note, f"needs two or more conditions and participants with all of them "
                  f"(have {k} conditions, {n} participants)"))
    data = complete.to_numpy(dtype=float)
    if np.all(data == data[:, :1]):
        return TestResult(**base, statistic=None, p_value=None,
                          note=_join(note, "every participant gave every condition the same "
                                           "value: nothing to test"))
    with _quiet():
        chi2, p = st.friedmanchisquare(*(complete[c].to_numpy(dtype=float) for c in columns))
        if config.paired_posthoc == "conover":
            matrix = sp.posthoc_conover_friedman(complete, p_adjust=_p_adjust(
                config.paired_correction))
        else:
            long = complete.melt(ignore_index=False, var_name="condition", value_name="value")
            matrix = sp.posthoc_wilcoxon(long, val_col="value", group_col="condition",
                                         p_adjust=_p_adjust(config.paired_correction))
    pairs = tuple(PairResult(a, b, _num(matrix.loc[a, b]),
                             paired_rank_biserial(complete[a], complete[b]))
                  for a, b in combinations(columns, 2))
    return TestResult(**base, statistic=_num(chi2), p_value=_num(p), df=k - 1,
                      effect_size={"name": "kendalls_w", "value": kendalls_w(float(chi2), n, k)},
                      pairs=pairs, note=note)


def wilcoxon_pair(a: pd.Series, b: pd.Series, measure: str, config: StatsConfig, *,
                  family: str = "within", note: str | None = None) -> TestResult:
    """Wilcoxon signed-rank test of paired samples a and b (two-sided, zeros dropped)."""
    names = (str(a.name), str(b.name))
    x, y = a.to_numpy(dtype=float), b.to_numpy(dtype=float)
    base = _Common(family=family, measure=measure, test="wilcoxon", groups=names, n=int(x.size),
                   alpha=config.alpha, pair_effect="paired_rank_biserial")
    if x.size < 2 or np.all(x == y):
        return TestResult(**base, statistic=None, p_value=None, note=_join(
            note, "fewer than two pairs or no differences: nothing to test"))
    with _quiet():
        result = st.wilcoxon(x, y)
    r = paired_rank_biserial(x, y)
    p = _num(result.pvalue)
    return TestResult(**base, statistic=_num(result.statistic), p_value=p,
                      effect_size={"name": "paired_rank_biserial", "value": r},
                      pairs=(PairResult(names[0], names[1], p, r),), note=note)


def spearman(x: pd.Series, y: pd.Series, measure: str, config: StatsConfig, *,
             groups: tuple[str, ...], family: str = "learning") -> TestResult:
    """Spearman's rank correlation of x and y (rho as statistic and effect size)."""
    base = _Common(family=family, measure=measure, test="spearman", groups=groups, n=int(len(x)),
                   alpha=config.alpha)
    if len(x) < 3 or x.nunique() < 2 or y.nunique() < 2:
        return TestResult(**base, statistic=None, p_value=None,
                          note="needs three or more points with varying values")
    rho, p = st.spearmanr(x.to_numpy(dtype=float), y.to_numpy(dtype=float))
    return TestResult(**base, statistic=_num(rho), p_value=_num(p),
                      effect_size={"name": "spearman_rho", "value": _num(rho)})


def _join(*parts: str | None) -> str | None:
    kept = [p for p in parts if p]
    return "; ".join(kept) if kept else None
