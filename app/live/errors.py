"""Exceptions of the live session runtime (:mod:`app.live`)."""

from __future__ import annotations


class LiveError(Exception):
    """Base of every error raised by :mod:`app.live`."""


class InputError(LiveError, ValueError):
    """A participant's WebSocket message that is refused: ``code`` is a short machine
    name (``bad_json``, ``bad_field``, ...), ``message`` says what is wrong and where."""

    def __init__(self, code: str, message: str) -> None:
        super().__init__(message)
        self.code = code
        self.message = message

    def __reduce__(self):  # pickled to a session's worker process (app.live.worker)
        return type(self), (self.code, self.message)

    def to_message(self) -> dict[str, str]:
        """The error as the JSON object sent back to the client."""
        return {"type": "error", "code": self.code, "message": self.message}


class ConditionError(LiveError, ValueError):
    """A condition that cannot be run (no map given, the map folder cannot be loaded)."""


class MapReferenceError(ConditionError):
    """A condition's map reference that leads outside the server's map root: the protocol's
    fault (refused with 422), said without telling what exists on the server."""


class TrialError(LiveError, RuntimeError):
    """A trial command that does not fit the session's state (pause with no trial running,
    start while one runs)."""


class SessionClosedError(LiveError, RuntimeError):
    """The session runtime (or the registry) was closed; it accepts no more commands."""


class TooManySessionsError(LiveError, RuntimeError):
    """The registry holds its maximum number of live sessions."""
