"""Studies and their participants, for the experimenter."""

from __future__ import annotations

from fastapi import APIRouter, Request

from app import storage
from app.api.deps import CtxDep, CurrentAdmin, RowId, SessionDep
from app.api.link_address import participant_link
from app.api.schemas import (
    AnswerSummaryOut,
    EnrolIn,
    EnrolOut,
    LinkOut,
    ParticipantOut,
    QuestionnaireOut,
    StudyIn,
    StudyOut,
    TrialOut,
    WithdrawIn,
)
from app.db.models import Participant, Study
from app.services import answers
from app.services.protocols import condition_plan, protocol_text
from app.services.wording import status_text, step_text
from study_protocol import bundled_protocols, parse_protocol

router = APIRouter(prefix="/api/admin", tags=["admin: studies"])


def study_out(ctx, db, study: Study) -> StudyOut:
    protocol = ctx.flow.protocols.get(db, study.id)
    return StudyOut(id=study.id, name=study.name, protocol_name=study.protocol_name,
                    created_at=study.created_at, participants=len(study.participants),
                    conditions=[{"id": c.id, "kind": c.kind, "label": c.label, "map": c.map,
                                 "speed_gain": c.speed_gain} for c in protocol.conditions])


def participant_out(ctx, db, p: Participant) -> ParticipantOut:
    where = ctx.flow.where(db, p)
    a = p.assignment
    assert a is not None  # stored with the participant at enrolment
    return ParticipantOut(id=p.id, code=p.code, status=p.status.value, enrolment_index=p.enrolment_index,
                          condition_order=list(a.condition_order), assignment_method=a.method,
                          latin_square_row=a.latin_square_row, step=where.state.step,
                          session_status=where.state.status,
                          status_text=status_text(p.status.value, where.state.status),
                          step_text=step_text(where.plan, where.step, where.state.status),
                          live=ctx.live.status_of(p.id))


@router.get("/studies", response_model=list[StudyOut])
def list_studies(ctx: CtxDep, db: SessionDep, _: CurrentAdmin) -> list[StudyOut]:
    return [study_out(ctx, db, s) for s in storage.list_studies(db)]


@router.post("/studies", response_model=StudyOut, status_code=201)
def create_study(body: StudyIn, ctx: CtxDep, db: SessionDep, _: CurrentAdmin) -> StudyOut:
    """A new study from a bundled protocol (``protocol``) or a protocol file's text
    (``protocol_yaml``). A request never names a file of the server."""
    if (body.protocol is None) == (body.protocol_yaml is None):
        raise storage.InvalidValueError("give either protocol (a bundled name) or protocol_yaml")
    if body.protocol is not None and body.protocol not in bundled_protocols():
        raise storage.InvalidValueError(f"protocol must be a bundled protocol ({', '.join(bundled_protocols())}); "
                                        "send a protocol file's text as protocol_yaml")
    name, text = (protocol_text(body.protocol) if body.protocol is not None
                  else ("uploaded", body.protocol_yaml))
    assert text is not None  # one of the two was given (checked above)
    protocol = parse_protocol(text, f"protocol of study {body.name!r}", max_steps=ctx.settings.max_protocol_steps)
    ctx.conditions.check(protocol)  # every map is under the map root and loads, before anyone is enrolled
    study = storage.create_study(db, name=body.name, protocol_name=name, protocol_yaml=text)
    return study_out(ctx, db, study)


@router.get("/studies/{study_id}/participants", response_model=list[ParticipantOut])
def list_participants(study_id: RowId, ctx: CtxDep, db: SessionDep, _: CurrentAdmin) -> list[ParticipantOut]:
    storage.get_study(db, study_id=study_id)
    return [participant_out(ctx, db, p) for p in storage.list_participants(db, study_id=study_id)]


@router.get("/studies/{study_id}/answers", response_model=list[AnswerSummaryOut])
def answer_summary(study_id: RowId, ctx: CtxDep, db: SessionDep, _: CurrentAdmin) -> list[AnswerSummaryOut]:
    """The questionnaires so far, per condition: n, the median raw TLX and each item's median."""
    storage.get_study(db, study_id=study_id)
    protocol = ctx.flow.protocols.get(db, study_id)
    return [AnswerSummaryOut(**row) for row in answers.study_summary(db, study_id, protocol)]


