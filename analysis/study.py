"""Analyse a study: every test, the success rates and the learning effects in one result.

``analyse(tables, config)`` is what ``teleop-study analyze`` and the dashboard
call; :meth:`StudyAnalysis.to_dict` is the ``--json`` output.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import pandas as pd

from analysis.errors import NoDataError
from analysis.labels import condition_label, ordered_conditions
from analysis.learning import position_effect, training_vs_test
from analysis.measures import (
    analysed_trials,
    describe,
    measure_names,
    ratings,
    subtask_scores,
    wide,
)
from analysis.stats import StatsConfig, TestResult, friedman_paired, kruskal_dunn
from analysis.success import success_table
from analysis.tables import StudyTables

WHY_FRIEDMAN = (
    "Every participant used every mapping, so the ratings are repeated measures: each person "
    "gives one rating per mapping, not one rating in total. Kruskal-Wallis and Dunn's test (the "
    "paper's analysis, kept for comparison) treat the ratings as independent groups; that "
    "ignores the pairing, so differences between people (one rates everything high, another "
    "everything low) count as noise, and the independence they assume does not hold. The "
    "Friedman test ranks the mappings within each participant, which removes those differences; "
    "it is the test that fits this within-subjects design, with paired post-hoc tests and "
    "Kendall's W as its effect size. It needs every mapping's rating from a participant, so a "
    "participant with a missing questionnaire is left out of it (and kept in Kruskal-Wallis).")
WHY_ORDER = (
    "Mode switching always came first, so its comparison with the maps also compares the first "
    "position with later ones (practice, fatigue); only the counterbalanced maps are free of "
    "order effects, which the learning section tests.")


@dataclass
class StudyAnalysis:
    """The result of :func:`analyse` (see :meth:`to_dict` for its JSON form)."""

    conditions: list[str]
    participants: list[str]
    excluded: dict[str, str]
    config: StatsConfig
    measures: dict[str, dict[str, dict]]
    tests: list[TestResult]
    success: dict
    learning: dict
    within_subjects: bool
    notes: list[str] = field(default_factory=list)
    ratings: pd.DataFrame | None = None  # long: participant_id, condition, position, measure, value
    trials: pd.DataFrame | None = None  # the analysed trials

    def tests_of(self, family: str, measure: str | None = None) -> list[TestResult]:
        """The tests of one family (``paper``, ``within``, ``learning``), optionally of one measure."""
        return [t for t in self.tests if t.family == family
                and (measure is None or t.measure == measure)]

    def test(self, family: str, measure: str) -> TestResult | None:
        """The omnibus test of ``measure`` in ``family`` (None if it was not run)."""
        found = self.tests_of(family, measure)
        return found[0] if found else None

    def to_dict(self) -> dict:
        """JSON-ready: every test with statistic, p-value, correction and significant pairs."""
        return {
            "conditions": [{"id": c, "label": condition_label(c)} for c in self.conditions],
            "participants": {"analysed": self.participants, "excluded": self.excluded},
            "config": {"alpha": self.config.alpha, "dunn_correction": self.config.correction,
                       "paired_posthoc": self.config.paired_posthoc,
                       "paired_correction": self.config.paired_correction},
            "design": {"within_subjects": self.within_subjects,
                       "recommended_family": "within" if self.within_subjects else "paper",
                       "why": WHY_FRIEDMAN, "order": WHY_ORDER},
            "measures": self.measures,
            "tests": [t.to_dict() for t in self.tests],
            "success": self.success,
            "learning": self.learning,
            "notes": self.notes,
        }


def analyse(tables: StudyTables, config: StatsConfig | None = None) -> StudyAnalysis:
    """Run every analysis of the issue on a study's tidy tables.

    Raises :class:`NoDataError` when there is neither a rating nor a completed trial.
    """
    config = config or StatsConfig()
    notes = list(tables.notes)
    trials = analysed_trials(tables, notes)
    scores = pd.concat([ratings(tables, notes), subtask_scores(trials)], ignore_index=True)
    if scores.empty and trials.empty:
        raise NoDataError(f"{tables.source} holds no questionnaire answers and no completed "
                          "trials: nothing to analyse")
    conditions = ordered_conditions([*scores["condition"], *trials["condition"]])
    analysed = sorted(set(scores["participant_id"]) | set(trials["participant_id"]))
    idle = sorted(set(tables.participant_ids) - set(analysed))
    if idle:
        notes.append(f"no ratings or completed trials yet: {', '.join(idle)}")
    measures: dict[str, dict[str, dict]] = {}
    tests: list[TestResult] = []
    for measure in measure_names(scores):
        table = wide(scores, measure, conditions)
        measures[measure] = describe(scores, measure, conditions)
        tests.append(kruskal_dunn(table, measure, config))
        tests.append(friedman_paired(table, measure, config))
    learning_tests, learning_trials = training_vs_test(trials, conditions, config)
    order_tests, order_summary = position_effect(scores, config)
    tests.extend(learning_tests)
    tests.extend(order_tests)
    per_person = scores.groupby("participant_id")["condition"].nunique()
    within = bool(len(per_person)) and float((per_person > 1).mean()) >= 0.5
    return StudyAnalysis(
        conditions=conditions, participants=analysed, excluded=dict(tables.excluded),
        config=config, measures=measures, tests=tests, success=success_table(trials, conditions),
        learning={"training_vs_test": learning_trials, "position": order_summary},
        within_subjects=within, notes=notes, ratings=scores, trials=trials)
