"""The participant's API: where they are in the study, and each step they take.

Everything here is reached with the token of the participant's own link and
shows only what a participant may see: the condition's label, never its id,
map or variant (single-blind).
"""

from __future__ import annotations

from fastapi import APIRouter

from app.api.deps import CtxDep, CurrentParticipant, SessionDep
from app.api.schemas import AnswersIn, InstrumentOut, StateOut, StepOut
from app.services.flow import Where
from study_protocol import get_instrument

router = APIRouter(prefix="/api/p/{token}", tags=["participant"])


def next_words(where: Where) -> str:
    """What comes next, in plain words, naming the condition by its label only."""
    s, step = where.state, where.step
    if s.status == "withdrawn":
        return "You have left the study. Thank you for your time."
    if s.status == "complete" or step is None:
        return "The study is complete. Thank you!"
    if step.kind == "consent":
        return "Please read the information and give your consent to begin."
    if step.kind == "final":
        return "That was the last part. Press Finish to end the study."
    if step.kind == "questionnaire":
        return f"A few questions about {step.condition_label}. Take as long as you need."
    kind = "practice" if step.trial_kind == "training" else "test"
    if s.running:
        return f"{step.condition_label}: {kind} trial {step.trial_index} is running."
    again = " again (the last attempt was interrupted)" if s.attempt else ""
    assert step.condition_id is not None  # a trial step
    return (f"{step.condition_label}: {kind} trial {step.trial_index} of "
            f"{len([x for x in where.plan.condition_steps(step.condition_id) if x.kind == 'trial'])}, "
            f"{step.duration_s:g} seconds. Press Start when you are ready{again}.")


def state_out(ctx, where: Where, participant_id: int) -> StateOut:
    step = where.step
    out_step = None
    if step is not None:
        positions = {x.position for x in where.plan.steps if x.position is not None}
        trials = ([x for x in where.plan.condition_steps(step.condition_id) if x.kind == "trial"]
                  if step.condition_id else [])
        out_step = StepOut(id=step.id, kind=step.kind, label=step.condition_label, position=step.position,
                           conditions=len(positions), trial_index=step.trial_index,
                           trials_in_condition=len(trials) or None, trial_kind=step.trial_kind,
                           duration_s=step.duration_s, instrument=step.instrument)
    live = ctx.live.participant_status(participant_id)
    return StateOut(status=where.state.status, step=out_step, attempt=where.state.attempt,
                    running=where.state.running, next=next_words(where),
                    view=ctx.live.view_path(participant_id), live=live,
                    robot=ctx.live.runtime_config.robot is not None)


@router.get("/state", response_model=StateOut)
def state(participant: CurrentParticipant, ctx: CtxDep, db: SessionDep) -> StateOut:
    """Where the participant is; a reload or a new tab picks up here."""
    return state_out(ctx, ctx.flow.where(db, participant), participant.id)


@router.post("/consent", response_model=StateOut)
def consent(participant: CurrentParticipant, ctx: CtxDep, db: SessionDep) -> StateOut:
    return state_out(ctx, ctx.flow.consent(db, participant), participant.id)


@router.post("/trials/{step_id}/start", response_model=StateOut)
def start_trial(step_id: str, participant: CurrentParticipant, ctx: CtxDep, db: SessionDep) -> StateOut:
    """Start the current trial: the scene resets and the server's clock starts."""
    where = ctx.live.start_trial(db, participant, step_id)
    return state_out(ctx, where, participant.id)


@router.get("/instruments/{instrument}", response_model=InstrumentOut)
def instrument(instrument: str, participant: CurrentParticipant) -> InstrumentOut:
    """The questions of an instrument (``nasa_tlx``, ``likert``), with their scale and anchors."""
    i = get_instrument(instrument)
    return InstrumentOut(id=i.id, title=i.title, instructions=i.instructions, minimum=i.minimum,
                         maximum=i.maximum, step=i.step, items=[item.model_dump() for item in i.items])


@router.post("/questionnaires/{step_id}", response_model=StateOut)
def submit(step_id: str, body: AnswersIn, participant: CurrentParticipant, ctx: CtxDep,
           db: SessionDep) -> StateOut:
    """Submit the answers of the current questionnaire; every item is required."""
    return state_out(ctx, ctx.flow.submit(db, participant, step_id, body.answers), participant.id)


@router.post("/finish", response_model=StateOut)
def finish(participant: CurrentParticipant, ctx: CtxDep, db: SessionDep) -> StateOut:
    where = ctx.flow.finish(db, participant)
    ctx.live.stop(participant.id)
    return state_out(ctx, where, participant.id)


@router.post("/withdraw", response_model=StateOut)
def withdraw(participant: CurrentParticipant, ctx: CtxDep, db: SessionDep) -> StateOut:
    """Leave the study at any point; what was recorded so far is kept."""
    ctx.live.stop(participant.id)
    return state_out(ctx, ctx.flow.withdraw(db, participant, reason="withdrawn by the participant"),
                     participant.id)
