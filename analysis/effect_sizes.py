"""Effect sizes of the rank tests, each a plain function of the numbers.

- Kendall's W for the Friedman test: ``W = chi2 / (n (k - 1))``, 0 (no agreement
  between participants on the ranking of conditions) to 1 (all rank them alike).
- epsilon squared for Kruskal-Wallis: ``E2 = H / (N - 1)`` (0 to 1).
- matched-pairs rank-biserial correlation for a paired comparison:
  ``r = (R+ - R-) / (R+ + R-)`` over the signed ranks of the non-zero
  differences a - b; +1 when a is larger for every participant.
- rank-biserial correlation for two independent groups: ``r = 2 U_a / (n_a n_b) - 1``
  (Mann-Whitney U of a); +1 when every value of a is larger than every value of b.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.stats import mannwhitneyu, rankdata


def kendalls_w(chi2: float, n: int, k: int) -> float:
    """Kendall's W from the Friedman statistic of n participants and k conditions."""
    return float(chi2 / (n * (k - 1)))


def epsilon_squared(h: float, n_total: int) -> float:
    """Epsilon squared from the Kruskal-Wallis H of n_total observations."""
    return float(h / (n_total - 1))


def paired_rank_biserial(a: ArrayLike, b: ArrayLike) -> float | None:
    """Matched-pairs rank-biserial correlation of a against b (None when all differences are 0)."""
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    d = d[d != 0]
    if d.size == 0:
        return None
    ranks = rankdata(np.abs(d))
    plus, minus = ranks[d > 0].sum(), ranks[d < 0].sum()
    return float((plus - minus) / (plus + minus))


def rank_biserial(a: ArrayLike, b: ArrayLike) -> float | None:
    """Rank-biserial correlation of two independent samples (None when one is empty)."""
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if x.size == 0 or y.size == 0:
        return None
    u = mannwhitneyu(x, y, alternative="two-sided").statistic
    return float(2.0 * u / (x.size * y.size) - 1.0)
