"""Studies and participants: enrolment, access tokens, withdrawal."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

import pytest
import sqlalchemy as sa

from app import storage
from app.db.models import Assignment, ConditionRun, Participant
from tests.app.storage.conftest import ORDER, PROTOCOL_YAML


def test_a_study_keeps_its_protocol_text(session, study):
    found = storage.study_by_name(session, name="pilot")
    assert found.id == study.id and found.protocol_yaml == PROTOCOL_YAML
    assert found.created_at.tzinfo is not None
    assert storage.get_study(session, study_id=study.id).protocol_name == "paper"
    assert [s.name for s in storage.list_studies(session)] == ["pilot"]


def test_two_studies_cannot_share_a_name(session, study):
    with pytest.raises(storage.ConflictError, match="a study named 'pilot' exists already"):
        storage.create_study(session, name="pilot", protocol_name="p", protocol_yaml="x: 1")


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"name": " "}, "study name must be a non-empty string"),
    ({"protocol_yaml": ""}, "protocol_yaml must be the protocol file's text"),
    ({"name": "x" * 201}, "at most 200"),
])
def test_study_arguments_are_checked(session, kwargs, message):
    args = {"name": "s", "protocol_name": "p", "protocol_yaml": "x: 1", **kwargs}
    with pytest.raises(storage.InvalidValueError, match=message):
        storage.create_study(session, **args)


def test_missing_study_is_named(session):
    with pytest.raises(storage.NotFoundError, match="no study with id 999"):
        storage.get_study(session, study_id=999)
    with pytest.raises(storage.NotFoundError, match="no study named 'nope'"):
        storage.study_by_name(session, name="nope")


def test_enrolment_gives_codes_assignment_and_condition_runs(session, study, plan):
    first, token = storage.enrol_participant(session, study_id=study.id, plan=plan)
    second, _ = storage.enrol_participant(session, study_id=study.id, plan=plan)
    assert (first.code, first.enrolment_index) == ("P001", 0)
    assert (second.code, second.enrolment_index) == ("P002", 1)
    assert first.status is storage.ParticipantStatus.enrolled
    session.expire_all()
    stored = session.get(Participant, first.id)
    assert stored.assignment.condition_order == list(ORDER)
    assert stored.assignment.method == "latin_square" and stored.assignment.latin_square_row == 0
    runs = storage.condition_runs(session, participant_id=first.id)
    assert [(r.position, r.condition_id, r.label) for r in runs] == [
        (1, "ms", "Mapping 1"), (2, "noah", "Mapping 2"), (3, "scl", "Mapping 3"),
        (4, "ae_loss", "Mapping 4")]
    assert storage.participant_by_token(session, token=token).id == first.id
    assert [p.code for p in storage.list_participants(session, study_id=study.id)] == \
        ["P001", "P002"]


def test_the_plan_can_be_drawn_from_the_enrolment_index(session, study):
    seen = []

    def draw(index: int) -> storage.ConditionPlan:
        seen.append(index)
        rotated = ORDER[index % 4:] + ORDER[:index % 4]
        return storage.ConditionPlan(condition_order=rotated, method="latin_square",
                                     latin_square_row=index % 4, labels=["A", "B", "C", "D"])

    participants = [storage.enrol_participant(session, study_id=study.id, plan=draw)[0]
                    for _ in range(3)]
    assert seen == [0, 1, 2]
    assert participants[2].assignment.condition_order == ["scl", "ae_loss", "ms", "noah"]
    assert participants[2].assignment.latin_square_row == 2
    assert [r.label for r in participants[2].condition_runs] == ["A", "B", "C", "D"]


@pytest.mark.parametrize(("plan", "message"), [
    (storage.ConditionPlan(condition_order=[], method="x"), "at least one condition"),
    (storage.ConditionPlan(condition_order=["ms", "ms"], method="x"), "repeats a condition"),
    (storage.ConditionPlan(condition_order=["ms"], method="x", labels=["a", "b"]),
     "2 labels for 1 conditions"),
    (storage.ConditionPlan(condition_order=["ms"], method=""), "assignment method"),
])
def test_bad_plans_are_refused_and_nothing_is_written(session, study, plan, message):
    with pytest.raises(storage.InvalidValueError, match=message):
        storage.enrol_participant(session, study_id=study.id, plan=plan)
    assert session.scalar(sa.select(sa.func.count()).select_from(Participant)) == 0
    assert session.scalar(sa.select(sa.func.count()).select_from(Assignment)) == 0


def test_concurrent_enrolments_get_distinct_indices(database, study, plan):
    """Another enrolment commits between this one's choice of index and its insert."""
    seen = []

    def draw(index: int) -> storage.ConditionPlan:
        seen.append(index)
        if len(seen) == 1:
            with database.session() as other:
                storage.enrol_participant(other, study_id=study.id, plan=plan)
        return plan

    with database.session() as session:
        participant, _ = storage.enrol_participant(session, study_id=study.id, plan=draw)
        assert seen == [0, 1]
        assert (participant.code, participant.enrolment_index) == ("P002", 1)
        assert [p.code for p in storage.list_participants(session, study_id=study.id)] == \
            ["P001", "P002"]


