"""One exception hierarchy for :mod:`analysis`: every error says what is wrong and where.

The CLI prints ``teleop-study analyze: error: <message>`` (or ``export``) and
exits with status 2 for any :class:`AnalysisError`; nothing here should reach a
person as a traceback.
"""

from __future__ import annotations


class AnalysisError(Exception):
    """Base of every error raised by :mod:`analysis` (not by its offline experiments)."""


class InputError(AnalysisError, ValueError):
    """Malformed input: a CSV file with a missing column, a value that is not a number,
    a rating off its scale. The message names the file, the line and the column."""


class NoDataError(AnalysisError):
    """The input is well formed but holds nothing to analyse (no participants, no ratings)."""


class DatabaseReadError(AnalysisError):
    """The database cannot be read: a bad URL, a server that does not answer, a file
    that is not a teleop-study database, or a study name it does not hold."""


class ConfigError(AnalysisError, ValueError):
    """An analysis option out of range: an unknown correction method, alpha outside (0, 1)."""


class OutputError(AnalysisError, OSError):
    """An export or report cannot be written where it was asked to go."""
