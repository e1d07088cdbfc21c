"""The complete export: withdrawn participants' rows kept and marked on request, the withdrawal
reason, each trial's end time and mode switches, and a codebook that decodes every bit.

Runs on a real SQLite file and a real PostgreSQL server (the ``database`` fixture), with the
scripted study of ``test_export_roundtrip`` (P003 withdraws after their first condition,
"felt unwell").
"""

from __future__ import annotations

import csv
from datetime import UTC, datetime, timedelta

from analysis.export import export_study
from app import storage
from app.cli.main import main
from tests.app.test_export_roundtrip import _rows, _url, scripted_study

DATA_FILES = ("trials", "questionnaire", "events", "samples")
MODE_PRESSES = 3  # mode switches logged in P001's first trial


def _add_mode_switches(database) -> dict:
    """Log MODE_PRESSES mode switches in P001's first trial as the live loop does (one
    ``mode`` event each), and set the samples' mode bit in two samples only (two presses
    fell in one step); returns the trial's key and its end time."""
    with database.session() as session:
        trial = next(t for t in storage.study_trials(session, study_id=1)
                     if t.condition_run.participant.code == "P001")
        participant_id = trial.condition_run.participant_id
        for n in range(MODE_PRESSES):
            storage.add_event(session, participant_id=participant_id, kind="mode", trial_id=trial.id,
                              payload={"t": 1.0 + n, "mode": "rotate" if n % 2 == 0 else "translate"},
                              time=trial.started_at + timedelta(seconds=1 + n))
        with database.engine.begin() as connection:
            from typing import cast

            from sqlalchemy import Table, update

            from app.db.models import TrialSample

            table = cast(Table, TrialSample.__table__)  # SQLAlchemy types it as any FromClause
            connection.execute(update(table).where((table.c.trial_id == trial.id)
                                                   & table.c.seq.in_([2, 5])).values(buttons=4))
        return {"key": ("P001", trial.condition_run.condition_id, str(trial.trial_index), "1"),
                "ended_at": trial.ended_at, "started_at": trial.started_at}


def _by_code(rows: list[dict]) -> dict[str, list[dict]]:
    out: dict[str, list[dict]] = {}
    for r in rows:
        out.setdefault(r["participant_id"], []).append(r)
    return out


def test_withdrawn_participants_rows_are_kept_and_marked_only_when_asked(database, tmp_path):
    scripted_study(database)
    without, with_ = tmp_path / "without", tmp_path / "with"
    assert main(["export", "--db", _url(database), "--out", str(without), "--no-progress"]) == 0
    assert main(["export", "--db", _url(database), "--out", str(with_), "--no-progress",
                 "--include-withdrawn"]) == 0
    for name in DATA_FILES:
        plain = _by_code(_rows(without / f"{name}.csv"))
        full = _by_code(_rows(with_ / f"{name}.csv"))
        assert "P003" not in plain, name  # left out by default
        assert full["P003"], name  # kept on request ...
        assert {r["withdrawn"] for r in full["P003"]} == {"1"}, name  # ... and marked
        for code, rows in full.items():
            if code != "P003":
                assert {r["withdrawn"] for r in rows} == {"0"}, (name, code)
                assert rows == plain[code], (name, code)  # the others' rows are the same
        with (with_ / f"{name}.csv").open() as fh:
            assert next(csv.reader(fh))[-1] == "withdrawn", name  # a new column goes at the end
    # what P003 did before withdrawing: their first condition's trials, answers and samples
    trials = _by_code(_rows(with_ / "trials.csv"))["P003"]
    assert {r["position"] for r in trials} == {"1"} and len(trials) == 4
    assert {r["instrument"] for r in _by_code(_rows(with_ / "questionnaire.csv"))["P003"]} \
        == {"nasa_tlx", "likert"}
    assert "withdrawn" in {r["kind"] for r in _by_code(_rows(with_ / "events.csv"))["P003"]}