def test_a_chosen_code_must_be_free(session, study, plan):
    storage.enrol_participant(session, study_id=study.id, plan=plan, code="X7")
    with pytest.raises(storage.ConflictError, match="participant code 'X7' is taken"):
        storage.enrol_participant(session, study_id=study.id, plan=plan, code="X7")
    assert session.scalar(sa.select(sa.func.count()).select_from(ConditionRun)) == 4


def test_enrolment_in_a_missing_study_is_refused(session, plan):
    with pytest.raises(storage.NotFoundError, match="no study with id 42"):
        storage.enrol_participant(session, study_id=42, plan=plan)


def test_participant_lookups(session, study, participant):
    assert storage.participant_by_code(session, study_id=study.id, code="P001").id == participant.id
    with pytest.raises(storage.NotFoundError, match="no participant 'P404'"):
        storage.participant_by_code(session, study_id=study.id, code="P404")
    assert storage.condition_run(session, participant_id=participant.id,
                                 condition_id="scl").position == 3
    with pytest.raises(storage.NotFoundError, match="'ae' is not assigned"):
        storage.condition_run(session, participant_id=participant.id, condition_id="ae")


@pytest.mark.parametrize("token", ["", "not-a-token", "x" * 43])
def test_unknown_tokens_are_refused(session, participant, token):
    with pytest.raises(storage.InvalidTokenError):
        storage.participant_by_token(session, token=token)


def test_rotating_the_token_retires_the_old_link(session, enrolled):
    participant, old = enrolled
    new = storage.rotate_token(session, participant_id=participant.id)
    assert new != old
    assert storage.participant_by_token(session, token=new).id == participant.id
    with pytest.raises(storage.InvalidTokenError, match="not valid"):
        storage.participant_by_token(session, token=old)


def test_status_changes(session, participant):
    storage.set_participant_status(session, participant_id=participant.id, status="active")
    assert participant.status is storage.ParticipantStatus.active
    with pytest.raises(storage.InvalidValueError, match="use withdraw"):
        storage.set_participant_status(session, participant_id=participant.id, status="withdrawn")
    with pytest.raises(storage.InvalidValueError, match="'done' is not one of"):
        storage.set_participant_status(session, participant_id=participant.id, status="done")


def test_withdrawal_aborts_the_running_trial_and_closes_the_record(session, enrolled, trial):
    participant, token = enrolled
    at = trial.started_at + timedelta(seconds=42)
    storage.withdraw(session, participant_id=participant.id, at=at, reason="felt unwell")
    session.expire_all()
    assert participant.status is storage.ParticipantStatus.withdrawn
    assert participant.withdrawn_at == at
    stored = storage.get_trial(session, trial_id=trial.id)
    assert stored.status is storage.TrialStatus.aborted and stored.duration_s == pytest.approx(42)
    [event] = storage.list_events(session, participant_id=participant.id, kind="withdrawn")
    assert event.payload == {"reason": "felt unwell", "aborted_trial_ids": [trial.id]}
    with pytest.raises(storage.ParticipantWithdrawnError, match="P001 has withdrawn"):
        storage.participant_by_token(session, token=token)
    assert storage.participant_by_token(session, token=token, allow_withdrawn=True).id == \
        participant.id
    with pytest.raises(storage.ParticipantWithdrawnError, match="withdrew already"):
        storage.withdraw(session, participant_id=participant.id)
    run = participant.condition_runs[0]
    with pytest.raises(storage.ParticipantWithdrawnError):
        storage.start_trial(session, condition_run_id=run.id, step_id="c1.trial1",
                            trial_index=1, kind="training")
    with pytest.raises(storage.ParticipantWithdrawnError):
        storage.set_participant_status(session, participant_id=participant.id, status="active")


def test_condition_start_and_finish_times(session, participant):
    run = participant.condition_runs[0]
    t0 = datetime(2026, 5, 4, 10, 0, tzinfo=UTC)
    storage.start_condition(session, condition_run_id=run.id, at=t0)
    storage.start_condition(session, condition_run_id=run.id, at=t0 + timedelta(minutes=5))
    storage.finish_condition(session, condition_run_id=run.id, at=t0 + timedelta(minutes=12))
    session.expire_all()
    assert (run.started_at, run.finished_at) == (t0, t0 + timedelta(minutes=12))


def test_naive_times_are_refused(session, participant):
    with pytest.raises(storage.InvalidValueError, match="naive"):
        storage.start_condition(session, condition_run_id=participant.condition_runs[0].id,
                                at=datetime(2026, 1, 1, 12))
