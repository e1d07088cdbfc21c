"""The observations the statistics use: the trials that count, and one score per
participant, condition and measure.

Measures: ``nasa_tlx`` (the raw TLX score, the mean of the six items, 0-100,
given only when all six were answered), ``likert.<item>`` (1-7) and
``subtasks`` (subtasks achieved per test trial, 0-3, the mean of the
participant's test trials with that mapping).

Trials that count: ``status == completed``; when a step was completed more than
once, its last attempt. A completed trial with no stored outcome gets the
category of its subtasks (:func:`study_protocol.classify_outcome`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from analysis.labels import ordered_conditions
from analysis.tables import StudyTables
from study_protocol import LIKERT, NASA_TLX, classify_outcome
from study_protocol import SUBTASKS as SUBTASK_NAMES

TLX = "nasa_tlx"
SUBTASKS = "subtasks"  # the measure: subtasks done per test trial (0-3)


def likert_measure(item: str) -> str:
    """``likert.intuitive`` for item ``intuitive``."""
    return f"likert.{item}"


def analysed_trials(tables: StudyTables, notes: list[str] | None = None) -> pd.DataFrame:
    """The completed trials, one per participant, condition and trial index (the last
    attempt), with ``outcome`` filled in and ``subtasks`` (0-3) added."""
    trials = tables.trials
    done = trials[trials["status"] == "completed"]
    if notes is not None and len(done) < len(trials):
        counts = trials.loc[trials["status"] != "completed", "status"].value_counts()
        notes.append("trials not analysed (not completed): " + ", ".join(
            f"{n} {status}" for status, n in sorted(counts.items())))
    done = done.sort_values(["participant_id", "condition", "trial_index", "attempt"])
    last = done.drop_duplicates(["participant_id", "condition", "trial_index"], keep="last")
    if notes is not None and len(last) < len(done):
        notes.append(f"{len(done) - len(last)} completed trials were repeated; the last attempt "
                     "of each counts")
    last = last.copy()
    missing = last["outcome"].isna()
    if missing.any():
        last.loc[missing, "outcome"] = [
            classify_outcome(*map(bool, done)) for done in
            zip(*(last.loc[missing, s] for s in SUBTASK_NAMES))]
        if notes is not None:
            notes.append(f"{int(missing.sum())} completed trials had no stored outcome; their "
                         "subtasks give it")
    last["subtasks"] = sum(last[s].astype(int) for s in SUBTASK_NAMES)
    return last.sort_values(["participant_id", "position", "trial_index"]).reset_index(drop=True)


def ratings(tables: StudyTables, notes: list[str] | None = None) -> pd.DataFrame:
    """Long frame participant_id, condition, position, measure, value of the questionnaire
    measures (``nasa_tlx`` and ``likert.<item>``)."""
    q = tables.questionnaire
    known = {NASA_TLX.id: set(NASA_TLX.item_ids), LIKERT.id: set(LIKERT.item_ids)}
    is_known = np.array([inst in known and item in known[inst]
                         for inst, item in zip(q["instrument"], q["item"])], dtype=bool)
    unknown = q.loc[~is_known]
    if notes is not None and len(unknown):
        pairs = sorted({f"{i}.{t}" for i, t in zip(unknown["instrument"], unknown["item"])})
        notes.append(f"questionnaire items not analysed (not nasa_tlx or likert items): "
                     f"{', '.join(pairs)}")
    q = q.loc[is_known]
    parts = []
    tlx = q[q["instrument"] == NASA_TLX.id]
    if len(tlx):
        grouped = tlx.groupby(["participant_id", "condition", "position"])["value"]
        score = grouped.agg(["mean", "count"]).reset_index()
        incomplete = score[score["count"] < len(NASA_TLX.items)]
        if notes is not None and len(incomplete):
            notes.append("NASA-TLX left out where items are missing: " + ", ".join(
                f"{p} {c}" for p, c in zip(incomplete["participant_id"], incomplete["condition"])))
        score = score[score["count"] == len(NASA_TLX.items)]
        parts.append(score.assign(measure=TLX, value=score["mean"])[
            ["participant_id", "condition", "position", "measure", "value"]])
    likert = q[q["instrument"] == LIKERT.id]
    if len(likert):
        parts.append(likert.assign(measure=[likert_measure(i) for i in likert["item"]])[
            ["participant_id", "condition", "position", "measure", "value"]])
    if not parts:
        return pd.DataFrame(columns=["participant_id", "condition", "position", "measure", "value"])
    out = pd.concat(parts, ignore_index=True)
    out["value"] = out["value"].astype(float)
    return out.sort_values(["measure", "participant_id", "position"]).reset_index(drop=True)


def subtask_scores(trials: pd.DataFrame) -> pd.DataFrame:
    """Long frame (as :func:`ratings`) of ``subtasks``: mean subtasks per test trial."""
    test = trials[trials["trial_kind"] == "test"]
    if test.empty:
        return pd.DataFrame(columns=["participant_id", "condition", "position", "measure", "value"])
    score = test.groupby(["participant_id", "condition", "position"])["subtasks"].mean().reset_index()
    return score.assign(measure=SUBTASKS, value=score["subtasks"].astype(float))[
        ["participant_id", "condition", "position", "measure", "value"]]


def measure_names(long: pd.DataFrame) -> list[str]:
    """The measures present, NASA-TLX first, the Likert items in the survey's order, then subtasks."""
    order = [TLX, *(likert_measure(i) for i in LIKERT.item_ids), SUBTASKS]
    present = set(long["measure"])
    return [m for m in order if m in present] + sorted(present - set(order))


def wide(long: pd.DataFrame, measure: str, conditions: list[str] | None = None) -> pd.DataFrame:
    """participants x conditions table of one measure (NaN where a score is missing)."""
    rows = long[long["measure"] == measure]
    table = rows.pivot_table(index="participant_id", columns="condition", values="value",
                             aggfunc="first")
    cols = conditions if conditions is not None else ordered_conditions(table.columns)
    return table.reindex(columns=cols).sort_index()


def describe(long: pd.DataFrame, measure: str, conditions: list[str]) -> dict[str, dict]:
    """Per condition: n, mean, std (ddof 1), median, min, max of one measure."""
    out: dict[str, dict] = {}
    rows = long[long["measure"] == measure]
    for c in conditions:
        v = rows.loc[rows["condition"] == c, "value"].astype(float)
        out[c] = {"n": int(len(v)),
                  "mean": float(v.mean()) if len(v) else None,
                  "std": float(v.std(ddof=1)) if len(v) > 1 else None,
                  "median": float(v.median()) if len(v) else None,
                  "min": float(v.min()) if len(v) else None,
                  "max": float(v.max()) if len(v) else None}
    return out
