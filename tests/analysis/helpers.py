"""Small hand-written tidy folders for the analysis tests."""

from __future__ import annotations

import csv
from pathlib import Path

from study_protocol import LIKERT, NASA_TLX

TRIAL_COLUMNS = ["participant_id", "condition", "position", "trial_index", "trial_kind",
                 "duration_s", "resets", "grab", "pour", "dispose", "outcome"]


def write_csv(path: Path, header: list[str], rows: list[list]) -> Path:
    with path.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        writer.writerows(rows)
    return path


def questionnaire_rows(pid: str, condition: str, position: int, tlx: int = 50,
                       likert: int = 4) -> list[list]:
    return ([[pid, condition, position, "nasa_tlx", i, tlx] for i in NASA_TLX.item_ids]
            + [[pid, condition, position, "likert", i, likert] for i in LIKERT.item_ids])


def minimal_folder(folder: Path, trials: list[list] | None = None,
                   questionnaire: list[list] | None = None) -> Path:
    """trials.csv and questionnaire.csv with the contract's columns only."""
    folder.mkdir(parents=True, exist_ok=True)
    write_csv(folder / "trials.csv", TRIAL_COLUMNS, trials or [])
    write_csv(folder / "questionnaire.csv",
              ["participant_id", "condition", "position", "instrument", "item", "value"],
              questionnaire or [])
    return folder
