"""The protocol flow called directly (no HTTP) on a real database: each step of the short
protocol (consent, a trial's start and end, a questionnaire, the finish, a withdrawal)
stores its rows and its session event, and a retried step that did commit stores nothing."""

from __future__ import annotations

import pytest

from app import storage
from app.services.flow import Flow, Where
from study_protocol import TransitionError, classify_outcome, get_instrument
from study_protocol.errors import ResponseError
from tests.app.services.conftest import answers_of, next_step, run_step, session_events, snapshot, where_now


@pytest.fixture
def flow() -> Flow:
    return Flow()


def take(database, flow: Flow, participant_id: int, until: str) -> Where:
    """Walk the protocol (trials completed, lowest answers) until its next step is a
    ``until`` step (consent, trial, questionnaire, final) that has not started."""
    while True:
        where, trial_id = where_now(database, flow, participant_id)
        if where.step is not None and where.step.kind == until and not where.state.running:
            return where
        run_step(database, participant_id, next_step(flow, where, trial_id))


def participant(database, participant_id: int):
    with database.session() as s:
        p = storage.get_participant(s, participant_id=participant_id)
        s.expunge(p)
        return p


def test_consent_activates_the_participant_and_a_retry_changes_nothing(database, flow, participant_id):
    assert participant(database, participant_id).status is storage.ParticipantStatus.enrolled
    where = run_step(database, participant_id, flow.consent)
    assert where.step.kind == "trial" and where.state.status != "complete"
    assert participant(database, participant_id).status is storage.ParticipantStatus.active
    assert session_events(database, participant_id) == [{"action": "consent", "step": "consent"}]
    before = snapshot(database)
    again = run_step(database, participant_id, flow.consent)
    assert again.state == where.state and snapshot(database) == before


def test_a_trial_step_starts_a_trial_in_its_condition_and_a_retry_returns_it(database, flow, participant_id):
    where = take(database, flow, participant_id, "trial")
    step = where.step
    with pytest.raises(TransitionError):  # not the current step: refused before anything is written
        run_step(database, participant_id, lambda db, p: flow.start_trial(db, p, where.plan.steps[-1].id))
    started = run_step(database, participant_id, lambda db, p: flow.start_trial(db, p, step.id))
    assert started.new and started.where.state.running and started.where.state.step == step.id
    with database.session() as s:
        trial = storage.get_trial(s, trial_id=started.trial_id)
        assert (trial.step_id, trial.trial_index, trial.kind.value, trial.attempt, trial.status) == (
            step.id, step.trial_index, step.trial_kind, 1, storage.TrialStatus.running)
        assert trial.condition_run.condition_id == step.condition_id and trial.condition_run.started_at is not None
        (event,) = [e for e in storage.list_events(s, participant_id=participant_id, kind="session")
                    if e.payload["action"] == "start_trial"]
        assert event.payload == {"action": "start_trial", "step": step.id} and event.trial_id == trial.id
    before = snapshot(database)
    retry = run_step(database, participant_id, lambda db, p: flow.start_trial(db, p, step.id))
    assert (retry.new, retry.trial_id) == (False, started.trial_id) and snapshot(database) == before


def test_the_end_of_a_trial_stores_its_times_subtasks_and_outcome(database, flow, participant_id):
    where = take(database, flow, participant_id, "trial")
    step_id = where.step.id
    trial_id = run_step(database, participant_id, lambda db, p: flow.start_trial(db, p, step_id)).trial_id
    where, _ = where_now(database, flow, participant_id)
    after = run_step(database, participant_id, next_step(flow, where, trial_id))  # completed, grab 1 s, pour 2 s
    assert not after.state.running and after.state.step != step_id
    with database.session() as s:
        trial = storage.get_trial(s, trial_id=trial_id)
        assert trial.status is storage.TrialStatus.completed and trial.ended_at is not None
        assert (trial.resets, trial.gripper_toggles, trial.grab_s, trial.pour_s, trial.dispose_s) == (1, 2, 1.0, 2.0,
                                                                                                     None)
        assert trial.outcome == classify_outcome(True, True, False)
        assert (trial.duration_s, trial.paused_s, trial.waited_s) == (3.0, 0.5, 0.25)  # the live clock's times
    assert session_events(database, participant_id)[-1] == {"action": "finish_trial", "step": step_id}
    before = snapshot(database)
    retry = run_step(database, participant_id, next_step(flow, where, trial_id))  # the end again: already stored
    assert retry.state == after.state and snapshot(database) == before


