"""The time series of trials: :class:`SampleWriter` buffers the control loop's samples and
writes them in chunks from a background thread; :func:`iter_samples` streams them back.

The control loop only appends to a list under a lock (a few microseconds, no
I/O). The writer's thread flushes at least every ``flush_interval_s``. When
the database is unreachable (PostgreSQL restarting, SQLite locked by another
writer) the samples stay in memory and the chunk is retried; after
``failure_after_s`` of failures the writer reports ``failed`` so the
experimenter can be told, and it keeps retrying. Each sample is numbered within
its trial (``seq``), so a chunk retried after a commit whose acknowledgement was
lost is not written twice.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from datetime import datetime
from enum import StrEnum
from typing import TYPE_CHECKING, Any

from sqlalchemy import Connection, RowMapping, func, select
from sqlalchemy.dialects import postgresql, sqlite
from sqlalchemy.exc import DBAPIError, InterfaceError, OperationalError, SQLAlchemyError
from sqlalchemy.orm import Session

from app.db.base import utcnow
from app.db.models import (
    SAMPLE_INT_COLUMNS,
    SAMPLE_VALUE_COLUMNS,
    ConditionRun,
    Participant,
    Trial,
    TrialSample,
)
from app.sample import SAMPLE_NULLABLE_COLUMNS, Sample, sample_values
from app.storage.errors import (
    InvalidValueError,
    SamplesNotWrittenError,
    StorageError,
    first_line,
)

if TYPE_CHECKING:  # app.db.engine imports app.storage.errors: no runtime import back
    from app.db.engine import Database

log = logging.getLogger(__name__)

#: the columns of a stored sample, in the order :func:`iter_samples` gives them
SAMPLE_COLUMNS: tuple[str, ...] = ("trial_id", "seq", *SAMPLE_VALUE_COLUMNS)
_INT_AT = tuple(i for i, name in enumerate(SAMPLE_VALUE_COLUMNS) if name in SAMPLE_INT_COLUMNS)
_NULLABLE_AT = frozenset(i for i, name in enumerate(SAMPLE_VALUE_COLUMNS) if name in SAMPLE_NULLABLE_COLUMNS)


class WriterState(StrEnum):
    """``ok``; ``retrying`` (the last write failed); ``failed`` (no write for failure_after_s
    while samples wait); ``closed``."""

    ok = "ok"
    retrying = "retrying"
    failed = "failed"
    closed = "closed"


@dataclass(frozen=True)
class WriterStatus:
    """A snapshot of a :class:`SampleWriter`, for the experimenter's dashboard."""

    state: WriterState
    appended: int  #: samples appended since the writer started
    written: int  #: samples stored in the database
    pending: int  #: samples in memory, not yet stored
    rejected: int  #: samples the database refused for good (unknown trial, NaN): kept in memory
    failing_since: datetime | None
    last_error: str | None


