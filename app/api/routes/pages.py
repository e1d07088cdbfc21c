"""The HTML pages and their static files (``frontend/``): the participant's page and the
experimenter's dashboard.

``/p/{token}`` is the participant's one page; the dashboard's pages under ``/admin/...``
are Jinja2 templates (asked for without a login, they redirect to the login and back);
``/static/...`` holds the CSS and JavaScript modules: no build step, nothing from
elsewhere, so the pages work offline. Their Content-Security-Policy allows this origin
only, but for the 3-D view's frame from the server's other name (it renders in a process
of its own). More: docs/design.md, "app/api/routes/pages.py".
"""

from __future__ import annotations

import mimetypes
from pathlib import Path
from urllib.parse import quote

import jinja2
from fastapi import APIRouter, HTTPException, Request
from fastapi.responses import FileResponse, HTMLResponse, RedirectResponse, Response

from app import storage
from app.api.deps import RowId, SessionDep, admin_token

router = APIRouter(include_in_schema=False)

FRONTEND = Path(__file__).resolve().parents[3] / "frontend"
STATIC = FRONTEND / "static"

CSP = ("default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' blob: data:; "
       "connect-src 'self'; frame-src 'self'; frame-ancestors 'self'; base-uri 'none'; "
       "form-action 'self'; object-src 'none'")
PAGE_HEADERS = {"Cache-Control": "no-store", "X-Content-Type-Options": "nosniff",
                "Referrer-Policy": "no-referrer", "Content-Security-Policy": CSP}
LOOPBACK_ALIAS = {"127.0.0.1": "localhost", "localhost": "127.0.0.1"}


def page_headers(request: Request) -> dict[str, str]:
    """PAGE_HEADERS, with the view's other address allowed as a frame source (only the viser
    relay's pages are framed): ``TELEOP_STUDY_VIEW_URL`` when it is set, else the other
    loopback name of this server when the page is asked for on a loopback name."""
    origin = request.app.state.ctx.settings.view_origin
    if origin is None:
        host, port = request.url.hostname, request.url.port
        alias = LOOPBACK_ALIAS.get(host or "")
        if alias is None:
            return PAGE_HEADERS
        origin = f"{request.url.scheme}://{alias}" + (f":{port}" if port else "")
    return {**PAGE_HEADERS, "Content-Security-Policy": CSP.replace("frame-src 'self'", f"frame-src 'self' {origin}")}
STATIC_HEADERS = {"Cache-Control": "no-cache", "X-Content-Type-Options": "nosniff"}

#: dashboard path -> page file under frontend/admin/
DASHBOARD = {
    "studies": "studies.html",
    "live": "live.html",
    "demonstrations": "demonstrations.html",
    "data": "data.html",
}


_TEMPLATES = jinja2.Environment(loader=jinja2.FileSystemLoader(FRONTEND / "admin"), autoescape=True,
                                undefined=jinja2.StrictUndefined)


def dashboard_template(name: str, request: Request) -> HTMLResponse:
    """A dashboard page rendered from its template (``frontend/admin/NAME``)."""
    try:
        html = _TEMPLATES.get_template(name).render()
    except jinja2.TemplateNotFound:
        raise HTTPException(500, f"the page admin/{name} is missing from frontend/") from None
    return HTMLResponse(html, headers=page_headers(request))


def page(name: str, request: Request) -> FileResponse:
    path = FRONTEND / name
    if not path.is_file():
        raise HTTPException(500, f"the page {name} is missing from frontend/")
    return FileResponse(path, media_type="text/html; charset=utf-8", headers=page_headers(request))


def logged_in(request: Request, db) -> bool:
    token = admin_token(request)
    if token is None:
        return False
    try:
        storage.admin_by_session_token(db, token=token)
    except storage.InvalidTokenError:
        return False
    return True


def dashboard_page(request: Request, db, name: str) -> Response:
    """The page, or a redirect to the login that comes back here."""
    if not logged_in(request, db):
        target = request.url.path + (f"?{request.url.query}" if request.url.query else "")
        return RedirectResponse(f"/admin/login?next={quote(target, safe='')}", status_code=303,
                                headers={"Cache-Control": "no-store"})
    return dashboard_template(name, request)


@router.get("/")
def home() -> RedirectResponse:
    return RedirectResponse("/admin/", status_code=307)


@router.get("/p/{token}")
def participant_page(token: str, request: Request) -> FileResponse:
    """The participant's page; whether the link is valid, its script learns from the API."""
    return page("participant.html", request)


@router.get("/admin")
@router.get("/admin/")
def admin_home() -> RedirectResponse:
    return RedirectResponse("/admin/studies", status_code=307)


@router.get("/admin/login")
def login_page(request: Request) -> FileResponse:
    return page("admin/login.html", request)


@router.get("/admin/studies/{study_id}")
def study_page(study_id: RowId, request: Request, db: SessionDep) -> Response:
    return dashboard_page(request, db, "study.html")


@router.get("/admin/participants/{participant_id}")
def participant_detail_page(participant_id: RowId, request: Request, db: SessionDep) -> Response:
    return dashboard_page(request, db, "participant.html")


@router.get("/admin/{name}")
def dashboard(name: str, request: Request, db: SessionDep) -> Response:
    if name not in DASHBOARD:
        raise HTTPException(404, f"no dashboard page {name!r}")
    return dashboard_page(request, db, DASHBOARD[name])


@router.get("/static/{asset:path}")
def static(asset: str) -> FileResponse:
    """A file of ``frontend/static`` (CSS, JavaScript modules, images)."""
    root = STATIC.resolve()
    path = (root / asset).resolve()
    if not path.is_relative_to(root) or not path.is_file():
        raise HTTPException(404, f"no such file: /static/{asset}")
    media_type = {".js": "text/javascript; charset=utf-8", ".mjs": "text/javascript; charset=utf-8",
                  ".css": "text/css; charset=utf-8", ".svg": "image/svg+xml"}.get(
        path.suffix, mimetypes.guess_type(path.name)[0] or "application/octet-stream")
    return FileResponse(path, media_type=media_type, headers=STATIC_HEADERS)
