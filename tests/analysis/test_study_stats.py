"""The tests across mappings: they find a known effect, stay quiet without one, and give
the p-values of direct scipy / scikit-posthocs calls on the same numbers."""

from __future__ import annotations

from itertools import combinations

import numpy as np
import pytest
import scikit_posthocs as sp
from scipy import stats

from analysis.config import StatsConfig
from analysis.errors import ConfigError
from analysis.measures import TLX, ratings, wide
from analysis.stats import friedman_paired, kruskal_dunn
from analysis.study import analyse
from analysis.synthetic import SyntheticStudy, write_synthetic_study
from analysis.tables import load_csv

MAPS = ("noah", "ae_loss", "scl")


def test_a_known_effect_is_found_by_both_families(effect_folder):
    result = analyse(load_csv(effect_folder))
    assert result.conditions == ["ms", "noah", "ae_loss", "scl"]
    for measure in (TLX, "likert.intuitive", "likert.control"):
        for family in ("paper", "within"):
            test = result.test(family, measure)
            assert test.p_value < 0.01, (family, measure)
        within = set(result.test("within", measure).significant_pairs)
        assert within == {("ms", m) for m in MAPS}  # the maps do not differ from each other
    assert result.test("within", TLX).effect_size["name"] == "kendalls_w"
    assert result.measures[TLX]["ms"]["median"] > result.measures[TLX]["scl"]["median"]


def test_no_effect_is_rarely_significant(tmp_path):
    """Over 20 null studies, the omnibus tests reject at about the 5 % they should."""
    config = StatsConfig()
    rejections = {"paper": 0, "within": 0}
    for seed in range(20):
        folder = write_synthetic_study(tmp_path / str(seed),
                                       SyntheticStudy(samples_per_trial=0, seed=100 + seed))
        table = wide(ratings(load_csv(folder)), TLX)
        rejections["paper"] += kruskal_dunn(table, TLX, config).significant
        rejections["within"] += friedman_paired(table, TLX, config).significant
    assert rejections["paper"] <= 3 and rejections["within"] <= 3, rejections


def test_null_study_finds_no_pairs(null_folder):
    result = analyse(load_csv(null_folder))
    assert not result.test("within", TLX).significant
    assert result.test("paper", TLX).significant_pairs == []


def test_paper_p_values_equal_direct_calls(effect_folder):
    table = wide(ratings(load_csv(effect_folder)), "likert.precise")
    for correction in ("bonferroni", "holm", "none"):
        result = kruskal_dunn(table, "likert.precise", StatsConfig(correction=correction))
        groups = [table[c].dropna().to_numpy() for c in table.columns]
        h, p = stats.kruskal(*groups)
        assert (result.statistic, result.p_value) == (pytest.approx(h), pytest.approx(p))
        long = table.melt(var_name="condition", value_name="value").dropna()
        dunn = sp.posthoc_dunn(long, val_col="value", group_col="condition",
                               p_adjust=None if correction == "none" else correction)
        for pair in result.pairs:
            assert pair.p_value == pytest.approx(dunn.loc[pair.a, pair.b])
        assert result.correction == correction
    n = int(table.notna().sum().sum())
    assert result.effect_size["value"] == pytest.approx(h / (n - 1))


def test_within_p_values_equal_direct_calls(effect_folder):
    table = wide(ratings(load_csv(effect_folder)), TLX)
    complete = table.dropna()
    chi2, p = stats.friedmanchisquare(*(complete[c] for c in complete.columns))
    wilcoxon = friedman_paired(table, TLX, StatsConfig(paired_posthoc="wilcoxon"))
    conover = friedman_paired(table, TLX, StatsConfig(paired_posthoc="conover",
                                                      paired_correction="bonferroni"))
    for result in (wilcoxon, conover):
        assert (result.statistic, result.p_value) == (pytest.approx(chi2), pytest.approx(p))
        assert result.effect_size["value"] == pytest.approx(chi2 / (len(complete) * 3))
    raw = [stats.wilcoxon(complete[a], complete[b]).pvalue
           for a, b in combinations(complete.columns, 2)]
    holm = _holm(raw)
    for pair, expected in zip(wilcoxon.pairs, holm):
        assert pair.p_value == pytest.approx(expected)
    matrix = sp.posthoc_conover_friedman(complete, p_adjust="bonferroni")
    for pair in conover.pairs:
        assert pair.p_value == pytest.approx(matrix.loc[pair.a, pair.b])
    # matched-pairs rank-biserial: ms (more workload) against each map is strongly positive
    assert all(p.effect_size > 0.5 for p in wilcoxon.pairs if p.a == "ms")


