"""Writing tidy CSV cells: one text form per value, and formula cells made harmless.

Cells are written with the :mod:`csv` module (minimal quoting, so a comma, a
quote or a newline inside a cell is quoted by it, never by hand). After OWASP's
advice on CSV injection, a text cell that starts with ``=``, ``+``, ``-``,
``@``, a tab or a carriage return gets a leading ``'``: a spreadsheet then shows
the text instead of evaluating it. Numbers are written as numbers (``-0.25``
stays a number). :func:`restore` undoes the prefix when the analysis reads the
files back, so an export analyses exactly like its database.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Mapping, Sequence
from datetime import UTC, datetime
from pathlib import Path
from types import TracebackType
from typing import Any

from analysis.errors import OutputError

#: first characters a spreadsheet may take for a formula (OWASP, CSV injection)
FORMULA_START = ("=", "+", "-", "@", "\t", "\r")


def neutralise(text: str) -> str:
    """``text`` with a leading ``'`` when it would start a formula; otherwise unchanged."""
    return "'" + text if text.startswith(FORMULA_START) else text


def restore(text: str) -> str:
    """The text :func:`neutralise` was given (strips the ``'`` it added, nothing else)."""
    return text[1:] if text.startswith("'") and text[1:].startswith(FORMULA_START) else text


def format_cell(value: Any) -> str:
    """The text of one cell: empty for None, ``1``/``0`` for booleans, ``repr`` of floats
    (they read back exactly), ISO 8601 UTC for datetimes, text neutralised."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            return ""
        return repr(value)
    if isinstance(value, datetime):
        aware = value if value.tzinfo is not None else value.replace(tzinfo=UTC)
        return aware.astimezone(UTC).isoformat()
    return neutralise(str(value))


class TidyWriter:
    """Writes one tidy CSV file: a header, then rows given as mappings column -> value.

    The file appears under its name only when the writer closes without an
    error (written to ``NAME.partial`` first), so a failed export never leaves
    a truncated file that looks complete.
    """

    def __init__(self, path: str | Path, columns: Sequence[str]):
        self.path = Path(path)
        self.columns = list(columns)
        self._partial = self.path.with_name(self.path.name + ".partial")
        self.rows = 0
        try:
            self._fh = self._partial.open("w", newline="", encoding="utf-8")
        except OSError as exc:
            raise OutputError(f"cannot write {self.path}: {exc.strerror or exc}") from exc
        self._writer = csv.writer(self._fh)
        self._writer.writerow(self.columns)

    def write(self, row: Mapping[str, Any]) -> None:
        """Write one row; a column missing from ``row`` is an empty cell."""
        self._writer.writerow([format_cell(row.get(c)) for c in self.columns])
        self.rows += 1

    def close(self, ok: bool = True) -> None:
        """Finish the file (``ok``) or throw the partial one away."""
        self._fh.close()
        if ok:
            os.replace(self._partial, self.path)
        else:
            self._partial.unlink(missing_ok=True)

    def __enter__(self) -> TidyWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close(ok=exc_type is None)
