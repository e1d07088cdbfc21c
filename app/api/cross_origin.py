"""Refuse writes to the experimenter's API that a page of another origin makes the
browser send (cross-site request forgery).

``SameSite=Strict`` alone lets a page on another port of the same host through, so every
state-changing ``/api/admin`` request and the handshake of the experimenter's sockets is
checked as Go's ``net/http.CrossOriginProtection`` does: an allowed origin
(``TELEOP_STUDY_ALLOWED_ORIGINS``), else ``Sec-Fetch-Site``, else ``Origin`` or ``Referer``
against ``Host``; a request with none of these headers is a script and passes.
The rules in order, and why no token: docs/design.md, "app/api/cross_origin.py".
"""

from __future__ import annotations

from collections.abc import Iterable
from urllib.parse import urlsplit

from starlette.datastructures import Headers
from starlette.responses import JSONResponse, PlainTextResponse
from starlette.types import ASGIApp, Receive, Scope, Send
from starlette.websockets import WebSocket

SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})
GUARDED_HTTP_PREFIX = "/api/admin/"
GUARDED_WS_PREFIXES = ("/ws/demo/", "/ws/admin/")  # sockets the admin cookie authorises
MAX_QUOTED = 100  # characters of a refused Origin quoted back


def _host_of(url: str) -> str | None:
    """``"http://127.0.0.1:9999/x"`` -> ``"127.0.0.1:9999"`` (None for ``null`` or junk)."""
    try:
        parts = urlsplit(url)
    except ValueError:
        return None
    return parts.netloc.lower() if parts.scheme in ("http", "https") and parts.netloc else None


def _origin_of(url: str) -> str:
    parts = urlsplit(url)
    return f"{parts.scheme}://{parts.netloc}".lower()


def refusal(headers: Headers, allowed_origins: frozenset[str]) -> str | None:
    """Why a state-changing request with these headers is refused, or None to let it by."""
    origin, site, referer = headers.get("origin"), headers.get("sec-fetch-site"), headers.get("referer")
    if origin is not None and origin.lower().rstrip("/") in allowed_origins:
        return None
    host = headers.get("host", "").lower()
    came_from = origin or referer
    if site is not None:
        if site.lower() in ("same-origin", "none"):
            return None
        problem = f"it came from a page of another origin (Sec-Fetch-Site: {site[:20]}"
        problem += f", Origin {came_from[:MAX_QUOTED]})" if came_from else ")"
    elif origin is not None:
        if _host_of(origin) == host:
            return None
        problem = f"it came from a page of another origin ({origin[:MAX_QUOTED]})"
    elif referer is not None:
        if _host_of(referer) == host or _origin_of(referer) in allowed_origins:
            return None
        problem = f"it came from a page of another origin (Referer {referer[:MAX_QUOTED]})"
    else:
        return None  # no browser sends none of them: a script without anyone's cookie
    return (f"refused: {problem}, not from this server's own pages, and would act with the "
            "experimenter's login. If the dashboard is reached at that address (a proxy), "
            "add it to TELEOP_STUDY_ALLOWED_ORIGINS")


class CrossOriginGuard:
    """Pure ASGI middleware: a refused admin write is a 403 with the reason, a refused
    recording-socket handshake is refused with 403; everything else passes untouched."""

    def __init__(self, app: ASGIApp, allowed_origins: Iterable[str] = ()) -> None:
        self.app = app
        self.allowed_origins = frozenset(o.lower().rstrip("/") for o in allowed_origins)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        path = scope.get("path", "")
        guarded = (scope["type"] == "http" and path.startswith(GUARDED_HTTP_PREFIX)
                   and scope["method"] not in SAFE_METHODS) or \
                  (scope["type"] == "websocket" and path.startswith(GUARDED_WS_PREFIXES))
        reason = refusal(Headers(scope=scope), self.allowed_origins) if guarded else None
        if reason is None:
            await self.app(scope, receive, send)
        elif scope["type"] == "http":
            await JSONResponse({"detail": reason}, status_code=403)(scope, receive, send)
        else:
            websocket = WebSocket(scope, receive, send)
            try:
                await websocket.send_denial_response(PlainTextResponse(reason, status_code=403))
            except RuntimeError:  # the server cannot send an HTTP answer to a handshake
                await websocket.close(code=1008, reason="refused: another origin")
