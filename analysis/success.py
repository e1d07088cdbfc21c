"""Task success per mapping (the paper's Fig. 8), per subtask, times to subtasks and resets.

A rate p over n trials is given with the Bernoulli standard deviation
``sqrt(p (1 - p))`` (what the paper's Fig. 8 shows as error bars) and the
standard error of the rate ``sqrt(p (1 - p) / n)``. Rates are per trial kind:
``test`` (what the figure shows) and ``training``.
"""

from __future__ import annotations

import math

import pandas as pd

from analysis.measures import SUBTASK_NAMES
from study_protocol import OUTCOMES

KINDS = ("test", "training")


def rate(count: int, n: int) -> dict:
    """count of n as a rate with its Bernoulli standard deviation and standard error."""
    if n == 0:
        return {"count": count, "n": 0, "rate": None, "std": None, "se": None}
    p = count / n
    std = math.sqrt(p * (1.0 - p))
    return {"count": int(count), "n": int(n), "rate": p, "std": std, "se": std / math.sqrt(n)}


def _summary(values: pd.Series) -> dict:
    v = values.dropna().astype(float)
    return {"n": int(len(v)),
            "mean": float(v.mean()) if len(v) else None,
            "std": float(v.std(ddof=1)) if len(v) > 1 else None,
            "median": float(v.median()) if len(v) else None}


def success_block(trials: pd.DataFrame) -> dict:
    """Categories, subtasks, times to subtasks [s], resets and durations [s] of some trials."""
    n = len(trials)
    return {
        "trials": n,
        "categories": {c: rate(int((trials["outcome"] == c).sum()), n) for c in OUTCOMES},
        "subtasks": {s: rate(int(trials[s].astype(bool).sum()), n) for s in SUBTASK_NAMES},
        "time_to_s": {s: _summary(trials[f"{s}_s"]) for s in SUBTASK_NAMES},
        "resets_per_trial": {**_summary(trials["resets"]), "total": int(trials["resets"].sum())},
        "duration_s": _summary(trials["duration_s"]),
    }


def success_table(trials: pd.DataFrame, conditions: list[str]) -> dict:
    """condition -> trial kind -> :func:`success_block` of the analysed trials."""
    return {c: {k: success_block(trials[(trials["condition"] == c) & (trials["trial_kind"] == k)])
                for k in KINDS}
            for c in conditions}


def success_frame(table: dict, kind: str = "test") -> pd.DataFrame:
    """Long frame condition, category, count, n, rate, std of one trial kind (for plots)."""
    rows = []
    for condition, kinds in table.items():
        block = kinds[kind]
        for group, key in (("categories", OUTCOMES), ("subtasks", SUBTASK_NAMES)):
            for name in key:
                rows.append({"condition": condition, "group": group, "name": name,
                             **block[group][name]})
    return pd.DataFrame(rows)
