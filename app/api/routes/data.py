"""The study's data for the experimenter: the CSV export as a zip, and the analysis report.

The report is HTML made of the study's data (labels, notes, codes a lab typed): it is
served under the report's own Content-Security-Policy (its inline style and embedded
figures, no script), with ``nosniff`` and no caching, as the dashboard's pages are.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

from fastapi import APIRouter, BackgroundTasks, HTTPException, Query
from fastapi.responses import FileResponse, HTMLResponse

from analysis.errors import AnalysisError
from app import storage
from app.api.deps import CtxDep, CurrentAdmin, RowId, SessionDep
from app.api.routes.pages import PAGE_HEADERS

router = APIRouter(prefix="/api/admin/data", tags=["admin: data"])


def study_name(db, study_id: int) -> str:
    return storage.get_study(db, study_id=study_id).name


# plain functions: FastAPI runs them in its thread pool, so their database and file work
# never holds up the event loop
@router.get("/studies/{study_id}/export.zip", response_class=FileResponse)
def export_zip(study_id: RowId, ctx: CtxDep, db: SessionDep, background: BackgroundTasks,
               _: CurrentAdmin, include_withdrawn: Annotated[bool, Query(
                   description="also the data of participants who withdrew (their rows have "
                               "withdrawn = 1)")] = False) -> FileResponse:
    """The tidy CSVs of the study (participants, trials, questionnaire, events, samples) and
    their codebook, zipped; pseudonymous codes only."""
    from analysis.export import export_zip as make_zip

    name = study_name(db, study_id)
    try:
        path = make_zip(ctx.settings.database_url, study=name, include_withdrawn=include_withdrawn)
    except AnalysisError as exc:
        raise HTTPException(422, str(exc)) from None
    background.add_task(Path(path).unlink, missing_ok=True)
    return FileResponse(path, media_type="application/zip", filename=f"teleop-study-export-{study_id}.zip")


@router.get("/studies/{study_id}/report", response_class=HTMLResponse)
def report(study_id: RowId, ctx: CtxDep, db: SessionDep, _: CurrentAdmin) -> HTMLResponse:
    """The analysis report of the study (statistics, figures), as one offline HTML page."""
    from analysis.report import CONTENT_SECURITY_POLICY, render_report
    from analysis.tables import load_db

    name = study_name(db, study_id)
    try:
        html = render_report(load_db(ctx.settings.database_url, study=name), title=f"Study analysis: {name}")[0]
    except AnalysisError as exc:
        raise HTTPException(422, f"no report yet: {exc}") from None
    return HTMLResponse(html, headers={**PAGE_HEADERS, "Content-Security-Policy": CONTENT_SECURITY_POLICY})
