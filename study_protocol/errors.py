"""One exception hierarchy for ``study_protocol``: every error says what is wrong and where."""

from __future__ import annotations

from dataclasses import dataclass


class ProtocolError(ValueError):
    """Base of every error raised by :mod:`study_protocol`."""


@dataclass(frozen=True)
class Issue:
    """One problem in a protocol file.

    ``line`` is 1-based (``None`` when the protocol did not come from a file) and
    ``field`` is a path such as ``conditions[2].speed_gain`` (empty for the whole file).
    """

    source: str
    line: int | None
    field: str
    message: str

    def __str__(self) -> str:
        where = self.source if self.line is None else f"{self.source} line {self.line}"
        return f"{where}, {self.field}: {self.message}" if self.field else f"{where}: {self.message}"


class ProtocolFileError(ProtocolError):
    """A protocol file that cannot be read, parsed or validated.

    The message has one line per issue, like
    ``protocol.yaml line 14, conditions[2].speed_gain: Input should be greater than 0``;
    the issues themselves are in :attr:`issues`.
    """

    def __init__(self, issues: list[Issue] | tuple[Issue, ...]) -> None:
        self.issues: tuple[Issue, ...] = tuple(issues)
        super().__init__("\n".join(str(issue) for issue in self.issues))


class AssignmentError(ProtocolError):
    """An assignment (order of conditions) that does not fit the protocol or cannot be read."""


class TransitionError(ProtocolError):
    """An action the session state machine does not allow in the current state.

    :attr:`action` is the attempted action, :attr:`step` the step it named and
    :attr:`current` the id of the step the session is at (``None`` once complete).
    """

    def __init__(self, message: str, *, action: str, step: str | None, current: str | None) -> None:
        self.action = action
        self.step = step
        self.current = current
        super().__init__(message)


class ResponseError(ProtocolError):
    """A questionnaire response that does not fit its instrument.

    :attr:`problems` holds ``(item, message)`` pairs, one per bad or missing item.
    """

    def __init__(self, instrument: str, problems: list[tuple[str, str]]) -> None:
        self.instrument = instrument
        self.problems: tuple[tuple[str, str], ...] = tuple(problems)
        detail = "; ".join(f"{instrument}.{item}: {msg}" if item else f"{instrument}: {msg}"
                           for item, msg in self.problems)
        super().__init__(f"invalid {instrument} response: {detail}")