def _holm(p: list[float]) -> list[float]:
    """Holm's step-down correction written out, to check scikit-posthocs' against."""
    order = np.argsort(p)
    m, out, running = len(p), [0.0] * len(p), 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[i]))
        out[i] = running
    return out


def test_degenerate_inputs_give_notes_not_exceptions(effect_folder):
    table = wide(ratings(load_csv(effect_folder)), TLX)
    same = table * 0 + 50
    for result in (kruskal_dunn(same, TLX, StatsConfig()), friedman_paired(same, TLX, StatsConfig())):
        assert result.p_value is None and "nothing to test" in result.note
    one = table[["ms"]]
    assert "fewer than two conditions" in kruskal_dunn(one, TLX, StatsConfig()).note
    two = friedman_paired(table[["ms", "scl"]], TLX, StatsConfig())
    assert two.test == "wilcoxon"
    assert two.p_value == pytest.approx(stats.wilcoxon(table["ms"], table["scl"]).pvalue)


@pytest.mark.parametrize("kwargs, message", [
    ({"alpha": 1.5}, "alpha must be between 0 and 1"),
    ({"correction": "tukey"}, "unknown correction 'tukey'; choose one of bonferroni"),
    ({"paired_posthoc": "nemenyi"}, "unknown paired post-hoc test 'nemenyi'"),
])
def test_bad_options_are_refused(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        StatsConfig(**kwargs)


def test_json_lists_every_test_with_its_pairs(effect_folder):
    out = analyse(load_csv(effect_folder)).to_dict()
    tests = {t["id"]: t for t in out["tests"]}
    dunn = tests["paper.kruskal_wallis.nasa_tlx"]
    assert dunn["correction"] == "none" and dunn["posthoc"] == "dunn"  # the paper names no correction
    assert {"statistic", "p_value", "significant_pairs", "pairs"} <= set(dunn)
    assert tests["within.friedman.nasa_tlx"]["correction"] == "holm"
    assert all(p["p_value"] < 0.05 for t in out["tests"] for p in t["pairs"]
               if [p["a"], p["b"]] in t["significant_pairs"])
    assert out["design"]["within_subjects"] and out["design"]["recommended_family"] == "within"


def test_dunn_is_uncorrected_by_default_with_bonferroni_and_holm_beside_it(effect_folder):
    """The paper-faithful default is Dunn without correction; every pair also carries its
    Bonferroni and Holm p-values, equal to scikit-posthocs' own, in the result and the JSON."""
    assert StatsConfig().correction == "none"
    table = wide(ratings(load_csv(effect_folder)), "likert.precise")
    result = kruskal_dunn(table, "likert.precise", StatsConfig())
    assert result.correction == "none"
    long = table.melt(var_name="condition", value_name="value").dropna()
    for correction in ("none", "bonferroni", "holm"):
        direct = sp.posthoc_dunn(long, val_col="value", group_col="condition",
                                 p_adjust=None if correction == "none" else correction)
        for pair in result.pairs:
            assert pair.p_by_correction[correction] == pytest.approx(direct.loc[pair.a, pair.b])
    for pair in result.pairs:
        ps = pair.p_by_correction
        assert pair.p_value == ps["none"] <= ps["holm"] <= ps["bonferroni"]
    as_json = result.to_dict()
    assert set(as_json["significant_pairs_by_correction"]) == {"none", "bonferroni", "holm"}
    assert as_json["significant_pairs_by_correction"]["none"] == as_json["significant_pairs"]
    assert set(as_json["pairs"][0]["p_by_correction"]) == {"none", "bonferroni", "holm"}
