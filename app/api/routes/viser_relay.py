"""The live 3-D view of a session through the app's one public port.

Each live session runs its own viser server on a loopback port (viser is not ASGI). This
router serves viser's client build at ``/viser/{session}/`` and relays the page's
WebSocket to that server, frames unchanged; the loopback port never reaches the client.
Serve it without WebSocket compression: viser's frames are zstd compressed already.
More: docs/design.md, "app/api/routes/viser_relay.py".
"""

from __future__ import annotations

import asyncio
import contextlib
import inspect
import logging
import mimetypes
from collections.abc import Awaitable, Callable
from pathlib import Path
from urllib.parse import quote

import viser
import websockets
from fastapi import APIRouter, HTTPException, Request, WebSocket
from fastapi.responses import FileResponse, PlainTextResponse, RedirectResponse, Response
from starlette.concurrency import run_in_threadpool
from starlette.websockets import WebSocketDisconnect

log = logging.getLogger(__name__)

CLIENT_BUILD = Path(viser.__file__).resolve().parent / "client" / "build"
SUBPROTOCOL_PREFIX = "viser-v"
#: where a session's viser server listens: a loopback port, or (host, port) on another machine
ViewAddress = int | tuple[str, int]
PortLookup = Callable[[str], "ViewAddress | None | Awaitable[ViewAddress | None]"]
PAGE_HEADERS = {"Cache-Control": "no-cache", "X-Content-Type-Options": "nosniff", "Referrer-Policy": "no-referrer"}
_UNSENDABLE = {1005: 1000, 1006: 1011, 1015: 1011}  # close codes a server may not send, and what to send instead


def close_code(code: int | None) -> int:
    """A close code that may be sent on a WebSocket for one received (or None)."""
    if code is None:
        return 1000
    code = _UNSENDABLE.get(code, code)
    return code if 1000 <= code <= 1014 or 3000 <= code <= 4999 else 1011


async def _port(get_port: PortLookup, session: str) -> ViewAddress | None:
    """The lookup may be sync (run in the thread pool: it may touch the database) or async."""
    if inspect.iscoroutinefunction(get_port):
        return await get_port(session)
    result = await run_in_threadpool(get_port, session)
    return await result if inspect.isawaitable(result) else result


async def _deny(websocket: WebSocket, status: int, detail: str) -> None:
    """Refuse a WebSocket handshake with an HTTP status (or a close frame if the server
    cannot send one)."""
    try:
        await websocket.send_denial_response(PlainTextResponse(detail, status_code=status))
    except RuntimeError:
        await websocket.close(code=1008, reason=detail[:120])


