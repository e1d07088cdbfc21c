"""Errors of the layers below, turned into HTTP answers with a message a person can act on."""

from __future__ import annotations

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse

from app import storage
from app.live.errors import ConditionError, LiveError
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
    (ConditionError, 503),
    (LiveError, 409),
    (DemoError, 422),
]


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
