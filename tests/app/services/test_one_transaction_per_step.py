"""Each protocol step commits its data rows and its session event together or not at all.

A failure is injected at every write statement of every step, and at its commit, on the
SQLite file and on PostgreSQL: the step leaves nothing behind, the participant can take
it again and goes on to the end of the protocol, and a retry of a step that did commit
changes nothing. A session an older version left half-written is repaired at start.
"""

from __future__ import annotations

import itertools

import pytest

from app import storage
from app.services import repair
from app.services.flow import Flow, StartedTrial
from study_protocol import TransitionError, classify_outcome
from tests.app.services.conftest import (
    InjectedFault,
    answers_of,
    next_step,
    run_step,
    session_events,
    snapshot,
    where_now,
)

#: short protocol: consent, 4 conditions x (2 trials, 2 questionnaires), final
TRIALS, QUESTIONNAIRES = 8, 8
SESSION_EVENTS = 1 + 2 * TRIALS + QUESTIONNAIRES + 1


def step_name(where) -> str:
    action = "end" if where.state.running else "take"
    return f"{action} {where.state.step}"


def test_a_failure_at_any_write_or_the_commit_of_any_step_leaves_it_undone(database, participant_id,
                                                                            write_fault):
    flow = Flow()
    steps = 0
    while True:
        where, trial_id = where_now(database, flow, participant_id)
        if where.state.status == "complete":
            break
        call = next_step(flow, where, trial_id)
        before = snapshot(database)

        write_fault.arm(commit=True)
        with pytest.raises(InjectedFault):
            run_step(database, participant_id, call)
        assert snapshot(database) == before, f"{step_name(where)}: a failed commit left rows behind"

        for nth in itertools.count(1):  # fail the 1st write, then the 2nd, ... until the step has none left
            write_fault.arm(nth)
            try:
                run_step(database, participant_id, call)
            except InjectedFault:
                assert snapshot(database) == before, \
                    f"{step_name(where)}: a failure at write {nth} left the writes before it committed"
                assert where_now(database, flow, participant_id)[0] == where
                continue
            assert not write_fault.fired
            write_fault.disarm()  # (a retry's no-op write of the lock on SQLite must not meet it)
            break
        assert nth - 1 >= 2, f"{step_name(where)} has {nth - 1} writes; every step has its row and its event"

        after, _ = where_now(database, flow, participant_id)
        assert after != where, f"{step_name(where)} did not move the session on"
        steps += 1

        committed = snapshot(database)  # the answer to a step that committed was lost: the page retries
        retried = run_step(database, participant_id, call)
        if isinstance(retried, StartedTrial):
            assert retried.new is False and retried.where == after
        else:
            assert retried == after
        assert snapshot(database) == committed, f"a retry of {step_name(where)} wrote again"
    write_fault.disarm()

    assert steps == SESSION_EVENTS
    assert len(session_events(database, participant_id)) == SESSION_EVENTS
    with database.session() as s:
        trials = storage.list_trials(s, participant_id=participant_id)
        grab_and_pour = classify_outcome(True, True, False)
        assert [(t.status.value, t.attempt, t.outcome) for t in trials] == [("completed", 1, grab_and_pour)] * TRIALS
        assert all((t.resets, t.duration_s, t.paused_s, t.waited_s) == (1, 3.0, 0.5, 0.25) for t in trials)
        assert len(storage.list_questionnaires(s, participant_id=participant_id)) == QUESTIONNAIRES
        assert storage.get_participant(s, participant_id=participant_id).status is \
            storage.ParticipantStatus.completed
        assert all(run.finished_at is not None for run in storage.condition_runs(s, participant_id=participant_id))


def walk_to(database, flow, participant_id, step_id: str, running: bool = False) -> None:
    """Take the session's steps until it is at ``step_id`` (with its trial running, if asked)."""
    while True:
        where, trial_id = where_now(database, flow, participant_id)
        if where.state.step == step_id and where.state.running == running:
            return
        run_step(database, participant_id, next_step(flow, where, trial_id))


@pytest.mark.parametrize("at, running", [("consent", False), ("c1.trial1", True), ("c2.nasa_tlx", False)])
def test_a_failed_withdrawal_leaves_nothing_and_a_retry_withdraws(database, participant_id, write_fault,
                                                                   at, running):
    flow = Flow()
    walk_to(database, flow, participant_id, at, running)
    before = snapshot(database)
    withdraw = lambda db, p: flow.withdraw(db, p, reason="tired")  # noqa: E731
    for nth in itertools.count(1):
        write_fault.arm(nth)
        try:
            run_step(database, participant_id, withdraw)
        except InjectedFault:
            assert snapshot(database) == before, f"a failure at write {nth} of the withdrawal left rows"
            continue
        break
    assert nth - 1 >= 2
    write_fault.disarm()
    where, _ = where_now(database, flow, participant_id)
    assert where.state.status == "withdrawn"
    done = snapshot(database)
    assert run_step(database, participant_id, withdraw) == where  # a retry changes nothing
    assert snapshot(database) == done
    with database.session() as s:
        p = storage.get_participant(s, participant_id=participant_id)
        assert p.status is storage.ParticipantStatus.withdrawn
        assert storage.running_trial(s, participant_id=participant_id) is None
        withdrawn = storage.list_events(s, participant_id=participant_id, kind="withdrawn")
        assert [e.payload["reason"] for e in withdrawn] == ["tired"]


