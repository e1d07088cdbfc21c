"""End-effector paths of trials, read from the samples downsampled and in chunks.

A study's samples can be millions of rows: they are read chunk by chunk
(``samples.csv`` with pandas, the database with a streaming cursor that keeps
only every ``every``-th sample), and only the downsampled paths are kept.
"""

from __future__ import annotations

from collections.abc import Collection, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, SupportsInt, cast

import numpy as np
import pandas as pd

from analysis.errors import InputError

#: (participant_id, condition, trial_index, attempt): which trial a path belongs to
PathKey = tuple[str, str, int, int]
_KEYS = ["participant_id", "condition", "trial_index", "attempt"]
_EE = ["ee_x", "ee_y", "ee_z"]


class SampleSource(Protocol):
    """Somewhere samples can be read from, chunk by chunk."""

    def ee_chunks(self, every: int) -> Iterator[pd.DataFrame]:
        """Frames with participant_id, condition, trial_index, attempt, seq, ee_x, ee_y, ee_z,
        holding the samples whose seq is a multiple of ``every``."""
        ...


@dataclass(frozen=True)
class CsvSamples:
    """``samples.csv`` of an export folder."""

    path: Path
    chunk_rows: int = 200_000

    def ee_chunks(self, every: int) -> Iterator[pd.DataFrame]:
        columns = [*_KEYS, "seq", *_EE]
        try:
            reader = pd.read_csv(self.path, usecols=columns, chunksize=self.chunk_rows,
                                 dtype={"participant_id": str, "condition": str})
            for chunk in reader:
                chunk = chunk.dropna(subset=["seq", *_EE])
                yield chunk[chunk["seq"].astype(np.int64) % every == 0]
        except ValueError as exc:  # a missing column, a value that is not a number
            raise InputError(f"{self.path.name}: {exc}") from exc
        except OSError as exc:
            raise InputError(f"cannot read {self.path}: {exc.strerror or exc}") from exc


@dataclass(frozen=True)
class DbSamples:
    """The samples table of a study database (opened when read)."""

    url: str
    study: str
    include_withdrawn: bool = False
    batch_size: int = 20_000

    def ee_chunks(self, every: int) -> Iterator[pd.DataFrame]:
        from analysis.db import open_study
        from analysis.db_rows import StudyScope, sample_rows

        with open_study(self.url, self.study) as database:
            scope = StudyScope(database, include_withdrawn=self.include_withdrawn)
            with database.connect() as connection:
                batch: list[dict] = []
                for row in sample_rows(connection, scope, columns=_EE, every=every,
                                       batch_size=self.batch_size):
                    batch.append(row)
                    if len(batch) >= self.batch_size:
                        yield pd.DataFrame(batch)
                        batch = []
                if batch:
                    yield pd.DataFrame(batch)


def collect_paths(source: SampleSource, trials: Collection[PathKey], *, every: int = 10
                  ) -> dict[PathKey, np.ndarray]:
    """The end-effector path of each trial in ``trials``: key -> (n, 3) positions [m] in seq
    order, one sample in ``every`` (at 60 Hz, every=10 keeps 6 points per second)."""
    if every < 1:
        raise InputError(f"every must be a whole number >= 1, got {every}")
    wanted = set(trials)
    pieces: dict[PathKey, list[np.ndarray]] = {}
    for chunk in source.ee_chunks(every):
        if chunk.empty:
            continue
        for key, group in chunk.groupby(_KEYS, sort=False):
            k = (str(key[0]), str(key[1]), int(cast(SupportsInt, key[2])), int(cast(SupportsInt, key[3])))
            if k in wanted:
                pieces.setdefault(k, []).append(group[["seq", *_EE]].to_numpy(dtype=float))
    paths = {}
    for key, parts in pieces.items():
        stacked = np.concatenate(parts)
        paths[key] = stacked[np.argsort(stacked[:, 0], kind="stable"), 1:]
    return paths
