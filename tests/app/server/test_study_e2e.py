"""A whole short study through HTTP and WebSocket against a real server, checked in the database."""

from __future__ import annotations

import csv
import io
import re
import zipfile

import pytest

from app import storage
from app.db import Database
from app.pilot.participant import ScriptedParticipant

pytestmark = pytest.mark.slow

#: what a participant must never be shown: condition ids, variant ids and names, map folders
REVEALING = re.compile(r"\b(noah|noah_loss|ae|ae_loss|scl|NOAH|AE \(Loss\)|SCL|autoencoder|hypernetwork)\b"
                       r"|maps/", re.IGNORECASE)


def enrol(server) -> tuple[dict, str]:
    admin = server.admin()
    study = admin.get("/api/admin/studies").json()[0]
    r = admin.post(f"/api/admin/studies/{study['id']}/participants", json={})
    admin.close()
    assert r.status_code == 201, r.text
    body = r.json()
    assert body["link"].endswith(f"/p/{body['token']}") and len(body["token"]) >= 40
    return body, body["token"]


def test_a_whole_short_study(server):
    enrolled, token = enrol(server)
    p = ScriptedParticipant(server.url, token)
    final = p.run()
    p.close()
    assert final["status"] == "complete" and final["step"] is None

    # the blinding audit over everything the participant received
    for body in p.received:
        assert not REVEALING.search(str(body)), body
    statuses = [m for m in p.received if isinstance(m, dict) and m.get("type") == "status"]
    assert statuses and any(s["running"] for s in statuses)

    db = Database(server.database_url)
    with db.session() as s:
        part = storage.get_participant(s, participant_id=enrolled["id"])
        assert part.status.value == "completed"
        runs = storage.condition_runs(s, participant_id=part.id)
        assert [r.condition_id for r in runs] == enrolled["condition_order"]
        assert all(r.started_at and r.finished_at for r in runs)
        trials = storage.list_trials(s, participant_id=part.id)
        assert len(trials) == 2 * len(runs)  # one training and one test trial per condition
        assert all(t.status.value == "completed" and t.attempt == 1 for t in trials)
        for t in trials:
            n = storage.count_samples(s, trial_id=t.id)
            assert 0.9 * 60 * t.duration_s <= n <= 60 * t.duration_s + 5, (t.step_id, n, t.duration_s)
            assert t.outcome is not None
        answers = storage.list_questionnaires(s, participant_id=part.id)
        assert sorted((a.condition_id, a.instrument) for a in answers) == sorted(
            (c, i) for c in enrolled["condition_order"] for i in ("nasa_tlx", "likert"))
        kinds = {e.kind for e in storage.list_events(s, participant_id=part.id)}
        assert {"session", "trial_start", "trial_end"} <= kinds
        # the stick moved the robot: the end effector travelled in every trial
        for t in trials:
            rows = list(storage.iter_samples(s, trial_ids=[t.id]))
            first, last = rows[0], rows[-1]
            moved = sum((last[f"ee_{a}"] - first[f"ee_{a}"]) ** 2 for a in "xyz") ** 0.5
            assert moved > 0.01, (t.step_id, moved)
        expected = {(t.condition_run.condition_id, t.trial_index, t.kind.value, t.outcome.value) for t in trials}
    db.dispose()

    # the experimenter downloads the export: it holds what the participant did
    admin = server.admin()
    study = admin.get("/api/admin/studies").json()[0]
    r = admin.get(f"/api/admin/data/studies/{study['id']}/export.zip")
    assert r.status_code == 200 and r.headers["content-type"] == "application/zip"
    with zipfile.ZipFile(io.BytesIO(r.content)) as z:
        names = {n.split("/")[-1] for n in z.namelist()}
        assert {"participants.csv", "trials.csv", "questionnaire.csv", "events.csv", "samples.csv",
                "codebook.csv"} <= names
        trials_csv = next(n for n in z.namelist() if n.endswith("trials.csv"))
        rows = list(csv.DictReader(io.TextIOWrapper(z.open(trials_csv), encoding="utf-8")))
    assert {r["participant_id"] for r in rows} == {enrolled["code"]}
    assert {(r["condition"], int(r["trial_index"]), r["trial_kind"], r["outcome"]) for r in rows} == expected
    report = admin.get(f"/api/admin/data/studies/{study['id']}/report")
    assert report.status_code in (200, 422), report.text
    if report.status_code == 422:  # one participant: too few for the tests, and it says so
        assert "no report yet" in report.json()["detail"]
    admin.close()