@router.post("/studies/{study_id}/participants", response_model=EnrolOut, status_code=201)
def enrol(study_id: RowId, body: EnrolIn, request: Request, ctx: CtxDep, db: SessionDep,
          _: CurrentAdmin) -> EnrolOut:
    """Enrol the next participant: the counterbalanced order is drawn by enrolment index."""
    protocol = ctx.flow.protocols.get(db, study_id)
    participant, token = storage.enrol_participant(
        db, study_id=study_id, code=body.code, plan=lambda index: condition_plan(protocol, index))
    assert participant.assignment is not None  # enrolment stores it
    return EnrolOut(id=participant.id, code=participant.code, link=participant_link(request, ctx.settings, token),
                    token=token,
                    condition_order=list(participant.assignment.condition_order))


@router.post("/participants/{participant_id}/link", response_model=LinkOut)
def reissue_link(participant_id: RowId, request: Request, ctx: CtxDep, db: SessionDep,
                 admin: CurrentAdmin) -> LinkOut:
    """A new personal link for a participant who lost theirs: the old one stops working at
    once (a live session on it ends; a running trial is offered again), and a
    ``link_reissued`` event records it. Shown once, as at enrolment."""
    p = storage.get_participant(db, participant_id=participant_id)
    if p.status is storage.ParticipantStatus.withdrawn:
        raise storage.ParticipantWithdrawnError(f"participant {p.code} has withdrawn; their link stays closed")
    with storage.transaction(db):
        token = storage.rotate_token(db, participant_id=p.id)
        storage.add_event(db, participant_id=p.id, kind="link_reissued", payload={"by": admin.username})
    ctx.live.close_session(p.id, "the link was reissued")
    return LinkOut(id=p.id, code=p.code, link=participant_link(request, ctx.settings, token), token=token)


@router.get("/participants/{participant_id}", response_model=ParticipantOut)
def get_participant(participant_id: RowId, ctx: CtxDep, db: SessionDep, _: CurrentAdmin) -> ParticipantOut:
    return participant_out(ctx, db, storage.get_participant(db, participant_id=participant_id))


@router.get("/participants/{participant_id}/trials", response_model=list[TrialOut])
def participant_trials(participant_id: RowId, db: SessionDep, _: CurrentAdmin) -> list[TrialOut]:
    storage.get_participant(db, participant_id=participant_id)
    return [trial_out(t) for t in storage.list_trials(db, participant_id=participant_id)]


@router.get("/participants/{participant_id}/questionnaires", response_model=list[QuestionnaireOut])
def participant_questionnaires(participant_id: RowId, db: SessionDep, _: CurrentAdmin) -> list[QuestionnaireOut]:
    """Every questionnaire the participant answered, with its answers and raw TLX."""
    p = storage.get_participant(db, participant_id=participant_id)
    return [QuestionnaireOut(**row) for row in answers.participant_answers(db, p)]


@router.post("/participants/{participant_id}/withdraw", response_model=ParticipantOut)
def withdraw(participant_id: RowId, body: WithdrawIn, ctx: CtxDep, db: SessionDep,
             admin: CurrentAdmin) -> ParticipantOut:
    """Withdraw a participant: a running trial stops and is kept as aborted; their data stay."""
    p = storage.get_participant(db, participant_id=participant_id)
    ctx.live.stop(p.id)
    ctx.flow.withdraw(db, p, reason=body.reason or "withdrawn by the experimenter", by=admin.username)
    db.refresh(p)
    return participant_out(ctx, db, p)


def trial_out(t) -> TrialOut:
    run = t.condition_run
    enum = lambda v: None if v is None else v.value  # noqa: E731
    return TrialOut(id=t.id, condition_id=run.condition_id, position=run.position, step_id=t.step_id,
                    trial_index=t.trial_index, kind=t.kind.value, attempt=t.attempt, status=t.status.value,
                    started_at=t.started_at, ended_at=t.ended_at, duration_s=t.duration_s, resets=t.resets,
                    gripper_toggles=t.gripper_toggles, grab_s=t.grab_s, pour_s=t.pour_s,
                    dispose_s=t.dispose_s, outcome=enum(t.outcome), override_outcome=enum(t.override_outcome),
                    override_by=t.override_by, override_note=t.override_note)
