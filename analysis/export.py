"""Export a study from its database to the tidy CSV folder of docs/design.md section 5.

``participants.csv``, ``trials.csv``, ``questionnaire.csv``, ``events.csv``,
``samples.csv`` and ``codebook.csv``. Participant codes are the only
identifiers (no tokens, no experimenter names, no addresses). Every trial is
exported with its ``status``; the analysis counts completed ones. The samples
stream from the database to the file in batches, so the export's memory does
not grow with the study. Participants who withdrew keep their row in
``participants.csv`` (with the reason) but their data are left out unless
``include_withdrawn``; then their rows are there with ``withdrawn`` = 1.
"""

from __future__ import annotations

import shutil
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from tqdm import tqdm

from analysis.codebook import TABLES, names, sample_columns, write_codebook
from analysis.csv_cells import TidyWriter
from analysis.db import open_study
from analysis.db_rows import (
    StudyScope,
    count_samples,
    event_rows,
    participant_rows,
    questionnaire_rows,
    sample_rows,
    sample_value_names,
    trial_rows,
)
from analysis.errors import OutputError

FILES = ("participants", "trials", "questionnaire", "events", "samples")


@dataclass(frozen=True)
class ExportSummary:
    """What an export wrote: the folder, the study and the rows per file."""

    folder: Path
    study: str
    rows: dict[str, int] = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"folder": str(self.folder), "study": self.study, "rows": dict(self.rows)}


def export_study(url: str, out: str | Path, *, study: str | None = None,
                 include_withdrawn: bool = False, progress: bool = True,
                 batch_size: int = 5000) -> ExportSummary:
    """Write the tidy CSV files and ``codebook.csv`` of ``study`` into the folder ``out``.

    url: SQLAlchemy URL of the study database (``sqlite:///FILE``, ``postgresql://...``).
    study: the study's name; None when the database holds one study.
    progress: show a progress bar while the samples are written.
    Raises :class:`~analysis.errors.DatabaseReadError` when the database cannot
    be read and :class:`~analysis.errors.OutputError` when ``out`` cannot be written.
    """
    folder = Path(out)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create the export folder {folder}: {exc.strerror or exc}") \
            from exc
    rows: dict[str, int] = {}
    with open_study(url, study) as database:
        scope = StudyScope(database, include_withdrawn=include_withdrawn)
        value_names = sample_value_names(scope)
        with database.connect() as connection:
            for name, generate in (("participants", participant_rows), ("trials", trial_rows),
                                   ("questionnaire", questionnaire_rows), ("events", event_rows)):
                with TidyWriter(folder / f"{name}.csv", names(TABLES[name])) as writer:
                    for row in generate(connection, scope):
                        writer.write(row)
                rows[name] = writer.rows
            total = count_samples(connection, scope)
            columns = names(sample_columns(value_names))
            with TidyWriter(folder / "samples.csv", columns) as writer, \
                    tqdm(total=total, unit="sample", desc="samples.csv", disable=not progress,
                         mininterval=0.5) as bar:
                for row in sample_rows(connection, scope, columns=value_names,
                                       batch_size=batch_size):
                    writer.write(row)
                    if writer.rows % 1000 == 0:
                        bar.update(1000)
                bar.update(writer.rows % 1000)
            rows["samples"] = writer.rows
        write_codebook(folder, {**TABLES, "samples": sample_columns(value_names)})
        return ExportSummary(folder=folder, study=database.study_name, rows=rows)


def zip_folder(folder: str | Path, dest: str | Path) -> Path:
    """Zip the export files of ``folder`` (the tidy CSVs and the codebook) into ``dest``."""
    folder, dest = Path(folder), Path(dest)
    try:
        with zipfile.ZipFile(dest, "w", compression=zipfile.ZIP_DEFLATED) as archive:
            for name in (*FILES, "codebook"):
                path = folder / f"{name}.csv"
                if path.is_file():
                    archive.write(path, arcname=path.name)  # streams from disk, chunk by chunk
    except OSError as exc:
        raise OutputError(f"cannot write the archive {dest}: {exc.strerror or exc}") from exc
    return dest


def export_zip(url: str, dest: str | Path | None = None, *, study: str | None = None,
               include_withdrawn: bool = False, progress: bool = False) -> Path:
    """Export ``study`` and zip the folder; returns the path of the ``.zip`` file.

    dest: where to write the archive; None makes a temporary file, which the
    caller removes after use (e.g. a download response's background task).
    The CSV folder itself is temporary and removed here.
    """
    temporary = dest is None
    if dest is None:
        handle = tempfile.NamedTemporaryFile(prefix="teleop-study-export-", suffix=".zip",
                                             delete=False)
        handle.close()
        dest = handle.name
    work = Path(tempfile.mkdtemp(prefix="teleop-study-export-"))
    try:
        export_study(url, work, study=study, include_withdrawn=include_withdrawn,
                     progress=progress)
        return zip_folder(work, dest)
    except BaseException:
        if temporary:
            Path(dest).unlink(missing_ok=True)
        raise
    finally:
        shutil.rmtree(work, ignore_errors=True)
