"""Typed tidy tables from their text cells, with messages that say which file, line and column.

The same parser reads an export's CSV files and the rows ``analyze --db``
takes from a database (formatted as the export would write them), so both
give identical frames. Types are the codebook's (:mod:`analysis.codebook`).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Sequence
from pathlib import Path

import pandas as pd

from analysis.codebook import TABLES, Column
from analysis.csv_cells import restore
from analysis.errors import InputError
from study_protocol import INSTRUMENTS, OUTCOMES, SUBTASKS

#: the columns a file must have (the contract of docs/design.md section 5)
REQUIRED: dict[str, tuple[str, ...]] = {
    "participants": ("participant_id",),
    "trials": ("participant_id", "condition", "position", "trial_index", "trial_kind",
               "duration_s", "resets", *SUBTASKS, "outcome"),
    "questionnaire": ("participant_id", "condition", "position", "instrument", "item", "value"),
    "events": ("participant_id", "kind"),
}
#: cells that may not be empty
NOT_EMPTY: dict[str, tuple[str, ...]] = {
    "participants": ("participant_id",),
    "trials": ("participant_id", "condition", "position", "trial_index", "trial_kind", *SUBTASKS),
    "questionnaire": ("participant_id", "condition", "position", "instrument", "item", "value"),
    "events": ("participant_id", "kind"),
}
#: the value an optional column takes when a file lacks it
DEFAULTS: dict[str, dict[str, str]] = {
    "participants": {"status": "completed"},
    "trials": {"status": "completed", "attempt": "1", "resets": "0"},
}
VOCABULARY: dict[tuple[str, str], tuple[str, ...]] = {
    ("participants", "status"): ("enrolled", "active", "completed", "withdrawn"),
    ("trials", "trial_kind"): ("training", "test"),
    ("trials", "status"): ("completed", "interrupted", "aborted", "running"),
    ("trials", "outcome"): OUTCOMES,
    ("trials", "outcome_automatic"): OUTCOMES,
}
#: the columns that identify a row
UNIQUE: dict[str, tuple[str, ...]] = {
    "participants": ("participant_id",),
    "trials": ("participant_id", "condition", "trial_index", "attempt"),
    "questionnaire": ("participant_id", "condition", "instrument", "item"),
}
_NON_NEGATIVE = {"position", "trial_index", "resets", "attempt", "duration_s", "paused_s", "waited_s",
                 "gripper_toggles", "mode_switches",
                 *(f"{s}_s" for s in SUBTASKS), "seq", "enrolment_index"}

Locate = Callable[[int], str]  # row index (0-based) -> "trials.csv line 7"


def read_csv_cells(path: Path) -> tuple[list[str], list[list[str]], list[int]]:
    """Header, rows of text cells and the line each row ends on, read with the csv module."""
    try:
        with path.open(newline="", encoding="utf-8-sig") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            if header is None:
                raise InputError(f"{path.name} is empty (not even a header line)")
            rows, lines = [], []
            for row in reader:
                if not any(cell.strip() for cell in row):
                    continue  # a blank line
                if len(row) != len(header):
                    raise InputError(f"{path.name} line {reader.line_num}: {len(row)} cells, but the "
                                     f"header has {len(header)} columns")
                rows.append(row)
                lines.append(reader.line_num)
    except UnicodeDecodeError as exc:
        raise InputError(f"{path.name} is not UTF-8 text ({exc.reason} at byte {exc.start})") \
            from exc
    except csv.Error as exc:
        raise InputError(f"{path.name} is not valid CSV: {exc}") from exc
    except OSError as exc:
        raise InputError(f"cannot read {path}: {exc.strerror or exc}") from exc
    return [h.strip() for h in header], rows, lines


def parse_table(name: str, header: Sequence[str], rows: Sequence[Sequence[str]],
                locate: Locate, where: str) -> pd.DataFrame:
    """The typed frame of tidy table ``name`` from text cells.

    where: how to name the source in messages (``trials.csv``). Raises
    :class:`InputError` for a missing column, an empty required cell, a value
    of the wrong type or outside its vocabulary or range.
    """
    spec = {c.name: c for c in TABLES[name]}
    missing = [c for c in REQUIRED[name] if c not in header]
    if missing:
        raise InputError(f"{where} has no column {', '.join(missing)} (it has: "
                         f"{', '.join(header) or 'nothing'}); see codebook.csv for the columns")
    index = {h: i for i, h in enumerate(header)}
    data: dict[str, pd.Series] = {}
    for column in spec.values():
        if column.name in index:
            cells = [row[index[column.name]] for row in rows]
        elif column.name in DEFAULTS.get(name, {}):
            cells = [DEFAULTS[name][column.name]] * len(rows)
        else:
            cells = [""] * len(rows)
        data[column.name] = _parse_cells(name, column, cells, locate)
    frame = pd.DataFrame(data)
    _check_vocabulary(name, frame, locate)
    if name == "questionnaire":
        _check_ratings(frame, locate)
    if name in UNIQUE:
        _check_unique(frame, UNIQUE[name], locate)
    return frame


def _parse_cells(table: str, column: Column, cells: list[str], locate: Locate) -> pd.Series:
    required = column.name in NOT_EMPTY.get(table, ())
    out: list = []
    for i, raw in enumerate(cells):
        text = raw.strip()
        if not text:
            if required:
                raise InputError(f"{locate(i)}, column {column.name}: empty, but a value is needed")
            out.append(None)
            continue
        out.append(_convert(column, text, _cell_error(locate, i, column.name)))
    if column.type == "integer":
        return pd.Series(out, dtype="Int64")
    if column.type == "number":
        return pd.Series([math.nan if v is None else v for v in out], dtype="float64")
    if column.type == "boolean":
        return pd.Series(out, dtype="boolean")
    return pd.Series(out, dtype="object")


def _cell_error(locate: Locate, i: int, name: str) -> Callable[[str], InputError]:
    """The error of row i's cell in column ``name``, for the reason it is given."""
    return lambda why: InputError(f"{locate(i)}, column {name}: {why}")


