"""Small endpoints the experimenter's dashboard needs beside the resource APIs: a QR code of
a participant's link as SVG (made here with ``segno``, so the dashboard loads no script
from elsewhere), starting a participant's trial from the dashboard, the live table's rows,
the Data page's tools, and where participant links point with their warnings.
The routes one by one: docs/design.md, "app/api/routes/dashboard.py".
"""

from __future__ import annotations

import importlib.util
import io

import segno
from fastapi import APIRouter, Request
from fastapi.responses import Response
from pydantic import Field

from app import storage
from app.api.deps import CtxDep, CurrentAdmin, RowId, SessionDep
from app.api.link_address import link_base, link_warnings
from app.api.routes.live import live_sessions
from app.api.schemas import Strict

router = APIRouter(prefix="/api/admin", tags=["admin: dashboard"])


class QrIn(Strict):
    text: str = Field(min_length=1, max_length=2000)


@router.post("/qr", response_class=Response,
             responses={200: {"content": {"image/svg+xml": {}}, "description": "the QR code as SVG"}})
def qr_code(body: QrIn, _: CurrentAdmin) -> Response:
    """The QR code of ``text`` as an SVG image (dark modules on white, a quiet zone of 4)."""
    out = io.BytesIO()
    segno.make(body.text, error="m").save(out, kind="svg", scale=6, dark="#000", light="#fff", xmldecl=False,
                                          title="QR code of a participant's link")
    return Response(out.getvalue(), media_type="image/svg+xml", headers={"Cache-Control": "no-store"})


@router.post("/participants/{participant_id}/start-trial")
def start_trial(participant_id: RowId, ctx: CtxDep, db: SessionDep, _: CurrentAdmin) -> dict:
    """Start the participant's current trial (409 if their current step is not a trial
    waiting to start)."""
    p = storage.get_participant(db, participant_id=participant_id)
    where = ctx.flow.where(db, p)
    step = where.step
    if where.state.status != "active" or step is None or step.kind != "trial" or where.state.running:
        raise storage.ConflictError("this participant has no trial waiting to start")
    where = ctx.live.start_trial(db, p, step.id)
    return {"participant_id": p.id, "step": where.state.step, "running": where.state.running}


@router.get("/dashboard/live")
def live_details(ctx: CtxDep, db: SessionDep, admin: CurrentAdmin) -> dict:
    """``GET /api/admin/live`` with label, trial_index, trials_in_condition, trial_kind,
    duration_s and resets (of the running trial, from its reset events) per session."""
    out = live_sessions(ctx, db, admin)
    for session in out["sessions"]:
        p = storage.get_participant(db, participant_id=session["participant_id"])
        where = ctx.flow.where(db, p)
        step = where.step
        trials = ([x for x in where.plan.condition_steps(step.condition_id) if x.kind == "trial"]
                  if step is not None and step.condition_id else [])
        session.update(label=None if step is None else step.condition_label,
                       kind=None if step is None else step.kind,
                       position=None if step is None else step.position,
                       trial_index=None if step is None else step.trial_index,
                       trials_in_condition=len(trials) or None,
                       trial_kind=None if step is None else step.trial_kind,
                       duration_s=None if step is None else step.duration_s,
                       session_status=where.state.status)
        trial_id = session.get("trial_id")
        session["resets"] = (None if trial_id is None else
                             sum(1 for e in storage.list_events(db, participant_id=p.id, kind="reset")
                                 if e.trial_id == trial_id))
    return out


def _has_module(name: str) -> bool:
    try:
        return importlib.util.find_spec(name) is not None
    except ModuleNotFoundError:
        return False


@router.get("/dashboard/data")
def data_tools(_: CurrentAdmin) -> dict:
    """Which of the analysis tools exist in this installation."""
    return {"export": _has_module("analysis.export"), "report": _has_module("analysis.report")}


@router.get("/dashboard/links")
def links(request: Request, ctx: CtxDep, _: CurrentAdmin) -> dict:
    """Where participant links point (``base``), whether TELEOP_STUDY_PUBLIC_URL sets it,
    and what would keep participants on other machines from using them (``warnings``)."""
    base = link_base(request, ctx.settings)
    return {"base": base, "public_url_set": ctx.settings.public_url is not None, "warnings": link_warnings(base)}
