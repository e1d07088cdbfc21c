"""A scripted study written through app.storage, exported to CSV and analysed both ways.

Runs on a real SQLite file and a real PostgreSQL server (the ``database``
fixture): the export holds pseudonymous codes only, neutralises formula cells,
streams the samples, and ``analyze --csv`` of the export gives exactly the
results of ``analyze --db``.
"""

from __future__ import annotations

import csv
import json
import tracemalloc
import zipfile
from datetime import UTC, datetime, timedelta

import numpy as np
import pytest
from sqlalchemy import insert

from analysis.codebook import SAMPLE_VALUE_NAMES
from analysis.export import export_study, export_zip
from app import storage
from app.cli.main import main
from app.db.models import SAMPLE_VALUE_COLUMNS, TrialSample
from study_protocol import LIKERT, NASA_TLX, assign, classify_outcome, load_protocol

T0 = datetime(2026, 3, 2, 9, 0, tzinfo=UTC)
SAMPLES_PER_TRIAL = 12
EXPERIMENTER = "Dr. Experimenter Name"
FORMULA_NOTE = '=HYPERLINK("http://x.invalid","click")'


def _sample(i: int, condition_index: int) -> storage.Sample:
    s = i / SAMPLES_PER_TRIAL
    return storage.Sample(t=i / 60, stick=(0.5, -0.25), buttons=0, q=(0.0,) * 7, qd_cmd=(0.0,) * 7,
                          ee_pos=(0.4 + 0.1 * s, 0.2 * s * (condition_index + 1), 0.3),
                          ee_quat=(1.0, 0.0, 0.0, 0.0), cup_pos=(0.5, 0.1, 0.05),
                          cup_quat=(1.0, 0.0, 0.0, 0.0), flags=0)


def scripted_study(database, participants: int = 6, seed: int = 0) -> dict:
    """A short study of the default protocol, written as the server would write it.

    P003 withdraws after their first condition; P004 never answers the Likert
    survey of their last condition; P002's first test trial is interrupted and
    repeated; one outcome is overridden with a formula-like note; the sixth
    participant's code starts with '=' (neutralised in the CSV, restored on reading).
    """
    protocol = load_protocol("default")
    rng = np.random.default_rng(seed)
    facts: dict = {"samples": 0, "withdrawn": "P003"}
    writer = storage.SampleWriter(database, flush_interval_s=0.05)
    with database.session() as session:
        study = storage.create_study(session, name="roundtrip", protocol_name="default",
                                     protocol_yaml="name: default\n")
        at = T0
        for k in range(participants):
            a = assign(protocol, k)
            plan = storage.ConditionPlan(condition_order=a.order, method=a.method,
                                         latin_square_row=a.row)
            code = "=P006" if k == 5 else None
            participant, _token = storage.enrol_participant(session, study_id=study.id, plan=plan,
                                                            code=code)
            for run in participant.condition_runs:
                if participant.code == "P003" and run.position > 1:
                    storage.withdraw(session, participant_id=participant.id, at=at,
                                     reason="felt unwell")
                    break
                for index, spec in enumerate(protocol.trials, start=1):
                    attempts = 2 if (participant.code == "P002" and index == 3
                                     and run.position == 1) else 1
                    for attempt in range(1, attempts + 1):
                        trial = storage.start_trial(
                            session, condition_run_id=run.id, step_id=f"c{run.position}.trial{index}",
                            trial_index=index, kind=spec.kind, started_at=at)
                        for i in range(SAMPLES_PER_TRIAL):
                            writer.append(trial.id, _sample(i, a.order.index(run.condition_id)))
                        if participant.code != facts["withdrawn"]:
                            facts["samples"] += SAMPLES_PER_TRIAL
                        at += timedelta(seconds=spec.duration_s)
                        if attempt < attempts:
                            storage.mark_interrupted_trials(session, at=at)
                            continue
                        p = 0.4 if run.condition_id == "ms" else 0.75
                        grab, pour, dispose = (bool(rng.random() < p) for _ in range(3))
                        pour, dispose = pour and grab, dispose and grab
                        storage.finish_trial(
                            session, trial_id=trial.id, ended_at=at,
                            resets=int(rng.integers(0, 3)), gripper_toggles=2,
                            grab_s=20.0 if grab else None, pour_s=50.0 if pour else None,
                            dispose_s=80.0 if dispose else None,
                            outcome=classify_outcome(grab, pour, dispose))
                        if participant.code == "P001" and run.position == 2 and index == 4:
                            storage.override_outcome(session, trial_id=trial.id, outcome="full",
                                                     by=EXPERIMENTER, note=FORMULA_NOTE, at=at)
                            facts["overridden"] = (run.condition_id, index)
                storage.add_event(session, participant_id=participant.id, kind="reset",
                                  payload={"source": "button", "client": "10.0.0.7"}, time=at)
                shift = 25 if run.condition_id == "ms" else 0
                tlx = {i: int(np.clip(5 * round((40 + shift + rng.normal(0, 8)) / 5), 0, 100))
                       for i in NASA_TLX.item_ids}
                storage.save_questionnaire(session, participant_id=participant.id,
                                           condition_id=run.condition_id, instrument="nasa_tlx",
                                           answers=tlx)
                if not (participant.code == "P004" and run.position == 4):
                    likert = {i: int(np.clip(round(5 - shift / 12 + rng.normal(0, 0.7)), 1, 7))
                              for i in LIKERT.item_ids}
                    storage.save_questionnaire(session, participant_id=participant.id,
                                               condition_id=run.condition_id, instrument="likert",
                                               answers=likert)
                storage.finish_condition(session, condition_run_id=run.id, at=at)
    writer.close()
    return facts


