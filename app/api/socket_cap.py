"""At most a few WebSockets per participant link at once.

A second tab, and a reconnecting page whose dead connection the server has not noticed
yet, are all a link needs; past the cap (``TELEOP_STUDY_MAX_SOCKETS_PER_LINK``) a connection
is accepted only to be closed at once with :data:`LINK_BUSY` and a reason the page can
show, so one token cannot cost hundreds of handshakes. :func:`capped_per_link` wraps the
socket's handler; :class:`LinkSockets` counts. More: docs/design.md, "app/api/socket_cap.py".
"""

from __future__ import annotations

import functools
from collections import Counter
from collections.abc import Awaitable, Callable

from fastapi import WebSocket

#: close code of a connection refused because its link has too many already (as HTTP 429)
LINK_BUSY = 4429


class LinkSockets:
    """How many connections each link (its token) has opening or open, up to ``cap``.

    Only touched from the event loop (the handlers are async), so it needs no lock.
    """

    def __init__(self, cap: int) -> None:
        self.cap = cap
        self._open: Counter[str] = Counter()

    def take(self, link: str) -> bool:
        """Count one more connection of ``link``; False (nothing counted) at the cap."""
        if self._open[link] >= self.cap:
            return False
        self._open[link] += 1
        return True

    def release(self, link: str) -> None:
        self._open[link] -= 1
        if self._open[link] <= 0:
            del self._open[link]

    def count(self, link: str) -> int:
        return self._open.get(link, 0)


def busy_reason(cap: int) -> str:
    """The close reason (a close frame carries at most 123 bytes)."""
    return f"this study link is open in {cap} tabs or windows already; close one to connect here"


def capped_per_link(handler: Callable[[WebSocket, str], Awaitable[None]]
                    ) -> Callable[[WebSocket, str], Awaitable[None]]:
    """Wrap a ``handler(websocket, token)`` route: it runs only while the link has fewer
    than the cap of connections; the others are closed with :data:`LINK_BUSY`."""

    @functools.wraps(handler)  # FastAPI reads the parameters through __wrapped__
    async def capped(websocket: WebSocket, token: str) -> None:
        sockets: LinkSockets = websocket.app.state.link_sockets
        if not sockets.take(token):
            # accepted only to be closed: a refused handshake could not carry the reason
            await websocket.accept()
            await websocket.close(code=LINK_BUSY, reason=busy_reason(sockets.cap))
            return
        try:
            await handler(websocket, token)
        finally:
            sockets.release(token)

    return capped
