"""``teleop-study analyze`` and ``export`` as a user runs them: results, and errors that are
one line (``teleop-study analyze: error: ...``, exit status 2), never a traceback."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from analysis.synthetic import PAPER_LIKE, write_synthetic_study
from app.cli.main import main


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return write_synthetic_study(tmp_path_factory.mktemp("study"), PAPER_LIKE)


def test_help_lists_the_commands():
    out = subprocess.run([sys.executable, "-m", "app.cli.main", "--help"], capture_output=True,
                         text=True)
    assert out.returncode == 0 and "analyze" in out.stdout and "export" in out.stdout
    for command in ("analyze", "export"):
        helped = subprocess.run([sys.executable, "-m", "app.cli.main", command, "--help"],
                                capture_output=True, text=True)
        assert helped.returncode == 0 and "--out" in helped.stdout



def test_analyze_defaults_to_dunn_without_correction_and_says_why(folder, tmp_path):
    """The paper names no correction for Dunn's test: the help says so, the default is none,
    and the report and JSON give the Bonferroni and Holm pairs beside it."""
    helped = subprocess.run([sys.executable, "-m", "app.cli.main", "analyze", "--help"],
                            capture_output=True, text=True)
    assert "default none: the paper names no correction" in " ".join(helped.stdout.split())
    out = tmp_path / "report"
    assert main(["analyze", "--csv", str(folder), "--out", str(out), "--json", str(tmp_path / "r.json")]) == 0
    result = json.loads((tmp_path / "r.json").read_text())
    assert result["config"]["dunn_correction"] == "none"
    dunn = next(t for t in result["tests"] if t["id"] == "paper.kruskal_wallis.nasa_tlx")
    assert dunn["correction"] == "none"
    assert set(dunn["significant_pairs_by_correction"]) == {"none", "bonferroni", "holm"}
    html = (out / "report.html").read_text()
    for label in ("uncorrected", "bonferroni", "holm"):
        assert f"Dunn pairs p &lt; 0.05, {label}" in html


def test_analyze_a_csv_folder(folder, tmp_path, capsys):
    out = tmp_path / "report"
    assert main(["analyze", "--csv", str(folder), "--out", str(out), "--json",
                 str(tmp_path / "r.json"), "--correction", "holm", "--paired-posthoc", "conover"]) == 0
    printed = capsys.readouterr().out
    assert "15 participants" in printed and "nasa_tlx" in printed and "report:" in printed
    result = json.loads((tmp_path / "r.json").read_text())
    assert result["config"] == {"alpha": 0.05, "dunn_correction": "holm",
                                "paired_posthoc": "conover", "paired_correction": "holm"}
    ids = {t["id"] for t in result["tests"]}
    assert {"paper.kruskal_wallis.nasa_tlx", "within.friedman.likert.undo"} <= ids
    assert (out / "report.html").is_file() and (out / "figures" / "success.png").is_file()


def test_a_malformed_folder_is_one_line_and_status_2(folder, tmp_path):
    bad = tmp_path / "bad"
    bad.mkdir()
    for name in ("trials", "questionnaire"):
        (bad / f"{name}.csv").write_text((folder / f"{name}.csv").read_text())
    text = (bad / "questionnaire.csv").read_text().splitlines()
    value = text[0].split(",").index("value")  # the cells here hold no commas
    cells = text[3].split(",")
    cells[value] = "lots"
    text[3] = ",".join(cells)
    (bad / "questionnaire.csv").write_text("\n".join(text) + "\n")
    done = subprocess.run([sys.executable, "-m", "app.cli.main", "analyze", "--csv", str(bad),
                           "--out", str(tmp_path / "o")], capture_output=True, text=True)
    assert done.returncode == 2
    assert done.stderr.strip() == ("teleop-study analyze: error: questionnaire.csv line 4, "
                                   "column value: 'lots' is not a number")


@pytest.mark.parametrize("argv, message", [
    (["analyze", "--csv", "{tmp}/nowhere", "--out", "{tmp}/o"], "there is no folder"),
    (["analyze", "--csv", "{tmp}", "--out", "{tmp}/o"], "has no trials.csv"),
    (["export", "--db", "sqlite:///{tmp}/none.db", "--out", "{tmp}/o"],
     "there is no SQLite database file"),
    (["analyze", "--csv", "{tmp}", "--out", "{tmp}/o", "--alpha", "2"], "alpha must be between"),
])
def test_errors_are_messages(tmp_path, capsys, argv, message):
    assert main([a.replace("{tmp}", str(tmp_path)) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"teleop-study {argv[0]}: error: ") and message in err


def test_an_unknown_option_value_is_refused_by_the_parser(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["analyze", "--csv", str(tmp_path), "--out", str(tmp_path), "--correction", "tukey"])
    assert exit_.value.code == 2 and "invalid choice: 'tukey'" in capsys.readouterr().err
