"""The dashboard's words for a participant's step say what the participant's screen says."""

from __future__ import annotations

from app.services.protocols import protocol_text
from app.services.wording import status_text, step_text
from study_protocol import assign, build_plan, parse_protocol


def short_plan():
    protocol = parse_protocol(protocol_text("short")[1], "short")
    return build_plan(protocol, assign(protocol, 0))


def test_a_trial_is_counted_among_its_conditions_trials_as_on_the_participants_screen():
    plan = short_plan()  # each condition: one training trial, then one test trial
    training, test = [s for s in plan.steps if s.kind == "trial" and s.position == 2]
    assert step_text(plan, training, "active").endswith(": training trial 1 of 2")
    assert step_text(plan, test, "active").endswith(": test trial 2 of 2")
    assert step_text(plan, test, "active").startswith(f"condition 2 of {max(s.position or 0 for s in plan.steps)}, ")


def test_the_ends_of_a_session_in_words():
    plan = short_plan()
    assert step_text(plan, plan.steps[0], "active") == "consent"
    assert step_text(plan, None, "complete") == "none: every step done"
    assert step_text(plan, None, "withdrawn") == "none: withdrawn"
    assert status_text("active", "complete") == "taking part (every step done)"
    assert status_text("active", "withdrawn") == "taking part (withdrawing)"
