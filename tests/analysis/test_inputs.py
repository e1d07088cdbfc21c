"""Empty, partial and malformed inputs: clear messages naming file, line and column."""

from __future__ import annotations

import shutil

import pytest

from analysis.codebook import TABLES
from analysis.errors import AnalysisError, InputError, NoDataError
from analysis.figures_study import trial_paths
from analysis.study import analyse
from analysis.synthetic import SyntheticStudy, write_synthetic_study
from analysis.tables import load, load_csv
from tests.analysis.helpers import TRIAL_COLUMNS, minimal_folder, questionnaire_rows, write_csv


def _copy(folder, tmp_path):
    return shutil.copytree(folder, tmp_path / "copy")


def _edit(path, old: str, new: str, count: int = 1) -> None:
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, count))


def test_every_error_is_an_analysis_error():
    assert issubclass(InputError, AnalysisError) and issubclass(NoDataError, AnalysisError)


def test_a_missing_folder_or_file(tmp_path):
    with pytest.raises(InputError, match="there is no folder"):
        load_csv(tmp_path / "nowhere")
    with pytest.raises(InputError, match=r"has no trials.csv; an export folder holds"):
        load_csv(tmp_path)
    with pytest.raises(InputError, match="either a database URL or a CSV folder"):
        load(db="sqlite:///x.db", csv=tmp_path)


def test_empty_files_say_so(tmp_path):
    (tmp_path / "trials.csv").write_text("")
    (tmp_path / "questionnaire.csv").write_text("")
    with pytest.raises(InputError, match=r"trials.csv is empty \(not even a header line\)"):
        load_csv(tmp_path)


def test_headers_only_is_no_data(tmp_path):
    with pytest.raises(NoDataError, match="holds no participants to analyse"):
        load_csv(minimal_folder(tmp_path))


def test_no_ratings_and_no_completed_trials_is_nothing_to_analyse(tmp_path):
    trial = ["P001", "ms", 1, 1, "training", 10.0, 0, 0, 0, 0, "none"]
    folder = minimal_folder(tmp_path, [trial])
    write_csv(folder / "trials.csv", [*TRIAL_COLUMNS, "status"], [[*trial, "interrupted"]])
    with pytest.raises(NoDataError, match="no questionnaire answers and no completed trials"):
        analyse(load_csv(folder))


def test_a_missing_column_is_named(effect_folder, tmp_path):
    folder = _copy(effect_folder, tmp_path)
    _edit(folder / "trials.csv", "trial_kind,", "kind,")
    with pytest.raises(InputError, match=r"trials.csv has no column trial_kind \(it has: "
                                         r"participant_id, condition"):
        load_csv(folder)


@pytest.mark.parametrize("file, old, new, message", [
    ("trials.csv", ",training,120.0,", ",training,two minutes,",
     r"trials.csv line 2, column duration_s: 'two minutes' is not a number"),
    ("trials.csv", ",training,", ",practice,",
     r"trials.csv line 2, column trial_kind: 'practice' is not one of training, test"),
    ("trials.csv", "P001,ms,1,1,", "P001,ms,first,1,",
     r"trials.csv line 2, column position: 'first' is not a whole number"),
    ("questionnaire.csv", "nasa_tlx,mental,", "nasa_tlx,mental,1",
     r"questionnaire.csv line 2, column value: \d+ is outside the nasa_tlx scale \(0 to 100\)"),
    ("questionnaire.csv", "P001,ms,1,nasa_tlx,mental,", ",ms,1,nasa_tlx,mental,",
     r"questionnaire.csv line 2, column participant_id: empty, but a value is needed"),
    ("questionnaire.csv", "P001,ms,1,nasa_tlx,physical", "P001,ms,1,nasa_tlx,mental",
     r"questionnaire.csv line 3 repeats participant_id P001, condition ms, instrument nasa_tlx, "
     r"item mental \(first at questionnaire.csv line 2\)"),
    ("trials.csv", "P001,ms,1,1,", "P001,ms,1,1,x,",
     (rf"trials.csv line 2: {len(TABLES['trials']) + 1} cells, but the header has "
      rf"{len(TABLES['trials'])} columns")),
])
def test_malformed_cells_name_file_line_and_column(null_folder, tmp_path, file, old, new, message):
    folder = _copy(null_folder, tmp_path)
    _edit(folder / file, old, new)
    with pytest.raises(InputError, match=message):
        load_csv(folder)