def _url(database) -> str:
    return database.url.render_as_string(hide_password=False)


def _rows(path) -> list[dict]:
    with path.open(newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def test_the_export_round_trips_into_the_same_analysis(database, tmp_path, capsys):
    facts = scripted_study(database)
    url, export = _url(database), tmp_path / "export"
    assert main(["export", "--db", url, "--out", str(export), "--no-progress",
                 "--json", str(tmp_path / "export.json")]) == 0
    assert json.loads((tmp_path / "export.json").read_text())["rows"]["samples"] == facts["samples"]
    assert main(["analyze", "--db", url, "--out", str(tmp_path / "db"),
                 "--json", str(tmp_path / "db.json")]) == 0
    assert main(["analyze", "--csv", str(export), "--out", str(tmp_path / "csv"),
                 "--json", str(tmp_path / "csv.json")]) == 0
    from_db = json.loads((tmp_path / "db.json").read_text())
    from_csv = json.loads((tmp_path / "csv.json").read_text())
    for result in (from_db, from_csv):
        result.pop("source"), result.pop("report")
    assert from_csv == from_db
    # the analysis saw what the study did
    assert from_db["participants"]["excluded"] == {"P003": "withdrawn"}
    assert "=P006" in from_db["participants"]["analysed"]
    tests = {t["id"]: t for t in from_db["tests"]}
    friedman = tests["within.friedman.likert.intuitive"]
    assert friedman["n"] == 4 and "P004" in friedman["note"]  # P004's missing survey
    assert tests["paper.kruskal_wallis.likert.intuitive"]["n"] == 5 * 4 - 1
    assert tests["within.friedman.nasa_tlx"]["n"] == 5
    assert any("interrupted" in note for note in from_db["notes"])
    assert (tmp_path / "csv" / "report.html").is_file()
    assert 'id="figure-trajectories"' in (tmp_path / "csv" / "report.html").read_text()


def test_the_export_holds_codes_only_and_neutralises_formulas(database, tmp_path):
    facts = scripted_study(database)
    summary = export_study(_url(database), tmp_path, progress=False)
    assert summary.study == "roundtrip"
    text = "".join((tmp_path / f"{n}.csv").read_text() for n in
                   ("participants", "trials", "questionnaire", "events", "samples"))
    assert EXPERIMENTER not in text and "10.0.0.7" not in text  # no names, no addresses
    participants = {r["participant_id"]: r for r in _rows(tmp_path / "participants.csv")}
    assert set(participants) == {"P001", "P002", "P003", "P004", "P005", "'=P006"}
    assert participants["P003"]["status"] == "withdrawn" and participants["P003"]["withdrawn_at"]
    trials = _rows(tmp_path / "trials.csv")
    assert "P003" not in {r["participant_id"] for r in trials}  # withdrawn: data left out
    condition, index = facts["overridden"]
    [overridden] = [r for r in trials if r["participant_id"] == "P001" and r["condition"] ==
                    condition and r["trial_index"] == str(index)]
    assert overridden["outcome"] == "full" and overridden["outcome_overridden"] == "1"
    assert overridden["override_note"] == "'" + FORMULA_NOTE  # shown, never run
    statuses = [r["status"] for r in trials if r["participant_id"] == "P002"]
    assert statuses.count("interrupted") == 1 and statuses.count("completed") == 16
    assert list(trials[0])[:11] == ["participant_id", "condition", "position", "trial_index",
                                    "trial_kind", "duration_s", "resets", "grab", "pour",
                                    "dispose", "outcome"]
    questionnaire = _rows(tmp_path / "questionnaire.csv")
    assert list(questionnaire[0]) == ["participant_id", "condition", "position", "instrument",
                                      "item", "value", "withdrawn"]
    assert len(questionnaire) == 5 * 4 * (6 + 5) - 5
    samples = _rows(tmp_path / "samples.csv")
    assert len(samples) == facts["samples"]
    assert float(samples[0]["stick_y"]) == -0.25  # a negative number stays a number
    codebook = _rows(tmp_path / "codebook.csv")
    documented = {(r["file"], r["column"]) for r in codebook}
    for name in ("participants", "trials", "questionnaire", "events", "samples"):
        with (tmp_path / f"{name}.csv").open() as fh:
            header = next(csv.reader(fh))
        assert {(f"{name}.csv", c) for c in header} <= documented
    assert all(r["type"] and r["meaning"] for r in codebook)


def test_the_codebook_knows_every_sample_column_of_the_database():
    assert SAMPLE_VALUE_NAMES == SAMPLE_VALUE_COLUMNS


def test_export_zip_holds_the_files(database, tmp_path):
    scripted_study(database, participants=2)
    path = export_zip(_url(database))
    try:
        with zipfile.ZipFile(path) as archive:
            assert sorted(archive.namelist()) == sorted(
                f"{n}.csv" for n in ("participants", "trials", "questionnaire", "events",
                                     "samples", "codebook"))
            assert archive.read("participants.csv").decode().startswith("participant_id,")
    finally:
        path.unlink()


@pytest.mark.slow
def test_the_samples_stream_to_disk(database, tmp_path):
    """Exporting 60k samples holds far less memory than the samples themselves would take."""
    scripted_study(database, participants=1)
    with database.session() as session:
        trial_id = storage.study_trials(session, study_id=1)[0].id
    rows = 60_000
    values = dict.fromkeys(SAMPLE_VALUE_COLUMNS, 0.5) | {"buttons": 0, "flags": 0}
    with database.engine.begin() as connection:
        for start in range(SAMPLES_PER_TRIAL, rows, 10_000):
            connection.execute(insert(TrialSample.__table__), [
                {"trial_id": trial_id, "seq": s, **values, "t": s / 60}
                for s in range(start, min(rows, start + 10_000))])
    tracemalloc.start()
    try:
        summary = export_study(_url(database), tmp_path, progress=False, batch_size=2000)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert summary.rows["samples"] >= rows
    # 60k rows of 39 cells as Python objects would take well over 100 MB
    assert peak < 25e6, f"peak {peak / 1e6:.1f} MB"


def test_unreadable_databases_give_clear_messages(tmp_path, capsys):
    assert main(["analyze", "--db", f"sqlite:///{tmp_path / 'missing.db'}",
                 "--out", str(tmp_path / "out")]) == 2
    assert "teleop-study analyze: error: there is no SQLite database file" in capsys.readouterr().err
    (tmp_path / "other.db").write_bytes(b"")
    assert main(["export", "--db", f"sqlite:///{tmp_path / 'other.db'}",
                 "--out", str(tmp_path / "x")]) == 2
    assert "is not a teleop-study database" in capsys.readouterr().err
    assert main(["export", "--db", "mysql://u@h/db", "--out", str(tmp_path / "x")]) == 2
    assert "expected sqlite:///FILE" in capsys.readouterr().err


def test_a_database_with_two_studies_needs_a_name(database, tmp_path, capsys):
    scripted_study(database, participants=2)
    with database.session() as session:
        storage.create_study(session, name="second", protocol_name="default",
                             protocol_yaml="name: default\n")
    assert main(["analyze", "--db", _url(database), "--out", str(tmp_path)]) == 2
    assert "holds 2 studies (roundtrip, second); choose one with --study" in capsys.readouterr().err
    assert main(["analyze", "--db", _url(database), "--study", "second", "--out", str(tmp_path)]) == 2
    assert "holds no participants" in capsys.readouterr().err
    assert main(["analyze", "--db", _url(database), "--study", "roundtrip",
                 "--out", str(tmp_path)]) == 0
