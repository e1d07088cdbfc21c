"""``teleop-study pilot`` end to end: scripted participants through a whole short study against
a server it starts, leaving a complete study in the database and a summary per condition."""

from __future__ import annotations

import json

import pytest

from app import storage
from app.cli.main import main
from app.db import Database

pytestmark = pytest.mark.slow


def test_a_pilot_leaves_a_complete_study(tmp_path, capsys):
    url = f"sqlite:///{tmp_path / 'pilot.db'}"
    report = tmp_path / "pilot.json"
    assert main(["pilot", "--participants", "2", "--protocol", "short", "--database-url", url,
                 "--seed", "5", "--json", str(report)]) == 0
    out = capsys.readouterr().out
    assert "2 of 2 participants complete" in out and "condition" in out
    result = json.loads(report.read_text())
    assert set(result["conditions"]) == {"ms", "noah", "ae_loss", "scl"}
    for c in result["conditions"].values():
        assert c["trials"] == 4 and sum(c["outcomes"].values()) == 4  # 2 participants x 2 trials
    db = Database(url)
    with db.session() as s:
        for r in result["participants"]:
            assert storage.get_participant(s, participant_id=r["participant_id"]).status.value == "completed"
            trials = storage.list_trials(s, participant_id=r["participant_id"])
            assert len(trials) == 8 and all(t.status.value == "completed" for t in trials)
            assert all(storage.count_samples(s, trial_id=t.id) > 0.9 * 60 * t.duration_s for t in trials)
            answers = storage.list_questionnaires(s, participant_id=r["participant_id"])
            assert len(answers) == 8
            tlx = {a.condition_id: a.answers for a in answers if a.instrument == "nasa_tlx"}
            assert len({json.dumps(v, sort_keys=True) for v in tlx.values()}) > 1  # not all the same answers
    db.dispose()