def test_a_withdrawn_participant_is_left_out_with_a_note(tmp_path):
    folder = write_synthetic_study(tmp_path, SyntheticStudy(participants=6, withdrawn=1,
                                                            samples_per_trial=0))
    tables = load_csv(folder)
    assert tables.excluded == {"P007": "withdrawn"}
    assert "P007" not in set(tables.trials["participant_id"])
    result = analyse(tables)
    assert "P007" not in result.participants
    assert any("P007 withdrew" in n for n in result.notes)
    kept = analyse(load_csv(folder, include_withdrawn=True))
    assert "P007" in kept.participants and kept.excluded == {}
    # P007 rated one mapping only: out of the paired test, in Kruskal-Wallis
    assert "P007" in kept.test("within", "nasa_tlx").note
    assert kept.test("paper", "nasa_tlx").n == result.test("paper", "nasa_tlx").n + 1


def test_a_missing_questionnaire_leaves_the_participant_out_of_paired_tests(tmp_path):
    folder = write_synthetic_study(tmp_path, SyntheticStudy(
        participants=8, missing=(("P002", "scl", "likert"),), samples_per_trial=0))
    result = analyse(load_csv(folder))
    friedman = result.test("within", "likert.undo")
    assert friedman.n == 7 and "P002" in friedman.note
    assert result.test("paper", "likert.undo").n == 8 * 4 - 1
    assert result.test("within", "nasa_tlx").n == 8 and result.test("within", "nasa_tlx").note is None


def test_incomplete_tlx_and_unknown_items_are_noted(tmp_path):
    rows = questionnaire_rows("P001", "ms", 1) + questionnaire_rows("P002", "ms", 1)
    rows = [r for r in rows if not (r[0] == "P002" and r[4] == "effort")]
    rows.append(["P001", "ms", 1, "sus", "q1", 3])
    result = analyse(load_csv(minimal_folder(tmp_path, questionnaire=rows)))
    assert result.measures["nasa_tlx"]["ms"]["n"] == 1
    assert any("NASA-TLX left out where items are missing: P002 ms" in n for n in result.notes)
    assert any("sus.q1" in n for n in result.notes)


def test_malformed_samples_are_reported(effect_folder, tmp_path):
    folder = _copy(effect_folder, tmp_path)
    lines = (folder / "samples.csv").read_text().splitlines()
    (folder / "samples.csv").write_text(lines[0].replace("ee_x", "ex") + "\n" + "\n".join(lines[1:]))
    tables = load_csv(folder)
    with pytest.raises(InputError, match="samples.csv"):
        trial_paths(analyse(tables), tables)


def test_questionnaires_without_trials_and_trials_without_questionnaires(tmp_path):
    rows = [r for pid in ("P001", "P002", "P003") for c, pos in (("ms", 1), ("scl", 2))
            for r in questionnaire_rows(pid, c, pos, tlx=40 + 10 * pos + int(pid[-1]))]
    only_ratings = analyse(load_csv(minimal_folder(tmp_path / "ratings", questionnaire=rows)))
    assert only_ratings.test("within", "nasa_tlx").test == "wilcoxon"  # two mappings
    assert set(only_ratings.success) == {"ms", "scl"}
    assert only_ratings.success["ms"]["test"]["trials"] == 0
    trials = [["P001", "ms", 1, i, "test", 180.0, 0, 1, 1, 1, "full"] for i in (3, 4)]
    only_trials = analyse(load_csv(minimal_folder(tmp_path / "trials", trials)))
    assert only_trials.success["ms"]["test"]["categories"]["full"]["rate"] == 1.0
    assert only_trials.test("paper", "nasa_tlx") is None
