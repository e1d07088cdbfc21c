"""Success rates with the Bernoulli standard deviation, times, resets, and learning effects."""

from __future__ import annotations

import math

import pytest

from analysis.study import analyse
from analysis.synthetic import SyntheticStudy, write_synthetic_study
from analysis.tables import load_csv
from tests.analysis.helpers import minimal_folder, questionnaire_rows


def _trial(pid, condition, position, index, kind, grab, pour, dispose, outcome, resets=0):
    return [pid, condition, position, index, kind, 180.0, resets, grab, pour, dispose, outcome]


def test_rates_and_bernoulli_std_per_mapping_and_category(tmp_path):
    trials = [
        _trial("P001", "ms", 1, 3, "test", 1, 1, 1, "full", 0),
        _trial("P001", "ms", 1, 4, "test", 1, 1, 1, "full", 1),
        _trial("P002", "ms", 1, 3, "test", 1, 0, 1, "no_pour", 2),
        _trial("P002", "ms", 1, 4, "test", 0, 0, 0, "", 3),  # no stored outcome: from subtasks
        _trial("P001", "ms", 1, 1, "training", 0, 0, 0, "none", 0),
    ]
    folder = minimal_folder(tmp_path, trials, questionnaire_rows("P001", "ms", 1))
    result = analyse(load_csv(folder))
    block = result.success["ms"]["test"]
    assert block["trials"] == 4
    full = block["categories"]["full"]
    assert (full["count"], full["rate"], full["std"]) == (2, 0.5, 0.5)
    assert full["se"] == pytest.approx(0.5 / 2)
    assert block["categories"]["none"]["count"] == 1  # the trial without outcome
    grab = block["subtasks"]["grab"]
    assert grab["rate"] == 0.75 and grab["std"] == pytest.approx(math.sqrt(0.75 * 0.25))
    assert block["resets_per_trial"]["mean"] == 1.5 and block["resets_per_trial"]["total"] == 6
    assert result.success["ms"]["training"]["trials"] == 1
    assert any("no stored outcome" in n for n in result.notes)


def test_time_to_subtasks_counts_only_trials_that_reached_them(tmp_path):
    folder = write_synthetic_study(tmp_path, SyntheticStudy(samples_per_trial=0, seed=3))
    result = analyse(load_csv(folder))
    trials = result.trials
    for condition in result.conditions:
        rows = trials[(trials["condition"] == condition) & (trials["trial_kind"] == "test")]
        time_to = result.success[condition]["test"]["time_to_s"]["grab"]
        assert time_to["n"] == int(rows["grab"].sum())
        assert time_to["median"] == pytest.approx(rows.loc[rows["grab"], "grab_s"].median())


def test_a_learning_effect_is_found_and_none_where_there_is_none(tmp_path, null_folder):
    learned = write_synthetic_study(tmp_path / "learned", SyntheticStudy(
        subtask_p={c: 0.8 for c in ("ms", "noah", "ae_loss", "scl")}, learning=0.4,
        samples_per_trial=0, seed=4))
    result = analyse(load_csv(learned))
    test = result.test("learning", "subtasks.training_vs_test.all")
    assert test.significant and test.effect_size["value"] > 0  # test trials better
    summary = result.learning["training_vs_test"]["all"]
    assert summary["subtasks_test"] > summary["subtasks_training"]
    quiet = analyse(load_csv(null_folder)).test("learning", "subtasks.training_vs_test.all")
    assert not quiet.significant


def test_order_effect_over_counterbalanced_conditions_only(tmp_path, effect_folder):
    tired = write_synthetic_study(tmp_path / "order", SyntheticStudy(
        position_shift=12.0, samples_per_trial=0, seed=5))
    result = analyse(load_csv(tired))
    assert result.learning["position"]["nasa_tlx"]["conditions"] == ["ae_loss", "noah", "scl"]
    by_position = result.test("learning", "nasa_tlx.by_position")
    assert by_position.groups == ("2", "3", "4") and by_position.significant
    rho = result.test("learning", "nasa_tlx.position_correlation")
    assert rho.statistic > 0 and rho.significant
    # the effect folder's mode switching shift is not an order effect
    assert not analyse(load_csv(effect_folder)).test("learning", "nasa_tlx.by_position").significant
