"""Errors of the layers below, turned into HTTP answers with a message a person can act on."""

from __future__ import annotations

import logging

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse
from sqlalchemy.exc import DBAPIError, OperationalError

from app import storage
from app.live.errors import ConditionError, LiveError, MapReferenceError
from app.services.demos import DemoError
from study_protocol import ProtocolError, ResponseError, TransitionError

_STATUS: list[tuple[type[Exception], int]] = [
    (storage.InvalidTokenError, 404),
    (storage.NotFoundError, 404),
    (storage.DuplicateSubmissionError, 409),
    (storage.ParticipantWithdrawnError, 409),
    (storage.ConflictError, 409),
    (storage.InvalidValueError, 422),
    (TransitionError, 409),
    (ResponseError, 422),
    (ProtocolError, 422),
    (MapReferenceError, 422),
    (ConditionError, 503),
    (LiveError, 409),
    (DemoError, 422),
]


log = logging.getLogger(__name__)

DATABASE_AWAY = ("the database cannot be reached right now (or is busy); nothing was changed. Running "
                 "trials go on and keep their samples; try again in a moment")


def status_of(exc: Exception) -> int:
    for kind, code in _STATUS:
        if isinstance(exc, kind):
            return code
    return 500


def install_error_handlers(app: FastAPI) -> None:
    async def handle(_request: Request, exc: Exception) -> JSONResponse:
        body: dict = {"detail": str(exc)}
        if isinstance(exc, ResponseError):
            body["problems"] = [{"item": item, "message": msg} for item, msg in exc.problems]
        return JSONResponse(body, status_code=status_of(exc))

    for kind in (storage.StorageError, ProtocolError, LiveError, DemoError):
        app.add_exception_handler(kind, handle)

    async def database_away(_request: Request, exc: Exception) -> JSONResponse:
        """The database away or busy (stopped, the network gone, SQLite locked: the driver's
        OperationalError, or a connection lost mid-request) is a 503 that a page can explain
        and retry, not an internal error; any other driver error stays a 500."""
        if isinstance(exc, OperationalError) or (isinstance(exc, DBAPIError) and exc.connection_invalidated):
            log.warning("a request found the database away: %s", str(exc).splitlines()[0][:200])
            return JSONResponse({"detail": DATABASE_AWAY}, status_code=503, headers={"Retry-After": "2"})
        log.exception("database error", exc_info=exc)
        return JSONResponse({"detail": "Internal Server Error"}, status_code=500)

    app.add_exception_handler(DBAPIError, database_away)