def test_participants_csv_says_why_a_participant_withdrew(database, tmp_path):
    scripted_study(database)
    export_study(_url(database), tmp_path, progress=False)
    participants = {r["participant_id"]: r for r in _rows(tmp_path / "participants.csv")}
    assert list(participants["P001"])[-1] == "withdrawal_reason"
    assert participants["P003"]["withdrawal_reason"] == "felt unwell"
    assert participants["P001"]["withdrawal_reason"] == ""


def test_an_experimenters_name_in_an_old_withdrawal_reason_is_left_out(database, tmp_path):
    """Before, a withdrawal from the dashboard without a reason was logged as "withdrawn by
    <user name>"; the export says "withdrawn by the experimenter" (names are left out)."""
    scripted_study(database, participants=2)
    with database.session() as session:
        storage.create_admin(session, username="jsmith", password="a long password 123")
        p = storage.list_participants(session, study_id=1)[0]
        storage.withdraw(session, participant_id=p.id, reason="withdrawn by jsmith")
    export_study(_url(database), tmp_path, progress=False, include_withdrawn=True)
    participants = {r["participant_id"]: r for r in _rows(tmp_path / "participants.csv")}
    assert participants["P001"]["withdrawal_reason"] == "withdrawn by the experimenter"
    text = "".join((tmp_path / f"{n}.csv").read_text() for n in ("participants", "events"))
    assert "jsmith" not in text


def test_trials_csv_has_the_end_time_and_the_mode_switches(database, tmp_path):
    scripted_study(database, participants=2)
    known = _add_mode_switches(database)
    export_study(_url(database), tmp_path, progress=False)
    trials = _rows(tmp_path / "trials.csv")
    assert list(trials[0])[-3:] == ["ended_at", "mode_switches", "withdrawn"]
    [trial] = [r for r in trials if (r["participant_id"], r["condition"], r["trial_index"],
                                     r["attempt"]) == known["key"]]
    # three presses, though the samples' mode bit is set in two samples only
    assert trial["mode_switches"] == str(MODE_PRESSES)
    stored = known["ended_at"]
    stored = stored if stored.tzinfo else stored.replace(tzinfo=UTC)  # SQLite keeps UTC, naive
    assert datetime.fromisoformat(trial["ended_at"]) == stored
    assert datetime.fromisoformat(trial["ended_at"]) > datetime.fromisoformat(trial["started_at"])
    others = [r for r in trials if r is not trial]
    assert {r["mode_switches"] for r in others} == {"0"}
    assert all(r["ended_at"] for r in trials)  # every scripted trial ended
    samples = [r for r in _rows(tmp_path / "samples.csv") if r["participant_id"] == "P001"
               and r["buttons"] == "4"]
    assert len(samples) == 2


def test_the_codebook_decodes_every_bit_of_buttons_and_flags(tmp_path):
    from analysis.codebook import write_codebook
    from app.live.input import BUTTON_BITS
    from app.live.sinks import FLAG_GRIPPER_CLOSED, FLAG_RESETTING, FLAG_STALE_INPUT

    codebook = {(r["file"], r["column"]): r["meaning"] for r in _rows(write_codebook(tmp_path))}
    buttons, flags = codebook[("samples.csv", "buttons")], codebook[("samples.csv", "flags")]
    for name, bit in BUTTON_BITS.items():
        assert f"bit{bit.bit_length() - 1} ({bit}) {name}" in buttons
    for words, bit in (("moving back to its start pose", FLAG_RESETTING),
                       ("gripper is commanded closed", FLAG_GRIPPER_CLOSED), ("input was stale", FLAG_STALE_INPUT)):
        assert f"bit{bit.bit_length() - 1} ({bit})" in flags and words in flags
    assert "no other bit is used" in buttons and "no other bit is used" in flags
    assert codebook[("trials.csv", "mode_switches")] and codebook[("participants.csv",
                                                                  "withdrawal_reason")]
