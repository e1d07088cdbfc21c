"""The tidy frames of a study, loaded from an export's CSV folder or from its database.

:func:`load_csv` and :func:`load_db` give the same :class:`StudyTables` for a
database and its export: the database's rows are formatted as the export
writes them and go through the same parser. Participants who withdrew are
left out of the analysis (their codes are kept in ``excluded``) unless
``include_withdrawn``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from analysis.codebook import TABLES, names
from analysis.csv_cells import format_cell
from analysis.db import open_study, redact
from analysis.db_rows import (
    StudyScope,
    event_rows,
    participant_rows,
    questionnaire_rows,
    trial_rows,
)
from analysis.errors import InputError, NoDataError
from analysis.parsing import Locate, parse_table, read_csv_cells
from analysis.trajectories import CsvSamples, DbSamples, SampleSource

_LOADED = ("participants", "trials", "questionnaire", "events")
_OPTIONAL = ("participants", "events")
_SORT = {
    "participants": ["participant_id"],
    "trials": ["participant_id", "position", "trial_index", "attempt"],
    "questionnaire": ["participant_id", "position", "instrument", "item"],
    "events": ["participant_id"],
}


@dataclass
class StudyTables:
    """A study's tidy frames (columns as in ``codebook.csv``) and where they came from.

    participants, trials, questionnaire, events: the frames, rows of excluded
    participants removed. samples: where the time series can be read (None
    when there are none). excluded: participant code -> why they are left out.
    notes: what the loader had to assume or leave out, for the report.
    """

    participants: pd.DataFrame
    trials: pd.DataFrame
    questionnaire: pd.DataFrame
    events: pd.DataFrame
    source: str
    samples: SampleSource | None = None
    excluded: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    @property
    def participant_ids(self) -> list[str]:
        """The codes of the participants analysed, sorted."""
        return sorted(self.participants["participant_id"])


def load(*, db: str | None = None, csv: str | Path | None = None, study: str | None = None,
         include_withdrawn: bool = False) -> StudyTables:
    """Load from a database URL (``db``) or an export folder (``csv``): exactly one of them."""
    if (db is None) == (csv is None):
        raise InputError("give either a database URL or a CSV folder, not both or neither")
    if db is not None:
        return load_db(db, study=study, include_withdrawn=include_withdrawn)
    return load_csv(csv, include_withdrawn=include_withdrawn)  # type: ignore[arg-type]


def load_csv(folder: str | Path, *, include_withdrawn: bool = False) -> StudyTables:
    """Read the tidy CSV files of an export folder (``trials.csv`` and ``questionnaire.csv``
    are required; ``participants.csv``, ``events.csv`` and ``samples.csv`` are optional)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"there is no folder {folder} to analyse")
    frames: dict[str, pd.DataFrame] = {}
    notes: list[str] = []
    for name in _LOADED:
        path = folder / f"{name}.csv"
        if not path.is_file():
            if name in _OPTIONAL:
                notes.append(f"{name}.csv is missing; "
                             + ("participants are taken from the other files"
                                if name == "participants" else "no events"))
                frames[name] = parse_table(name, names(TABLES[name]), [], str, name)
                continue
            raise InputError(f"{folder} has no {name}.csv; an export folder holds participants.csv, "
                             "trials.csv, questionnaire.csv, events.csv and samples.csv")
        header, rows, lines = read_csv_cells(path)
        frames[name] = parse_table(name, header, rows,
                                   _in_file(path.name, lines), path.name)
    samples_path = folder / "samples.csv"
    samples = CsvSamples(samples_path) if samples_path.is_file() else None
    return _finish(frames, str(folder), samples, include_withdrawn, notes)


def _in_file(file: str, lines: list[int]) -> Locate:
    """Where row i of a CSV file is: the file and the line it starts on."""
    return lambda i: f"{file} line {lines[i]}"


def _in_table(table: str) -> Locate:
    """Where row i of a database table is."""
    return lambda i: f"database table {table}, row {i + 1}"


def load_db(url: str, *, study: str | None = None, include_withdrawn: bool = False) -> StudyTables:
    """Read a study from its database, as its export would hold it."""
    frames: dict[str, pd.DataFrame] = {}
    with open_study(url, study) as database:
        scope = StudyScope(database, include_withdrawn=include_withdrawn)
        with database.connect() as connection:
            for name, generate in (("participants", participant_rows), ("trials", trial_rows),
                                   ("questionnaire", questionnaire_rows), ("events", event_rows)):
                columns = names(TABLES[name])
                rows = [[format_cell(row.get(c)) for c in columns]
                        for row in generate(connection, scope)]
                frames[name] = parse_table(name, columns, rows,
                                           _in_table(name),
                                           f"the database's {name}")
        source = f"{redact(url)} (study {database.study_name})"
        samples = DbSamples(url, database.study_name, include_withdrawn)
    return _finish(frames, source, samples, include_withdrawn, [])


def _finish(frames: dict[str, pd.DataFrame], source: str, samples: SampleSource | None,
            include_withdrawn: bool, notes: list[str]) -> StudyTables:
    participants = frames["participants"]
    seen = set(frames["trials"]["participant_id"]) | set(frames["questionnaire"]["participant_id"])
    unlisted = sorted(seen - set(participants["participant_id"]))
    if unlisted and len(participants):
        notes.append(f"{', '.join(unlisted)} appear in the data but not in participants.csv; "
                     "they are analysed")
    if unlisted:
        extra = pd.DataFrame({"participant_id": unlisted, "status": ["completed"] * len(unlisted)})
        participants = pd.concat([participants, extra], ignore_index=True)
    excluded: dict[str, str] = {}
    if not include_withdrawn:
        withdrawn = participants.loc[participants["status"] == "withdrawn", "participant_id"]
        excluded = {code: "withdrawn" for code in sorted(withdrawn)}
    if excluded:
        notes.append(f"{', '.join(excluded)} withdrew and are left out of the analysis")
    keep = {name: frame[~frame["participant_id"].isin(excluded)] for name, frame in frames.items()}
    keep["participants"] = participants[~participants["participant_id"].isin(excluded)]
    sorted_frames = {name: keep[name].sort_values(_SORT[name], kind="stable").reset_index(drop=True)
                     for name in _LOADED}
    if sorted_frames["participants"].empty:
        raise NoDataError(f"{source} holds no participants to analyse"
                          + (f" ({len(excluded)} withdrew)" if excluded else ""))
    return StudyTables(participants=sorted_frames["participants"], trials=sorted_frames["trials"],
                       questionnaire=sorted_frames["questionnaire"],
                       events=sorted_frames["events"], source=source, samples=samples,
                       excluded=excluded, notes=notes)
