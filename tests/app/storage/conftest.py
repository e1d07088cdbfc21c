"""A study with enrolled participants, on the ``database`` of tests/app/conftest.py."""

from __future__ import annotations

import pytest

from app import storage

PROTOCOL_YAML = "name: paper\nconditions: [ms, noah, ae_loss, scl]\n"
ORDER = ("ms", "noah", "scl", "ae_loss")


@pytest.fixture
def study(session):
    return storage.create_study(session, name="pilot", protocol_name="paper",
                                protocol_yaml=PROTOCOL_YAML)


@pytest.fixture
def plan():
    return storage.ConditionPlan(condition_order=ORDER, method="latin_square", latin_square_row=0)


@pytest.fixture
def enrolled(session, study, plan):
    """(participant, token) of the study's first participant."""
    return storage.enrol_participant(session, study_id=study.id, plan=plan)


@pytest.fixture
def participant(enrolled):
    return enrolled[0]


@pytest.fixture
def trial(session, participant):
    """A running test trial of the participant's second condition."""
    run = participant.condition_runs[1]
    return storage.start_trial(session, condition_run_id=run.id, step_id="c2.trial3",
                               trial_index=3, kind="test")