def test_other_answers_to_a_questionnaire_already_submitted_are_refused(database, participant_id):
    flow = Flow()
    walk_to(database, flow, participant_id, "c1.nasa_tlx")
    run_step(database, participant_id, lambda db, p: flow.submit(db, p, "c1.nasa_tlx", answers_of("nasa_tlx")))
    other = {k: 50 for k in answers_of("nasa_tlx")}
    with pytest.raises(TransitionError, match="already done"):
        run_step(database, participant_id, lambda db, p: flow.submit(db, p, "c1.nasa_tlx", other))


# --- sessions an older version left half-written (two commits per step) ------------------------
def finish_the_protocol(database, flow, participant_id) -> None:
    for _ in range(100):
        where, trial_id = where_now(database, flow, participant_id)
        if where.state.status == "complete":
            return
        run_step(database, participant_id, next_step(flow, where, trial_id))
    raise AssertionError(f"the session did not finish; it is at {where.state}")


def restart(database, flow=None) -> list[int]:
    """What a server start does: interrupt left-running trials, repair sessions."""
    with database.session() as s:
        return repair.recover(s, flow or Flow())


def test_answers_stored_without_their_step_are_recorded_at_start(database, participant_id):
    flow = Flow()
    walk_to(database, flow, participant_id, "c1.nasa_tlx")
    with database.session() as s:  # the older version's first commit, then the process died
        storage.save_questionnaire(s, participant_id=participant_id, condition_id="ms", instrument="nasa_tlx",
                                   answers=answers_of("nasa_tlx"))
    with pytest.raises(storage.DuplicateSubmissionError):  # stuck: the step refuses other answers ...
        run_step(database, participant_id,
                 lambda db, p: flow.submit(db, p, "c1.nasa_tlx", {k: 50 for k in answers_of("nasa_tlx")}))
    restart(database)
    assert where_now(database, flow, participant_id)[0].state.step == "c1.likert"
    finish_the_protocol(database, flow, participant_id)
    assert len(session_events(database, participant_id)) == SESSION_EVENTS


def test_a_trial_ended_without_its_step_is_recorded_at_start(database, participant_id):
    flow = Flow()
    walk_to(database, flow, participant_id, "c1.trial1", running=True)
    _, trial_id = where_now(database, flow, participant_id)
    with database.session() as s:  # the trial's end committed, its session event never did
        storage.finish_trial(s, trial_id=trial_id, status="completed", grab_s=1.0, outcome="partial")
    assert restart(database) == []  # nothing was running any more
    where, _ = where_now(database, flow, participant_id)
    assert (where.state.step, where.state.running) == ("c1.trial2", False)
    finish_the_protocol(database, flow, participant_id)


def test_an_aborted_trial_without_its_step_is_offered_again_at_start(database, participant_id):
    flow = Flow()
    walk_to(database, flow, participant_id, "c2.trial1", running=True)
    _, trial_id = where_now(database, flow, participant_id)
    with database.session() as s:
        storage.finish_trial(s, trial_id=trial_id, status="aborted")
    restart(database)
    where, _ = where_now(database, flow, participant_id)
    assert (where.state.step, where.state.running, where.state.attempt) == ("c2.trial1", False, 1)
    finish_the_protocol(database, flow, participant_id)
    with database.session() as s:
        attempts = [t.attempt for t in storage.list_trials(s, participant_id=participant_id)
                    if t.step_id == "c2.trial1"]
    assert attempts == [1, 2]


def test_a_status_that_disagrees_with_the_session_is_put_right_at_start(database, participant_id):
    flow = Flow()
    with database.session() as s:  # consent's event committed, its status change did not
        flow.record(s, storage.get_participant(s, participant_id=participant_id),
                    where_now(database, flow, participant_id)[0], "consent", "consent")
        s.commit()
    restart(database)
    with database.session() as s:
        assert storage.get_participant(s, participant_id=participant_id).status is storage.ParticipantStatus.active
    walk_to(database, flow, participant_id, "final")
    with database.session() as s:
        flow.record(s, storage.get_participant(s, participant_id=participant_id),
                    where_now(database, flow, participant_id)[0], "finish", "final")
        s.commit()
    restart(database)
    with database.session() as s:
        assert storage.get_participant(s, participant_id=participant_id).status is \
            storage.ParticipantStatus.completed


def test_a_half_written_withdrawal_is_completed_at_start(database, participant_id):
    flow = Flow()
    walk_to(database, flow, participant_id, "c1.trial2", running=True)
    with database.session() as s:  # the older order: the session event, then the withdrawal
        storage.withdraw(s, participant_id=participant_id, reason="left")
    restart(database)
    where, _ = where_now(database, flow, participant_id)
    assert where.state.status == "withdrawn"
    assert session_events(database, participant_id)[-1] == {"action": "withdraw"}
