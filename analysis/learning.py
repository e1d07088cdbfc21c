"""Learning effects: do participants do better in the test trials than in training, and
does a mapping's rating depend on where in the order it came?

- Training against test: per participant, the mean subtasks achieved per
  trial (0-3) in training and in test trials, compared with a Wilcoxon
  signed-rank test, over all mappings and per mapping.
- Order: only the counterbalanced conditions (those met at more than one
  position; mode switching always came first in the paper, so its position
  says nothing about order) enter. Per participant the score at each of those
  positions, compared with the Friedman test (Wilcoxon for two positions), and
  Spearman's correlation of position against score over all their ratings.
"""

from __future__ import annotations

import pandas as pd

from analysis.measures import SUBTASKS, TLX
from analysis.stats import StatsConfig, TestResult, friedman_paired, spearman, wilcoxon_pair


def training_vs_test(trials: pd.DataFrame, conditions: list[str], config: StatsConfig
                     ) -> tuple[list[TestResult], dict]:
    """Tests of test against training trials (subtasks per trial) and their means."""
    tests: list[TestResult] = []
    summary: dict = {}
    scopes = [("all", trials), *((c, trials[trials["condition"] == c]) for c in conditions)]
    for scope, rows in scopes:
        per_kind = rows.groupby(["participant_id", "trial_kind"])["subtasks"].mean().unstack()
        for kind in ("training", "test"):
            if kind not in per_kind:
                per_kind[kind] = float("nan")
        paired = per_kind[["training", "test"]].dropna()
        measure = f"{SUBTASKS}.training_vs_test.{scope}"
        tests.append(wilcoxon_pair(paired["test"].rename("test"),
                                   paired["training"].rename("training"), measure, config,
                                   family="learning"))
        full = rows.assign(full=rows["outcome"] == "full").groupby("trial_kind")["full"].mean()
        summary[scope] = {
            "participants": int(len(paired)),
            "subtasks_training": _mean(paired["training"]),
            "subtasks_test": _mean(paired["test"]),
            "full_rate_training": _mean_of(full, "training"),
            "full_rate_test": _mean_of(full, "test"),
        }
    return tests, summary


def counterbalanced(scores: pd.DataFrame) -> list[str]:
    """The conditions met at more than one position."""
    positions = scores.groupby("condition")["position"].nunique()
    return sorted(positions[positions > 1].index)


def position_effect(scores: pd.DataFrame, config: StatsConfig,
                    measures: tuple[str, ...] = (TLX, SUBTASKS)) -> tuple[list[TestResult], dict]:
    """Tests of position against score for each measure, and the mean score per position."""
    tests: list[TestResult] = []
    summary: dict = {}
    for measure in measures:
        rows = scores[scores["measure"] == measure]
        if rows.empty:
            continue
        varied = counterbalanced(rows)
        rows = rows[rows["condition"].isin(varied)]
        if rows.empty:
            summary[measure] = {"conditions": [], "note": "no condition was met at more than one "
                                                          "position: order cannot be separated "
                                                          "from the mapping"}
            continue
        table = rows.pivot_table(index="participant_id", columns="position", values="value",
                                 aggfunc="first").sort_index(axis=1)
        table.columns = [str(p) for p in table.columns]
        tests.append(friedman_paired(table, f"{measure}.by_position", config, family="learning"))
        tests.append(spearman(rows["position"].astype(float), rows["value"].astype(float),
                              f"{measure}.position_correlation", config,
                              groups=tuple(table.columns)))
        summary[measure] = {
            "conditions": varied,
            "mean_by_position": {str(p): float(v) for p, v in
                                 rows.groupby("position")["value"].mean().items()},
        }
    return tests, summary


def _mean(values: pd.Series) -> float | None:
    return float(values.mean()) if len(values) else None


def _mean_of(values: pd.Series, key: str) -> float | None:
    return float(values[key]) if key in values.index else None
