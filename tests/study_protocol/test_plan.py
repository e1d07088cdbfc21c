"""The session plan: the ordered steps built from a protocol and an assignment."""

from __future__ import annotations

import pytest

from study_protocol import Assignment, AssignmentError, ProtocolError, assign, build_plan, load_protocol


@pytest.fixture
def plan():
    p = load_protocol("short")
    return build_plan(p, assign(p, 1))


def test_steps_and_their_ids(plan):
    assert plan.assignment.order == ("ms", "ae_loss", "scl", "noah")
    ids = ["consent"]
    for c in range(1, 5):
        ids += [f"c{c}.trial1", f"c{c}.trial2", f"c{c}.nasa_tlx", f"c{c}.likert"]
    assert list(plan.step_ids) == ids + ["final"]
    assert [s.kind for s in plan.steps[:6]] == ["consent", "trial", "trial", "questionnaire", "questionnaire",
                                                "trial"]
    assert plan.steps[-1].kind == "final"


def test_steps_carry_condition_trial_and_instrument(plan):
    t = plan.step("c2.trial2")
    assert (t.position, t.condition_id, t.condition_label) == (2, "ae_loss", "Method C")
    assert (t.trial_index, t.trial_kind, t.duration_s, t.instrument) == (2, "test", 6, None)
    q = plan.step("c4.likert")
    assert (q.kind, q.instrument, q.condition_id, q.trial_kind) == ("questionnaire", "likert", "noah", None)
    consent = plan.step("consent")
    assert consent.condition_id is None and consent.position is None
    assert [s.id for s in plan.condition_steps("scl")] == [
        "c3.trial1", "c3.trial2", "c3.nasa_tlx", "c3.likert"]


def test_the_plan_is_rebuilt_identically_from_stored_inputs(plan):
    p = load_protocol("short")
    again = build_plan(p, Assignment.from_dict(plan.assignment.to_dict()))
    assert again == plan and again.step_ids == plan.step_ids


def test_an_assignment_that_does_not_fit_is_refused():
    p = load_protocol("short")
    with pytest.raises(AssignmentError, match="fixes 'ms' first"):
        build_plan(p, Assignment(participant_index=0, order=("scl", "ms", "noah", "ae_loss"),
                                 method="latin_square", row=0))


def test_unknown_step(plan):
    with pytest.raises(ProtocolError, match="no step 'c5.trial1'; steps: consent, c1.trial1"):
        plan.step("c5.trial1")