def test_an_aborted_trial_is_stored_and_its_step_offered_again(database, flow, participant_id):
    where = take(database, flow, participant_id, "trial")
    step_id = where.step.id
    first = run_step(database, participant_id, lambda db, p: flow.start_trial(db, p, step_id)).trial_id
    after = run_step(database, participant_id, lambda db, p: flow.end_trial(
        db, p, first, completed=False, resets=0, gripper_toggles=1, subtasks={}))
    assert after.state.step == step_id and not after.state.running
    assert session_events(database, participant_id)[-1] == {"action": "interrupt_trial", "step": step_id}
    second = run_step(database, participant_id, lambda db, p: flow.start_trial(db, p, step_id))
    with database.session() as s:
        aborted, again = storage.get_trial(s, trial_id=first), storage.get_trial(s, trial_id=second.trial_id)
        assert aborted.status is storage.TrialStatus.aborted and aborted.gripper_toggles == 1
        assert aborted.duration_s is not None and aborted.duration_s >= 0  # no live clock: the wall time
        assert (again.step_id, again.attempt, again.status) == (step_id, 2, storage.TrialStatus.running)


def test_a_questionnaire_stores_its_answers_once_and_closes_the_condition_after_its_last(database, flow,
                                                                                          participant_id):
    where = take(database, flow, participant_id, "questionnaire")
    first = where.step
    answers = answers_of(first.instrument)
    with pytest.raises(ResponseError, match="missing"):  # an answer missing
        run_step(database, participant_id, lambda db, p: flow.submit(db, p, first.id, dict(list(answers.items())[1:])))
    assert storage_answers(database, participant_id) == []
    run_step(database, participant_id, lambda db, p: flow.submit(db, p, first.id, answers))
    assert storage_answers(database, participant_id) == [(first.condition_id, first.instrument, answers)]
    before = snapshot(database)
    run_step(database, participant_id, lambda db, p: flow.submit(db, p, first.id, answers))  # a retry: a no-op
    assert snapshot(database) == before
    other = dict.fromkeys(answers, get_instrument(first.instrument).maximum)
    with pytest.raises(TransitionError):  # other answers to a step already passed
        run_step(database, participant_id, lambda db, p: flow.submit(db, p, first.id, other))
    assert snapshot(database) == before
    with database.session() as s:
        assert storage.condition_run(s, participant_id=participant_id,
                                     condition_id=first.condition_id).finished_at is None  # one questionnaire left
    where, _ = where_now(database, flow, participant_id)
    second = where.step
    assert second.kind == "questionnaire" and second.condition_id == first.condition_id
    after = run_step(database, participant_id, next_step(flow, where))
    assert after.step.condition_id != first.condition_id
    with database.session() as s:
        assert storage.condition_run(s, participant_id=participant_id,
                                     condition_id=first.condition_id).finished_at is not None


def storage_answers(database, participant_id: int) -> list[tuple[str, str, dict]]:
    with database.session() as s:
        return [(r.condition_id, r.instrument, r.answers)
                for r in storage.list_questionnaires(s, participant_id=participant_id)]


def test_finish_completes_the_participant_once(database, flow, participant_id):
    take(database, flow, participant_id, "final")
    where = run_step(database, participant_id, flow.finish)
    assert where.state.status == "complete" and where.step is None
    assert participant(database, participant_id).status is storage.ParticipantStatus.completed
    assert session_events(database, participant_id)[-1] == {"action": "finish", "step": "final"}
    before = snapshot(database)
    assert run_step(database, participant_id, flow.finish).state == where.state and snapshot(database) == before
    assert run_step(database, participant_id, flow.consent).state == where.state  # a passed step: a no-op
    assert snapshot(database) == before


def test_a_withdrawal_aborts_the_running_trial_and_refuses_further_steps(database, flow, participant_id):
    where = take(database, flow, participant_id, "trial")
    step_id = where.step.id
    trial_id = run_step(database, participant_id, lambda db, p: flow.start_trial(db, p, step_id)).trial_id
    withdrawn = run_step(database, participant_id, lambda db, p: flow.withdraw(db, p, "felt unwell", by="exp"))
    assert withdrawn.state.status == "withdrawn"
    p = participant(database, participant_id)
    assert p.status is storage.ParticipantStatus.withdrawn and p.withdrawn_at is not None
    assert session_events(database, participant_id)[-1] == {"action": "withdraw"}
    with database.session() as s:
        assert storage.get_trial(s, trial_id=trial_id).status is storage.TrialStatus.aborted
        (event,) = storage.list_events(s, participant_id=participant_id, kind="withdrawn")
        assert event.payload == {"reason": "felt unwell", "aborted_trial_ids": [trial_id], "by": "exp"}
    before = snapshot(database)
    assert run_step(database, participant_id, lambda db, p: flow.withdraw(db, p)).state == withdrawn.state
    # the live session's report of the trial's end, arriving late, changes nothing
    run_step(database, participant_id, lambda db, p: flow.end_trial(
        db, p, trial_id, completed=True, resets=0, gripper_toggles=0, subtasks={}))
    assert snapshot(database) == before
    with pytest.raises(TransitionError):
        run_step(database, participant_id, lambda db, p: flow.start_trial(db, p, step_id))
    assert snapshot(database) == before
