"""The session state machine: the happy path and every forbidden transition."""

from __future__ import annotations

import json

import pytest
from pydantic import ValidationError

from study_protocol import (
    ACTIONS,
    Event,
    ProtocolError,
    SessionState,
    TransitionError,
    allowed_actions,
    apply,
    assign,
    build_plan,
    consent,
    finish,
    finish_trial,
    interrupt_trial,
    load_protocol,
    replay,
    start_session,
    start_trial,
    submit_questionnaire,
    withdraw,
)


@pytest.fixture(scope="module")
def plan():
    p = load_protocol("short")
    return build_plan(p, assign(p, 0))


def happy_events(plan):
    """The events of a session that does every step once, in order."""
    for step in plan.steps:
        if step.kind == "consent":
            yield Event(action="consent", step=step.id)
        elif step.kind == "trial":
            yield Event(action="start_trial", step=step.id)
            yield Event(action="finish_trial", step=step.id)
        elif step.kind == "questionnaire":
            yield Event(action="submit_questionnaire", step=step.id)
        else:
            yield Event(action="finish", step=step.id)


def at(plan, step_id, *, running=False):
    """The state of a session that reached ``step_id`` (with attempt 1 running if asked)."""
    state = start_session(plan)
    for event in happy_events(plan):
        if state.step == step_id:
            break
        state = apply(plan, state, event.action, event.step)
    assert state.step == step_id
    return start_trial(plan, state, step_id) if running else state


def test_happy_path_visits_every_step_once(plan):
    state = start_session(plan)
    assert (state.status, state.step, state.attempt, state.running) == ("active", "consent", 0, False)
    assert allowed_actions(plan, state) == ("consent", "withdraw")
    state = consent(plan, state)
    visited = ["consent"]
    while state.step != "final":
        step = plan.step(state.step)
        visited.append(step.id)
        if step.kind == "trial":
            assert allowed_actions(plan, state) == ("start_trial", "withdraw")
            state = start_trial(plan, state, step.id)
            assert (state.attempt, state.running) == (1, True)
            assert allowed_actions(plan, state) == ("finish_trial", "interrupt_trial", "withdraw")
            state = finish_trial(plan, state, step.id)
        else:
            assert allowed_actions(plan, state) == ("submit_questionnaire", "withdraw")
            state = submit_questionnaire(plan, state, step.id)
    assert allowed_actions(plan, state) == ("finish", "withdraw")
    state = finish(plan, state)
    assert visited + ["final"] == list(plan.step_ids)
    assert (state.status, state.step, state.terminal) == ("complete", None, True)
    assert allowed_actions(plan, state) == ()


def test_an_interrupted_trial_is_retried_as_the_next_attempt(plan):
    state = at(plan, "c1.trial2", running=True)
    state = interrupt_trial(plan, state, "c1.trial2")
    assert (state.step, state.attempt, state.running) == ("c1.trial2", 1, False)
    state = start_trial(plan, state, "c1.trial2")
    state = interrupt_trial(plan, state, "c1.trial2")
    state = start_trial(plan, state, "c1.trial2")
    assert (state.attempt, state.running) == (3, True)
    state = finish_trial(plan, state, "c1.trial2")
    assert (state.step, state.attempt, state.running) == ("c1.nasa_tlx", 0, False)


@pytest.mark.parametrize("where, running, action, step, reason", [
    ("consent", False, "start_trial", "c1.trial1", "steps are taken in order, and 'consent' is not done yet"),
    ("c1.trial1", False, "start_trial", "c1.trial2", "steps are taken in order"),
    ("c1.nasa_tlx", False, "start_trial", "c2.trial1", "steps are taken in order"),
    ("c1.nasa_tlx", False, "submit_questionnaire", "c1.likert", "steps are taken in order"),
    ("c1.likert", False, "submit_questionnaire", "c1.nasa_tlx", "already done and cannot be taken again"),
    ("c1.trial2", False, "start_trial", "c1.trial1", "already done"),
    ("c1.trial2", False, "finish_trial", "c1.trial1", "already done"),
    ("c1.trial1", False, "consent", "consent", "already done"),
    ("c1.trial1", False, "finish_trial", "c1.trial1", "no attempt of this trial is running"),
    ("c1.trial1", False, "interrupt_trial", "c1.trial1", "no attempt of this trial is running"),
    ("c1.trial1", True, "start_trial", "c1.trial1", "attempt 1 is already running"),
    ("c1.trial1", True, "submit_questionnaire", "c1.trial1",
     "it is a trial step, and submit_questionnaire is for a questionnaire step"),
    ("c1.nasa_tlx", False, "start_trial", "c1.nasa_tlx", "it is a questionnaire step"),
    ("consent", False, "submit_questionnaire", "consent", "it is a consent step"),
    ("c4.likert", False, "finish", "final", "steps are taken in order"),
    ("final", False, "submit_questionnaire", "final", "it is a final step"),
    ("c1.trial1", False, "start_trial", "c9.trial1", "the plan has no such step"),
    ("c1.trial1", False, "jump", "c1.trial1", "unknown action; actions: consent, start_trial"),
    ("c1.trial1", False, "start_trial", None, "name the step the action is for"),
])
def test_forbidden_transitions(plan, where, running, action, step, reason):
    state = at(plan, where, running=running)
    with pytest.raises(TransitionError) as info:
        apply(plan, state, action, step)
    err = info.value
    assert reason in str(err)
    assert str(err).startswith(f"cannot {action}")
    assert f"the session is at {where!r}" in str(err)
    assert (err.action, err.step, err.current) == (action, step, where)
    assert isinstance(err, ProtocolError)