class SampleWriter:
    """Buffers samples in memory and writes them to ``database`` from a background thread.

    flush_interval_s: the longest a sample waits before a write is attempted [s].
    retry_interval_s: pause between attempts while the database fails [s].
    failure_after_s: how long samples may wait without any successful write before the
        state is ``failed`` [s] (the writer keeps retrying).
    chunk_size: samples per INSERT transaction.
    on_state_change: called (from the writer's thread) with the new
        :class:`WriterStatus` whenever the state changes.

    Call :meth:`close` at shutdown: it writes what is left (or raises
    :class:`SamplesNotWrittenError`, the samples still in :meth:`unwritten`).
    """

    def __init__(self, database: Database, *, flush_interval_s: float = 0.25,
                 retry_interval_s: float = 0.5, failure_after_s: float = 5.0,
                 chunk_size: int = 2000,
                 on_state_change: Callable[[WriterStatus], None] | None = None):
        if flush_interval_s <= 0 or retry_interval_s <= 0 or failure_after_s < 0 or chunk_size < 1:
            raise InvalidValueError("SampleWriter intervals must be positive and chunk_size >= 1")
        self._database = database
        self._flush_interval = flush_interval_s
        self._retry_interval = retry_interval_s
        self._failure_after = failure_after_s
        self._chunk_size = chunk_size
        self._on_state_change = on_state_change
        dialect = postgresql if database.backend == "postgresql" else sqlite
        self._insert = dialect.insert(TrialSample.__table__).on_conflict_do_nothing(
            index_elements=["trial_id", "seq"])
        # shared with append(), under _lock
        self._lock = threading.Lock()
        self._buffer: list[tuple[int, int, tuple[Any, ...]]] = []
        self._next_seq: dict[int, int] = {}
        self._appended = 0
        self._closing = False
        # owned by the writer's thread (read under _done for status)
        self._pending: list[tuple[int, int, tuple[Any, ...]]] = []
        self._offsets: dict[int, int] = {}
        self._unknown_trials: set[int] = set()
        self._rejected: list[tuple[int, int, tuple[Any, ...]]] = []
        self._done = threading.Condition()
        self._processed = 0  # written + rejected, in append order
        self._written = 0
        self._failing_since: float | None = None
        self._waiting_since: float | None = None  # pending samples, no write since then
        self._failing_since_utc: datetime | None = None
        self._last_error: str | None = None
        self._reported = WriterState.ok
        self._close_deadline = math.inf
        self._wake = threading.Event()
        self._thread = threading.Thread(target=self._run, name="sample-writer", daemon=True)
        self._thread.start()

    # -- the control loop's side -------------------------------------------------------------

    def append(self, trial_id: int, sample: Sample) -> None:
        """Queue one sample of trial ``trial_id``; never touches the database, never waits for it.
        A writer is a loop's sample sink (:class:`app.live.sinks.SampleSink`) as it is.

        Raises :class:`InvalidValueError` for a sample of the wrong shape and
        :class:`StorageError` after :meth:`close`.
        """
        try:
            row = sample_values(sample)
        except ValueError as exc:
            raise InvalidValueError(f"{exc} (trial {trial_id})") from None
        with self._lock:
            if self._closing:
                raise StorageError("the sample writer is closed")
            seq = self._next_seq.get(trial_id, 0)
            self._next_seq[trial_id] = seq + 1
            self._buffer.append((trial_id, seq, row))
            self._appended += 1

    # -- control ---------------------------------------------------------------------------

    def flush(self, timeout_s: float = 10.0) -> bool:
        """Wait until every sample appended before this call is written (or refused for good,
        see ``status.rejected``); False on timeout."""
        with self._lock:
            target = self._appended
        self._wake.set()
        with self._done:
            return self._done.wait_for(lambda: self._processed >= target, timeout=timeout_s)

    def close(self, timeout_s: float = 10.0) -> None:
        """Write what is left (retrying up to ``timeout_s``) and stop the thread.

        Raises :class:`SamplesNotWrittenError` when samples remain unwritten or were rejected.
        """
        with self._lock:
            already = self._closing
            self._closing = True
        if not already:
            self._close_deadline = time.monotonic() + timeout_s
            self._wake.set()
        self._thread.join(timeout_s + 5.0)
        status = self.status
        if status.pending or status.rejected:
            raise SamplesNotWrittenError(
                f"{status.pending} samples could not be written and {status.rejected} were refused "
                f"by {self._database!r} (last error: {status.last_error}); they are still in "
                "SampleWriter.unwritten()")

    def __enter__(self) -> SampleWriter:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    @property
    def status(self) -> WriterStatus:
        """The writer's state and counts now."""
        with self._lock:
            appended, closing = self._appended, self._closing
        with self._done:
            written, processed = self._written, self._processed
            rejected, last_error = len(self._rejected), self._last_error
            failing_since_utc = self._failing_since_utc
        state = self._state()
        if closing and not self._thread.is_alive():
            state = WriterState.closed
        return WriterStatus(state=state, appended=appended, written=written,
                            pending=appended - processed, rejected=rejected,
                            failing_since=failing_since_utc, last_error=last_error)

    def unwritten(self) -> list[tuple[int, int, tuple[Any, ...]]]:
        """The samples not stored (pending and rejected) as (trial_id, seq, values), after close."""
        if self._thread.is_alive():
            raise StorageError("unwritten() is for after close(); the writer is still running")
        with self._lock:
            buffered = list(self._buffer)
        return [*self._rejected, *self._pending, *buffered]

    def _state(self) -> WriterState:
        """``failed`` once samples have waited ``failure_after_s`` without any write succeeding
        (also while an attempt hangs); ``retrying`` after a failed attempt; else ``ok``."""
        with self._done:
            waiting_since, failing = self._waiting_since, self._failing_since is not None
        if waiting_since is not None and time.monotonic() - waiting_since >= self._failure_after:
            return WriterState.failed
        return WriterState.retrying if failing else WriterState.ok

    # -- the writer's thread ---------------------------------------------------------------

    def _run(self) -> None:
        while True:
            self._wake.wait(self._flush_interval)
            self._wake.clear()
            self._report_state()  # the time to ``failed`` may have passed while waiting
            with self._lock:
                taken, self._buffer = self._buffer, []
                closing = self._closing
            if taken and not self._pending:
                with self._done:
                    self._waiting_since = time.monotonic()
            self._pending.extend(taken)
            try:
                ok = self._write_pending()
            except Exception as exc:  # a bug must not end the thread that holds the samples
                log.exception("sample writer: unexpected error")
                self._failure(exc)
                ok = False
            self._report_state()
            if closing and (not self._pending or time.monotonic() >= self._close_deadline):
                return  # append() refuses samples once closing: the buffer stays empty
            if not ok:
                time.sleep(min(self._retry_interval,
                               max(0.0, self._close_deadline - time.monotonic())))

    def _write_pending(self) -> bool:
        """Write the pending samples chunk by chunk; False when the database failed."""
        while self._pending:
            chunk = self._pending[:self._chunk_size]
            try:
                with self._database.engine.begin() as connection:
                    rows, refused = self._prepare(connection, chunk)
                    if rows:
                        connection.execute(self._insert, rows)
            except DBAPIError as exc:
                if exc.connection_invalidated or _transient(exc):
                    self._failure(exc)
                    return False
                self._refuse(chunk, exc)  # the database will never take these rows
                continue
            except SQLAlchemyError as exc:
                self._failure(exc)
                return False
            del self._pending[:len(chunk)]
            with self._done:
                self._rejected.extend(refused)
                self._written += len(rows)
                self._processed += len(chunk)
                self._failing_since = self._failing_since_utc = None
                self._waiting_since = time.monotonic() if self._pending else None
                self._done.notify_all()
        return True

    def _prepare(self, connection: Connection, chunk: Sequence[tuple[int, int, tuple[Any, ...]]]
                 ) -> tuple[list[dict[str, Any]], list[tuple[int, int, tuple[Any, ...]]]]:
        """The rows to insert and the samples refused (unknown trial, non-finite value)."""
        for trial_id in {trial_id for trial_id, _, _ in chunk}:
            if trial_id not in self._offsets and trial_id not in self._unknown_trials:
                self._learn_trial(connection, trial_id)
        rows: list[dict[str, Any]] = []
        refused: list[tuple[int, int, tuple[Any, ...]]] = []
        for item in chunk:
            trial_id, seq, values = item
            converted = _converted(values)
            if trial_id in self._unknown_trials or converted is None:
                refused.append(item)
                continue
            key = (trial_id, seq + self._offsets[trial_id])
            rows.append(dict(zip(SAMPLE_COLUMNS, (*key, *converted), strict=True)))
        if refused:
            with self._done:
                self._last_error = (f"{len(refused)} samples refused: unknown trial or a value "
                                    "that is not a finite number")
            log.error("sample writer: %s", self._last_error)
        return rows, refused

    def _learn_trial(self, connection: Connection, trial_id: int) -> None:
        """Whether the trial exists, and where its samples continue (another writer's rows)."""
        exists = connection.scalar(select(Trial.id).where(Trial.id == trial_id))
        if exists is None:
            self._unknown_trials.add(trial_id)
            return
        top = connection.scalar(select(func.max(TrialSample.seq))
                                .where(TrialSample.trial_id == trial_id))
        self._offsets[trial_id] = 0 if top is None else top + 1

    def _failure(self, exc: Exception) -> None:
        message = first_line(getattr(exc, "orig", None) or exc)
        with self._done:
            if self._failing_since is None:
                self._failing_since = time.monotonic()
                self._failing_since_utc = utcnow()
            self._last_error = message
        log.warning("sample writer: cannot write %d samples yet: %s", len(self._pending), message)

    def _refuse(self, chunk: Sequence[tuple[int, int, tuple[Any, ...]]], exc: Exception) -> None:
        del self._pending[:len(chunk)]
        with self._done:
            self._rejected.extend(chunk)
            self._processed += len(chunk)
            self._waiting_since = time.monotonic() if self._pending else None
            self._last_error = f"{len(chunk)} samples refused: {first_line(exc)}"
            self._done.notify_all()
        log.error("sample writer: %s", self._last_error)

    def _report_state(self) -> None:
        state = self._state()
        if state is self._reported:
            return
        self._reported = state
        if state is WriterState.ok:
            log.info("sample writer: writing again")
        else:
            log.warning("sample writer: state %s (%s)", state.value, self._last_error)
        if self._on_state_change is not None:
            try:
                self._on_state_change(self.status)
            except Exception:  # a broken callback must not stop the writes
                log.exception("sample writer: on_state_change failed")


