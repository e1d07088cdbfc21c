"""Errors of the layers below, turned into HTTP answers with a message a person can act on."""

from __future__ import annotations

import json
import logging
from typing import Any

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from sqlalchemy.exc import DBAPIError, OperationalError
from starlette.exceptions import HTTPException as StarletteHTTPException

from app import storage
from app.live.errors import ConditionError, LiveError, MapReferenceError
from app.robot.errors import RobotError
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
    (RobotError, 503),  # no robot answers, or franky is missing: the message says what to check
]


log = logging.getLogger(__name__)

DATABASE_AWAY = ("the database cannot be reached right now (or is busy); nothing was changed. Running "
                 "trials go on and keep their samples; try again in a moment")


#: a 422 quotes at most this much of each bad value [characters] ...
MAX_ECHO_CHARS = 200
#: ... and lists at most this many problems (a body of 100,000 bad items is not echoed item by item)
MAX_LISTED_ERRORS = 20


def excerpt(value: Any, limit: int = MAX_ECHO_CHARS) -> Any:
    """``value`` as a 422 may quote it: unchanged when its JSON is short, else the start of
    that JSON with how long it was (``'{"a": "xxx... (5000003 characters in all)'``)."""
    try:
        text = json.dumps(jsonable_encoder(value), ensure_ascii=False)
    except (TypeError, ValueError):
        text = repr(value)
    if len(text) <= limit:
        return value
    return f"{text[:limit]}... ({len(text)} characters in all)"


def trimmed_validation_errors(errors: list[dict]) -> list[dict]:
    """The first :data:`MAX_LISTED_ERRORS` errors, each quoting at most an excerpt of its
    ``input`` and of each value of its ``ctx`` (which stays an object, as the schema says)."""
    out = []
    for error in errors[:MAX_LISTED_ERRORS]:
        error = dict(error)
        if "input" in error:
            error["input"] = excerpt(error["input"])
        if isinstance(error.get("ctx"), dict):
            error["ctx"] = {key: excerpt(value) for key, value in error["ctx"].items()}
        out.append(error)
    if len(errors) > MAX_LISTED_ERRORS:
        out.append({"type": "too_many_errors", "loc": [], "input": None,
                    "msg": f"and {len(errors) - MAX_LISTED_ERRORS} more problems not listed"})
    return out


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

    for kind in (storage.StorageError, ProtocolError, LiveError, DemoError, RobotError):
        app.add_exception_handler(kind, handle)

    async def invalid_request(_request: Request, exc: RequestValidationError) -> JSONResponse:
        """FastAPI's 422, but quoting only an excerpt of what was sent: a 5 MB body is
        not sent back."""
        return JSONResponse({"detail": jsonable_encoder(trimmed_validation_errors(list(exc.errors())))},
                            status_code=422)

    # Starlette types a handler as taking any Exception, though it passes only the class it is registered for
    app.add_exception_handler(RequestValidationError, invalid_request)  # type: ignore[arg-type]

    async def too_large(request: Request, _exc: StarletteHTTPException) -> JSONResponse:
        """The body limit (``FastAPI(max_body_size=...)``) stopped reading a request."""
        limit = request.app.max_body_size
        return JSONResponse({"detail": f"the request body is larger than the server accepts "
                                       f"({limit} bytes, TELEOP_STUDY_MAX_BODY_BYTES); nothing was changed"},
                            status_code=413, headers={"Connection": "close"})

    app.add_exception_handler(413, too_large)  # type: ignore[arg-type]  # as above: an HTTPException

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

