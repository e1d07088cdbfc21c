"""Figures and the HTML report: all four figures, significant pairs marked, one file that
opens offline."""

from __future__ import annotations

import base64
import re

import pytest

from analysis.figures_study import figure_png, study_figures, trial_paths
from analysis.measures import likert_measure
from analysis.report import build_report, write_report
from analysis.study import analyse
from analysis.tables import load_csv
from study_protocol import LIKERT


@pytest.fixture(scope="module")
def studied(effect_folder):
    tables = load_csv(effect_folder)
    return analyse(tables), tables


def _stars(ax) -> int:
    return sum(1 for t in ax.texts if set(t.get_text()) == {"*"})


def test_every_figure_is_made_and_pairs_are_marked(studied):
    analysis, tables = studied
    figures = study_figures(analysis, tables)
    assert set(figures) == {"tlx_violin", "likert", "success", "trajectories"}
    axes = figures["likert"].axes
    for ax, item in zip(axes, LIKERT.item_ids):
        assert ax.get_title() == item
        assert _stars(ax) == len(analysis.test("paper", likert_measure(item)).significant_pairs)
    paired = study_figures(analysis, None, family="within")
    assert "trajectories" not in paired
    assert _stars(paired["tlx_violin"].axes[0]) == 3  # ms against each map
    assert figure_png(figures["success"]).startswith(b"\x89PNG")


def test_trajectories_are_downsampled_test_trial_paths(studied):
    analysis, tables = studied
    paths = trial_paths(analysis, tables, every=10)
    assert set(paths) == {"ms", "noah", "ae_loss", "scl"}
    assert all(len(v) == 15 * 2 for v in paths.values())  # 15 participants x 2 test trials
    assert paths["ms"][0].shape == (3, 3)  # 30 samples, every 10th


def test_the_report_is_one_offline_file(studied, tmp_path):
    analysis, tables = studied
    paths = write_report(analysis, tables, tmp_path)
    html = paths["report"].read_text()
    assert html.startswith("<!DOCTYPE html>")
    images = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', html)
    assert len(images) == 4 and all(base64.b64decode(i).startswith(b"\x89PNG") for i in images)
    assert not re.search(r'(src|href)="(?!data:)', html)  # nothing fetched from anywhere
    assert "<script" not in html and "<link" not in html
    assert "Which test fits" in html and "Friedman" in html and "bonferroni" in html
    assert (tmp_path / "figures" / "likert.png").is_file()


def test_report_text_is_escaped(studied):
    analysis, _ = studied
    analysis.notes.append("<script>alert(1)</script>")
    try:
        html = build_report(analysis, {}, source="<b>x</b>")
    finally:
        analysis.notes.pop()
    assert "<script>" not in html and "&lt;script&gt;" in html and "&lt;b&gt;x" in html


def test_render_report_for_the_dashboard(effect_folder):
    from analysis.report import render_report

    html, analysis, figures = render_report(load_csv(effect_folder))
    assert html.count("data:image/png;base64,") == len(figures) == 4
    assert analysis.test("within", "nasa_tlx").significant


def test_the_report_says_who_used_which_mapping_and_warns_of_small_groups(studied, tmp_path):
    from analysis.report import MIN_GROUP, small_groups
    from analysis.synthetic import SyntheticStudy, write_synthetic_study

    analysis, _ = studied  # 15 participants: no warning
    html = build_report(analysis, {})
    assert small_groups(analysis) == [] and "Groups too small" not in html
    assert "Who used which mapping" in html and html.count("<td>P0") >= 15

    few = analyse(load_csv(write_synthetic_study(tmp_path, SyntheticStudy(participants=3, samples_per_trial=0,
                                                                          seed=3))))
    assert 3 < MIN_GROUP
    [line] = small_groups(few)  # every measure has the same three raters per mapping: one line
    assert line.startswith("likert.control") and "nasa_tlx" in line and "NOAH 3" in line
    html = build_report(few, {})
    assert "Groups too small for a test" in html
    order = html[html.index("Who used which mapping"):html.index("Which test fits")]
    assert order.count("<tr>") == 1 + 3 and order.count("Mode switching") == 3  # always first