def _convert(column: Column, text: str, error: Callable[[str], InputError]):
    if column.type == "integer":
        try:
            value = int(text)
        except ValueError:
            try:
                as_float = float(text)
            except ValueError:
                raise error(f"{text!r} is not a whole number") from None
            if not as_float.is_integer():
                raise error(f"{text!r} is not a whole number") from None
            value = int(as_float)
        if column.name in _NON_NEGATIVE and value < 0:
            raise error(f"{value} is negative")
        return value
    if column.type == "number":
        try:
            number = float(text)
        except ValueError:
            raise error(f"{text!r} is not a number") from None
        if not math.isfinite(number):
            raise error(f"{text!r} is not a finite number")
        if column.name in _NON_NEGATIVE and number < 0:
            raise error(f"{number} is negative")
        return number
    if column.type == "boolean":
        lowered = text.lower()
        if lowered in ("1", "true", "yes"):
            return True
        if lowered in ("0", "false", "no"):
            return False
        raise error(f"{text!r} is not a boolean (1 or 0)")
    return restore(text)


def _check_vocabulary(table: str, frame: pd.DataFrame, locate: Locate) -> None:
    for (name, column), allowed in VOCABULARY.items():
        if name != table:
            continue
        for i, value in enumerate(frame[column]):
            if value is not None and value not in allowed:
                raise InputError(f"{locate(i)}, column {column}: {value!r} is not one of "
                                 f"{', '.join(allowed)}")


def _check_ratings(frame: pd.DataFrame, locate: Locate) -> None:
    """Ratings of the known instruments on their scales."""
    for i, (instrument, item, value) in enumerate(
            zip(frame["instrument"], frame["item"], frame["value"])):
        inst = INSTRUMENTS.get(instrument)
        if inst is None or item not in inst.item_ids:
            continue  # reported as a note and left out (see analysis.measures)
        if not inst.minimum <= value <= inst.maximum:
            raise InputError(f"{locate(i)}, column value: {value:g} is outside the {instrument} "
                             f"scale ({inst.minimum} to {inst.maximum}) for item {item!r}")


def _check_unique(frame: pd.DataFrame, columns: tuple[str, ...], locate: Locate) -> None:
    keys = frame[list(columns)].astype("object")
    repeated = keys.duplicated(keep="first")
    if repeated.any():
        i = int(repeated.to_numpy().nonzero()[0][0])
        first = int((keys == keys.iloc[i]).all(axis=1).to_numpy().nonzero()[0][0])
        described = ", ".join(f"{c} {v}" for c, v in zip(columns, keys.iloc[i]))
        raise InputError(f"{locate(i)} repeats {described} (first at {locate(first)})")