def _transient(exc: DBAPIError) -> bool:
    """Errors worth retrying: the server is away, the file is locked, a timeout."""
    return isinstance(exc, OperationalError | InterfaceError)


def _converted(values: tuple[Any, ...]) -> tuple[float | int, ...] | None:
    """Plain Python numbers (NumPy scalars are not portable; None kept where a column may be
    NULL: a real arm's samples have no cup), or None when one is not finite."""
    try:
        out: list[Any] = [None if v is None and i in _NULLABLE_AT else float(v) for i, v in enumerate(values)]
    except (TypeError, ValueError):
        return None
    if not all(v is None or math.isfinite(v) for v in out):
        return None
    for i in _INT_AT:
        out[i] = int(out[i])
    return tuple(out)


def iter_samples(session: Session, *, trial_ids: Iterable[int] | None = None,
                 study_id: int | None = None, batch_size: int = 5000) -> Iterator[RowMapping]:
    """Stream samples, one mapping per sample (``row["trial_id"]``, ``row["seq"]``,
    ``row["t"]``, ... in :data:`SAMPLE_COLUMNS` order), by trial then seq.

    Rows are fetched ``batch_size`` at a time (a server-side cursor on
    PostgreSQL), so an export never holds a study's samples in memory.
    (Mappings, because a column named ``t`` clashes with ``Row.t``.)
    """
    table = TrialSample.__table__
    query = select(table).order_by(table.c.trial_id, table.c.seq)
    if trial_ids is not None:
        query = query.where(table.c.trial_id.in_(list(trial_ids)))
    if study_id is not None:
        query = (query.join(Trial, Trial.id == table.c.trial_id)
                 .join(ConditionRun, ConditionRun.id == Trial.condition_run_id)
                 .join(Participant, Participant.id == ConditionRun.participant_id)
                 .where(Participant.study_id == study_id))
    result = session.execute(query.execution_options(yield_per=batch_size))
    yield from result.mappings()


def count_samples(session: Session, *, trial_id: int) -> int:
    """How many samples of the trial are stored."""
    return session.scalar(select(func.count()).select_from(TrialSample)
                          .where(TrialSample.trial_id == trial_id)) or 0