async def relay(websocket: WebSocket, address: ViewAddress) -> None:
    """Carry frames between ``websocket`` (accepted here) and the viser server at
    ``address`` (``ws://127.0.0.1:{port}``, or a session's host on another machine) until
    either side closes; the other side is then closed with the same code."""
    host, port = ("127.0.0.1", address) if isinstance(address, int) else address
    asked = [p for p in websocket.scope.get("subprotocols", []) if p.startswith(SUBPROTOCOL_PREFIX)]
    if not asked:
        await _deny(websocket, 400, f"a viser client asks for the {SUBPROTOCOL_PREFIX}<version> subprotocol")
        return
    try:
        upstream = await websockets.connect(
            f"ws://{host}:{port}", subprotocols=[websockets.Subprotocol(p) for p in asked],
            compression=None, max_size=None, open_timeout=5, ping_interval=None)
    except (OSError, TimeoutError, websockets.InvalidHandshake) as exc:
        log.warning("viser relay: cannot reach the session's viewer: %s", exc)
        await _deny(websocket, 502, "the live view is not available")
        return
    await websocket.accept(subprotocol=upstream.subprotocol)

    async def to_upstream() -> int:
        while True:
            message = await websocket.receive()
            if message["type"] == "websocket.disconnect":
                return int(message.get("code") or 1000)
            data = message.get("bytes")
            if data is None:
                data = message.get("text")
            if data is not None:
                await upstream.send(data)

    async def to_client() -> None:
        async for data in upstream:
            if isinstance(data, bytes):
                await websocket.send_bytes(data)
            else:
                await websocket.send_text(data)

    client_side = asyncio.create_task(to_upstream())
    server_side = asyncio.create_task(to_client())
    try:
        done, _ = await asyncio.wait({client_side, server_side}, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for task in (client_side, server_side):
            task.cancel()
        results = await asyncio.gather(client_side, server_side, return_exceptions=True)
    if client_side in done and not isinstance(results[0], BaseException):
        await upstream.close(code=close_code(results[0]))  # the browser left: tell viser
        return
    await upstream.close()
    if server_side in done and isinstance(results[1], (WebSocketDisconnect, OSError)):
        return  # sending to the browser failed: it is gone
    with contextlib.suppress(RuntimeError, WebSocketDisconnect, OSError):
        await websocket.close(code=close_code(upstream.close_code), reason=(upstream.close_reason or "")[:120])


def with_head_script(html: bytes, src: str) -> bytes:
    """``html`` with ``<script src=src>`` first in its head, so that it runs before the page's
    own scripts (ValueError if the page has no ``<head>``)."""
    marker = b"<head>"
    at = html.find(marker)
    if at < 0:
        raise ValueError("the viewer page has no <head> to put the view reporter into")
    tag = f'<script src="{src}"></script>'.encode()
    return html[:at + len(marker)] + tag + html[at + len(marker):]


def viser_relay_router(get_port: PortLookup, *, prefix: str = "/viser",
                       client_build: Path = CLIENT_BUILD, head_script: str | None = None) -> APIRouter:
    """Routes under ``{prefix}/{session}/``: the client page, its assets (if a build has
    any besides index.html) and the WebSocket relay. ``get_port(session)`` gives the
    loopback port of the session's viser server, or None for an unknown (or
    forbidden) session. ``head_script``: the path of a script the page runs first (the
    app's view reporter, ``frontend/static/js/view-reporter.js``)."""
    root = client_build.resolve()
    index = root / "index.html"
    if not index.is_file():
        raise FileNotFoundError(f"viser's client build is missing: {index} (reinstall viser)")
    html = index.read_bytes()
    if head_script is not None:
        html = with_head_script(html, head_script)
    router = APIRouter(tags=["live view"])

    async def known(session: str) -> ViewAddress:
        port = await _port(get_port, session)
        if port is None:
            raise HTTPException(404, "no live view for this session")
        return port

    @router.get(prefix + "/{session}", include_in_schema=False)
    async def page_without_slash(session: str, request: Request) -> Response:
        await known(session)
        query = f"?{request.url.query}" if request.url.query else ""
        return RedirectResponse(f"{quote(session, safe='')}/{query}", status_code=307)  # relative: any mount

    @router.get(prefix + "/{session}/")
    async def page(session: str) -> Response:
        """The viser client page of a live session."""
        await known(session)
        return Response(html, media_type="text/html; charset=utf-8", headers=PAGE_HEADERS)

    @router.get(prefix + "/{session}/{asset:path}", include_in_schema=False)
    async def asset(session: str, asset: str) -> Response:
        await known(session)
        path = (root / asset).resolve()
        if not path.is_relative_to(root) or not path.is_file():
            raise HTTPException(404, f"no such file in the viewer: {asset}")
        media_type = mimetypes.guess_type(path.name)[0] or "application/octet-stream"
        return FileResponse(path, media_type=media_type, headers=PAGE_HEADERS)

    async def websocket_relay(websocket: WebSocket, session: str) -> None:
        port = await _port(get_port, session)
        if port is None:
            await _deny(websocket, 404, "no live view for this session")
            return
        await relay(websocket, port)

    router.add_api_websocket_route(prefix + "/{session}", websocket_relay)
    router.add_api_websocket_route(prefix + "/{session}/", websocket_relay)
    return router