def test_finishing_an_interrupted_trial_needs_a_new_start(plan):
    state = interrupt_trial(plan, at(plan, "c1.trial1", running=True), "c1.trial1")
    with pytest.raises(TransitionError, match=r"no attempt .* running; the session is at 'c1.trial1' "
                                              r"\(trial, attempt 1 interrupted\)"):
        finish_trial(plan, state, "c1.trial1")


@pytest.mark.parametrize("where, running", [
    ("consent", False), ("c1.trial1", True), ("c2.trial2", False), ("c3.likert", False), ("final", False)])
def test_withdrawal_at_any_point_is_terminal(plan, where, running):
    state = withdraw(plan, at(plan, where, running=running))
    assert (state.status, state.step, state.running, state.terminal) == ("withdrawn", where, False, True)
    assert allowed_actions(plan, state) == ()
    for action in ACTIONS:
        with pytest.raises(TransitionError,
                           match=f"nothing happens after withdrawal; the session is withdrawn at {where!r}"):
            apply(plan, state, action, where if action != "withdraw" else None)


def test_withdraw_may_name_the_current_step_only(plan):
    state = at(plan, "c1.trial2")
    assert apply(plan, state, "withdraw", "c1.trial2").status == "withdrawn"
    with pytest.raises(TransitionError, match="already done"):
        apply(plan, state, "withdraw", "c1.trial1")


def test_nothing_happens_after_completion(plan):
    state = finish(plan, at(plan, "final"))
    for action in ACTIONS:
        with pytest.raises(TransitionError,
                           match="nothing happens after completion; the session is complete"):
            apply(plan, state, action, "final" if action != "withdraw" else None)


def test_states_are_immutable(plan):
    before = at(plan, "c1.trial1")
    after = start_trial(plan, before, "c1.trial1")
    assert (before.attempt, before.running) == (0, False) and (after.attempt, after.running) == (1, True)
    with pytest.raises(ValidationError):
        before.attempt = 5


def test_state_round_trips_through_json_at_every_step(plan):
    state = start_session(plan)
    for event in happy_events(plan):
        data = json.loads(json.dumps(state.to_dict()))
        assert SessionState.from_dict(data, plan) == state
        state = apply(plan, state, event.action, event.step)
    assert SessionState.from_dict(state.to_dict(), plan) == state


@pytest.mark.parametrize("data, fragment", [
    ({"status": "complete", "step": "final"}, "a complete session has no current step"),
    ({"status": "active", "step": None}, "a complete session has no current step"),
    ({"status": "active", "step": "c1.trial1", "attempt": 0, "running": True}, "started attempt runs"),
    ({"status": "withdrawn", "step": "c1.trial1", "attempt": 1, "running": True}, "started attempt runs"),
    ({"status": "paused", "step": "c1.trial1"}, "status"),
    ({"status": "active", "step": "c1.trial1", "attempt": -1}, "attempt"),
    ({"status": "active", "step": "c1.trial1", "running": 1}, "running"),
    ({"status": "active", "step": "c1.trial1", "extra": 1}, "Extra inputs"),
])
def test_bad_state_dicts(data, fragment):
    with pytest.raises(ProtocolError, match="invalid session state") as info:
        SessionState.from_dict(data)
    assert fragment in str(info.value)


def test_a_state_must_fit_its_plan(plan):
    with pytest.raises(ProtocolError, match="no step 'c7.trial1'"):
        SessionState.from_dict({"step": "c7.trial1"}, plan)
    with pytest.raises(ProtocolError, match="attempt 2 at 'c1.likert', which is a questionnaire step"):
        SessionState.from_dict({"step": "c1.likert", "attempt": 2}, plan)


def test_replay_rebuilds_the_state_from_stored_events(plan):
    events = list(happy_events(plan))
    assert replay(plan, events).status == "complete"
    stored = [{**e.model_dump(), "t": 12.5, "id": i} for i, e in enumerate(events[:4])]
    stored += [{"action": "interrupt_trial", "step": "c1.trial2"},
               {"action": "start_trial", "step": "c1.trial2"}]
    state = replay(plan, stored)
    assert (state.step, state.attempt, state.running) == ("c1.trial2", 2, True)
    assert replay(plan, []) == start_session(plan)


def test_replay_names_the_bad_event(plan):
    events = [e.model_dump() for e in happy_events(plan)][:3]
    events.append(events[1])  # start c1.trial1 again
    with pytest.raises(TransitionError,
                       match=r"^event 3: cannot start_trial 'c1.trial1': that step is already done"):
        replay(plan, events)
    with pytest.raises(ProtocolError, match="event 1 is not a valid event"):
        replay(plan, [events[0], {"step": "c1.trial1"}])
    with pytest.raises(ProtocolError, match="event 0 is not a valid event"):
        replay(plan, [{"action": "fly", "step": "consent"}])


def test_events_are_json_dicts():
    e = Event(action="start_trial", step="c1.trial1")
    assert Event.model_validate(json.loads(json.dumps(e.model_dump()))) == e
