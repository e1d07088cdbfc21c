"""Trials: start, finish, attempts, interruption at restart, outcome overrides."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

import pytest

from app import storage
from app.db import Database

T0 = datetime(2026, 5, 4, 10, 0, tzinfo=UTC)


def _start(session, participant, *, position=1, step="c1.trial1", index=1, kind="training",
           at=T0):
    run = participant.condition_runs[position - 1]
    return storage.start_trial(session, condition_run_id=run.id, step_id=step, trial_index=index,
                               kind=kind, started_at=at)


def test_a_trial_is_started_and_finished_with_its_measures(session, participant):
    trial = _start(session, participant)
    assert trial.status is storage.TrialStatus.running and trial.attempt == 1
    storage.finish_trial(session, trial_id=trial.id, ended_at=T0 + timedelta(seconds=95.5),
                         resets=2, gripper_toggles=5, grab_s=20.0, pour_s=61.25, dispose_s=None,
                         outcome="no_pour")
    session.expire_all()
    stored = storage.get_trial(session, trial_id=trial.id)
    assert stored.status is storage.TrialStatus.completed
    assert stored.duration_s == pytest.approx(95.5)
    assert (stored.resets, stored.gripper_toggles) == (2, 5)
    assert (stored.grab_s, stored.pour_s, stored.dispose_s) == (20.0, 61.25, None)
    assert stored.outcome is storage.Outcome.no_pour
    assert stored.final_outcome is storage.Outcome.no_pour
    assert stored.kind is storage.TrialKind.training and stored.step_id == "c1.trial1"


def test_times_come_back_timezone_aware_in_utc(database, participant):
    from zoneinfo import ZoneInfo

    with database.session() as session:
        local = datetime(2026, 5, 4, 12, 0, tzinfo=ZoneInfo("Europe/Vienna"))
        trial = _start(session, participant, at=local)
    with database.session() as fresh:
        stored = storage.get_trial(fresh, trial_id=trial.id)
        assert stored.started_at.utcoffset() == timedelta(0)
        assert stored.started_at == local
        assert stored.started_at.hour == 10


def test_one_running_trial_per_participant(session, participant):
    trial = _start(session, participant)
    with pytest.raises(storage.TrialStateError, match=rf"trial {trial.id} \(c1.trial1\) running"):
        _start(session, participant, step="c1.trial2", index=2)


def test_a_trial_finishes_once(session, participant):
    trial = _start(session, participant)
    storage.finish_trial(session, trial_id=trial.id, ended_at=T0 + timedelta(seconds=1))
    with pytest.raises(storage.TrialStateError, match="is completed, not running"):
        storage.finish_trial(session, trial_id=trial.id, ended_at=T0 + timedelta(seconds=2))


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"status": "running"}, "a trial finishes as one of"),
    ({"status": "paused"}, "'paused' is not one of"),
    ({"outcome": "great"}, "outcome 'great' is not one of"),
    ({"resets": -1}, "resets must be a non-negative integer"),
    ({"grab_s": float("nan")}, "grab_s must be a finite number"),
    ({"ended_at": T0 - timedelta(seconds=1)}, "before its start"),
])
def test_bad_finishes_are_refused_and_leave_the_trial_running(session, participant, kwargs,
                                                              message):
    trial = _start(session, participant)
    args = {"ended_at": T0 + timedelta(seconds=10), **kwargs}
    with pytest.raises(storage.InvalidValueError, match=message):
        storage.finish_trial(session, trial_id=trial.id, **args)
    session.expire_all()
    assert storage.get_trial(session, trial_id=trial.id).status is storage.TrialStatus.running


def test_bad_starts_are_refused(session, participant):
    with pytest.raises(storage.InvalidValueError, match="trial kind 'warmup' is not one of"):
        _start(session, participant, kind="warmup")
    with pytest.raises(storage.NotFoundError, match="no condition run with id 9999"):
        storage.start_trial(session, condition_run_id=9999, step_id="c1.trial1", trial_index=1,
                            kind="test")


def test_server_restart_interrupts_running_trials_and_a_repeat_is_attempt_two(database, study,
                                                                            plan):
    with database.session() as session:
        a, _ = storage.enrol_participant(session, study_id=study.id, plan=plan)
        b, _ = storage.enrol_participant(session, study_id=study.id, plan=plan)
        done = _start(session, a, step="c1.trial1")
        storage.finish_trial(session, trial_id=done.id, ended_at=T0 + timedelta(seconds=5))
        left_a = _start(session, a, step="c1.trial2", index=2, at=T0 + timedelta(seconds=10))
        left_b = _start(session, b, position=2, step="c2.trial1")
    # the process stops; a new one starts with a new Database
    with database.session() as session:
        restart = T0 + timedelta(seconds=70)
        interrupted = storage.mark_interrupted_trials(session, at=restart)
        assert [t.id for t in interrupted] == [left_a.id, left_b.id]
        assert {t.status for t in interrupted} == {storage.TrialStatus.interrupted}
        assert interrupted[0].duration_s == pytest.approx(60)
        assert storage.get_trial(session, trial_id=done.id).status is storage.TrialStatus.completed
        [event] = storage.list_events(session, participant_id=a.id, kind="trial_interrupted")
        assert event.trial_id == left_a.id and event.payload == {"reason": "server restart"}
        assert storage.mark_interrupted_trials(session) == []
        repeat = _start(session, a, step="c1.trial2", index=2, at=restart)
        assert repeat.attempt == 2
        assert [t.id for t in storage.list_trials(session, participant_id=a.id)] == \
            [done.id, left_a.id, repeat.id]
        assert len(storage.study_trials(session, study_id=study.id)) == 4


def test_an_override_keeps_the_automatic_outcome(session, participant):
    trial = _start(session, participant)
    with pytest.raises(storage.TrialStateError, match="still running"):
        storage.override_outcome(session, trial_id=trial.id, outcome="full", by="anna")
    storage.finish_trial(session, trial_id=trial.id, ended_at=T0 + timedelta(seconds=120),
                         outcome="partial", grab_s=30.0)
    at = T0 + timedelta(minutes=5)
    storage.override_outcome(session, trial_id=trial.id, outcome="full", by="anna",
                             note="pour detector missed the stream", at=at)
    session.expire_all()
    stored = storage.get_trial(session, trial_id=trial.id)
    assert stored.outcome is storage.Outcome.partial
    assert stored.override_outcome is storage.Outcome.full
    assert stored.final_outcome is storage.Outcome.full
    assert (stored.override_by, stored.override_at) == ("anna", at)
    assert stored.override_note == "pour detector missed the stream"
    [event] = storage.list_events(session, participant_id=participant.id, kind="outcome_override")
    assert event.payload == {"automatic": "partial", "previous_override": None,
                             "override": "full", "by": "anna",
                             "note": "pour detector missed the stream"}
    with pytest.raises(storage.InvalidValueError, match="override_by must be a non-empty"):
        storage.override_outcome(session, trial_id=trial.id, outcome="none", by="")


def test_missing_trial_is_named(session):
    with pytest.raises(storage.NotFoundError, match="no trial with id 77"):
        storage.get_trial(session, trial_id=77)


def test_trial_rows_survive_a_new_database_object(database, participant):
    with database.session() as session:
        trial = _start(session, participant)
    again = Database(database.url)
    try:
        with again.session() as session:
            assert storage.running_trial(session, participant_id=participant.id).id == trial.id
    finally:
        again.dispose()
