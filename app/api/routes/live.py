"""The experimenter's view of live sessions: status; pause, resume or abort a trial; mark its
subtasks; recover a real arm's error; close a session."""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter

from app import storage
from app.api.deps import CtxDep, CurrentAdmin, RowId, SessionDep
from app.api.routes.studies import trial_out
from app.api.schemas import OverrideIn, TrialOut

router = APIRouter(prefix="/api/admin", tags=["admin: live"])


@router.get("/live")
def live_sessions(ctx: CtxDep, db: SessionDep, _: CurrentAdmin) -> dict:
    """Every live session: participant, step, time left, subtasks, loop health; and the sample writer."""
    out = []
    for study in storage.list_studies(db):
        for p in storage.list_participants(db, study_id=study.id):
            status = ctx.live.status_of(p.id)
            if status is None:
                continue
            where = ctx.flow.where(db, p)
            step = where.step
            out.append({"participant_id": p.id, "code": p.code, "study_id": study.id, "step": where.state.step,
                        "condition_id": None if step is None else step.condition_id,
                        "attempt": where.state.attempt, **status})
    return {"sessions": out, "sample_writer": ctx.live.writer_status()}


@router.post("/participants/{participant_id}/trial/{command}", status_code=204)
def control_trial(participant_id: RowId, command: Literal["pause", "resume", "abort"], ctx: CtxDep,
                  db: SessionDep, _: CurrentAdmin) -> None:
    """Pause, resume or abort the participant's running trial (an aborted trial is offered again)."""
    storage.get_participant(db, participant_id=participant_id)
    ctx.live.control(participant_id, command)


@router.post("/participants/{participant_id}/trial/mark/{subtask}", status_code=204)
def mark_subtask(participant_id: RowId, subtask: Literal["grab", "pour", "dispose"], ctx: CtxDep,
                 db: SessionDep, _: CurrentAdmin) -> None:
    """Mark a subtask done now in the participant's running trial (a real arm has no
    detectors; in simulation this corrects one): the outcome follows from the marks."""
    storage.get_participant(db, participant_id=participant_id)
    ctx.live.mark(participant_id, subtask)


@router.post("/participants/{participant_id}/robot/recover", status_code=204)
def recover_robot(participant_id: RowId, ctx: CtxDep, db: SessionDep, _: CurrentAdmin) -> None:
    """Clear the robot's error (a reflex, a lost connection) once the experimenter has seen to
    the arm; the trial it ended is offered again."""
    storage.get_participant(db, participant_id=participant_id)
    ctx.live.recover(participant_id)


@router.post("/participants/{participant_id}/live/close", status_code=204)
def close_live_session(participant_id: RowId, ctx: CtxDep, db: SessionDep, _: CurrentAdmin) -> None:
    """Close the participant's live session and end its worker (a running trial ends as aborted
    and is offered again); their page starts a new one when it comes back."""
    storage.get_participant(db, participant_id=participant_id)
    if not ctx.live.close_session(participant_id, "closed by the experimenter"):
        raise storage.NotFoundError("this participant has no live session")


@router.post("/trials/{trial_id}/override", response_model=TrialOut)
def override(trial_id: RowId, body: OverrideIn, db: SessionDep, admin: CurrentAdmin) -> TrialOut:
    """Correct a trial's outcome; the automatic one is kept beside it, with who, when and why."""
    return trial_out(storage.override_outcome(db, trial_id=trial_id, outcome=body.outcome, by=admin.username,
                                              note=body.note))
