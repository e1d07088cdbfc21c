"""The tidy CSV format: formula cells neutralised (OWASP), csv-module quoting, one text form
per value, the codebook, and the synthetic folder written in it."""

from __future__ import annotations

import csv
from datetime import UTC, datetime, timedelta, timezone

import pytest

from analysis.codebook import TABLES, names, write_codebook
from analysis.csv_cells import TidyWriter, format_cell, neutralise, restore
from analysis.parsing import read_csv_cells


@pytest.mark.parametrize("text", ["=1+1", "+SUM(A1)", "-2+3", "@cmd", "\tx", "\rx",
                                  '=HYPERLINK("http://x","y")'])
def test_formula_cells_get_a_leading_quote_and_come_back(text):
    assert neutralise(text) == "'" + text
    assert restore(neutralise(text)) == text


@pytest.mark.parametrize("text", ["P001", "ms", "a=b", "'quoted", "", "note: -1 is fine"])
def test_other_text_is_left_alone(text):
    assert neutralise(text) == text and restore(text) == text


def test_cells_have_one_text_form():
    assert format_cell(None) == "" and format_cell(True) == "1" and format_cell(False) == "0"
    assert format_cell(-0.25) == "-0.25"  # a negative number is a number, not a formula
    assert float(format_cell(0.1 + 0.2)) == 0.1 + 0.2  # floats read back exactly
    assert format_cell(float("nan")) == ""
    assert format_cell(7) == "7" and format_cell("=x") == "'=x"
    local = datetime(2026, 5, 4, 12, 0, tzinfo=timezone(timedelta(hours=2)))
    assert format_cell(local) == "2026-05-04T10:00:00+00:00"
    assert format_cell(datetime(2026, 5, 4, 10, 0)) == "2026-05-04T10:00:00+00:00"  # naive = UTC
    assert format_cell(datetime(2026, 5, 4, 10, 0, tzinfo=UTC)) == "2026-05-04T10:00:00+00:00"


def test_the_writer_quotes_with_the_csv_module_and_appears_only_when_done(tmp_path):
    path = tmp_path / "t.csv"
    note = 'says "hi", then\na new line, then =2+2'
    with TidyWriter(path, ["participant_id", "override_note", "value"]) as writer:
        writer.write({"participant_id": "P001", "override_note": note, "value": -1.5})
        writer.write({"participant_id": "@P002"})
        assert not path.exists()  # still NAME.partial
    header, rows, lines = read_csv_cells(path)
    assert header == ["participant_id", "override_note", "value"]
    assert rows == [["P001", note, "-1.5"], ["'@P002", "", ""]]
    assert lines == [3, 4]  # the quoted newline spans a line
    with pytest.raises(RuntimeError):
        with TidyWriter(tmp_path / "broken.csv", ["a"]) as writer:
            writer.write({"a": 1})
            raise RuntimeError("export failed")
    assert not (tmp_path / "broken.csv").exists() and not (tmp_path / "broken.csv.partial").exists()


def test_the_codebook_documents_every_column_with_type_and_meaning(tmp_path):
    path = write_codebook(tmp_path)
    with path.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["file", "column", "type", "unit", "meaning"]
    for name, columns in TABLES.items():
        assert [r["column"] for r in rows if r["file"] == f"{name}.csv"] == names(columns)
    assert {r["type"] for r in rows} <= {"string", "integer", "number", "boolean", "datetime",
                                         "json"}
    units = {(r["file"], r["column"]): r["unit"] for r in rows}
    assert units[("trials.csv", "duration_s")] == "s" and units[("samples.csv", "q3")] == "rad"
    assert units[("samples.csv", "qd_cmd1")] == "rad/s" and units[("samples.csv", "ee_x")] == "m"


def test_the_contract_columns_come_first():
    assert names(TABLES["trials"])[:11] == [
        "participant_id", "condition", "position", "trial_index", "trial_kind", "duration_s",
        "resets", "grab", "pour", "dispose", "outcome"]
    assert names(TABLES["questionnaire"]) == [
        "participant_id", "condition", "position", "instrument", "item", "value", "withdrawn"]


def test_new_columns_come_at_the_end():
    """The contract extends, never renames: the columns added since are the last ones."""
    assert names(TABLES["participants"])[-1] == "withdrawal_reason"
    assert names(TABLES["trials"])[-5:] == ["paused_s", "waited_s", "ended_at", "mode_switches",
                                            "withdrawn"]
    for name in ("questionnaire", "events", "samples"):
        assert names(TABLES[name])[-1] == "withdrawn", name


def test_the_synthetic_folder_has_every_file(effect_folder):
    for name in (*TABLES, "codebook"):
        assert (effect_folder / f"{name}.csv").is_file(), name
    header, rows, _ = read_csv_cells(effect_folder / "trials.csv")
    assert header == names(TABLES["trials"]) and len(rows) == 15 * 4 * 4
