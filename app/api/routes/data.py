"""The study's data for the experimenter: the CSV export as a zip, and the analysis report.

The report is HTML made of the study's data (labels, notes, codes a lab typed): it is
served under the report's own Content-Security-Policy (its inline style and embedded
figures, no script), with ``nosniff`` and no caching, as the dashboard's pages are.
"""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter, BackgroundTasks, HTTPException
from fastapi.responses import FileResponse, HTMLResponse
from starlette.concurrency import run_in_threadpool

from app import storage
from app.api.deps import CtxDep, CurrentAdmin, RowId, SessionDep
from app.api.routes.pages import PAGE_HEADERS
from analysis.errors import AnalysisError

router = APIRouter(prefix="/api/admin/data", tags=["admin: data"])


def study_name(db, study_id: int) -> str:
    return storage.get_study(db, study_id=study_id).name


@router.get("/studies/{study_id}/export.zip", response_class=FileResponse)
async def export_zip(study_id: RowId, ctx: CtxDep, db: SessionDep, background: BackgroundTasks,
                     _: CurrentAdmin) -> FileResponse:
    """The tidy CSVs of the study (participants, trials, questionnaire, events, samples) and
    their codebook, zipped; pseudonymous codes only."""
    from analysis.export import export_zip as make_zip

    name = study_name(db, study_id)
    try:
        path = await run_in_threadpool(make_zip, ctx.settings.database_url, study=name)
    except AnalysisError as exc:
        raise HTTPException(422, str(exc)) from None
    background.add_task(Path(path).unlink, missing_ok=True)
    return FileResponse(path, media_type="application/zip", filename=f"teleop-study-export-{study_id}.zip")


@router.get("/studies/{study_id}/report", response_class=HTMLResponse)
async def report(study_id: RowId, ctx: CtxDep, db: SessionDep, _: CurrentAdmin) -> HTMLResponse:
    """The analysis report of the study (statistics, figures), as one offline HTML page."""
    from analysis.report import render_report
    from analysis.tables import load_db

    name = study_name(db, study_id)

    def build() -> str:
        return render_report(load_db(ctx.settings.database_url, study=name), title=f"Study analysis: {name}")[0]

    from analysis.report import CONTENT_SECURITY_POLICY

    try:
        html = await run_in_threadpool(build)
    except AnalysisError as exc:
        raise HTTPException(422, f"no report yet: {exc}") from None
    return HTMLResponse(html, headers={**PAGE_HEADERS, "Content-Security-Policy": CONTENT_SECURITY_POLICY})
