"""SampleWriter: microsecond appends, flushes within a second, survives an unreachable database."""

from __future__ import annotations

import gc
import sqlite3
import time

import numpy as np
import pytest

from app import storage
from app.db import Database
from app.db.migrate import upgrade
from app.storage import Sample, SampleWriter, WriterState
from tests.app.conftest import admin_execute, database_url


def make_sample(i: int, *, as_numpy: bool = False) -> Sample:
    """A sample whose every value is different and derived from ``i``."""
    seq = (lambda v: np.asarray(v, dtype=np.float64)) if as_numpy else tuple
    return Sample(t=i / 60, stick=seq([0.5, -0.25]), buttons=i % 4,
                  q=seq([0.1 * k + i for k in range(7)]), qd_cmd=seq([-0.01 * k for k in range(7)]),
                  ee_pos=seq([0.4, 0.0, 0.3 + i * 1e-3]), ee_quat=seq([1.0, 0.0, 0.0, 0.0]),
                  cup_pos=seq([0.5, 0.1, 0.05]), cup_quat=seq([0.0, 1.0, 0.0, 0.0]),
                  flags=np.int64(i % 2) if as_numpy else i % 2)  # type: ignore[arg-type]  # a NumPy int on purpose


def stored_count(database: Database, trial_id: int) -> int:
    with database.session() as session:
        return storage.count_samples(session, trial_id=trial_id)


def wait_for(condition, timeout_s: float, step_s: float = 0.02) -> float:
    """Seconds until ``condition()`` held; fails the test after ``timeout_s``."""
    start = time.monotonic()
    while not condition():
        if time.monotonic() - start > timeout_s:
            pytest.fail(f"condition not met within {timeout_s} s")
        time.sleep(step_s)
    return time.monotonic() - start


def test_append_takes_microseconds(database, trial):
    samples = [make_sample(i) for i in range(20_000)]
    with SampleWriter(database, flush_interval_s=0.05) as writer:
        durations = []
        for sample in samples:  # the writer flushes meanwhile: appends contend with it
            start = time.perf_counter()
            writer.append(trial.id, sample)
            durations.append(time.perf_counter() - start)
    mean_us = 1e6 * sum(durations) / len(durations)
    median_us = 1e6 * sorted(durations)[len(durations) // 2]
    assert mean_us < 50 and median_us < 20, f"append: mean {mean_us:.1f} us, median {median_us:.1f}"
    assert stored_count(database, trial.id) == 20_000


def test_samples_reach_the_database_within_a_second_without_a_flush(database, trial):
    with SampleWriter(database) as writer:
        for i in range(60):
            writer.append(trial.id, make_sample(i))
        elapsed = wait_for(lambda: stored_count(database, trial.id) == 60, timeout_s=3)
        assert elapsed < 1.0
        assert writer.status.state is WriterState.ok
        assert (writer.status.written, writer.status.pending) == (60, 0)


def test_samples_come_back_one_row_per_sample_in_order(database, session, trial):
    with SampleWriter(database, chunk_size=7) as writer:
        for i in range(50):
            writer.append(trial.id, make_sample(i, as_numpy=i % 2 == 0))
    rows = list(storage.iter_samples(session, trial_ids=[trial.id], batch_size=16))
    assert [r["seq"] for r in rows] == list(range(50))
    assert tuple(rows[0].keys()) == storage.SAMPLE_COLUMNS
    row = rows[7]
    assert row["t"] == pytest.approx(7 / 60)
    assert (row["stick_x"], row["stick_y"], row["buttons"], row["flags"]) == (0.5, -0.25, 3, 1)
    assert [row[f"q{k}"] for k in range(1, 8)] == pytest.approx([0.1 * k + 7 for k in range(7)])
    assert (row["ee_z"], row["cup_qx"], row["qd_cmd7"]) == (
        pytest.approx(0.307), 1.0, pytest.approx(-0.06))
    assert isinstance(rows[8]["buttons"], int) and isinstance(rows[8]["flags"], int)
    study_id = trial.condition_run.participant.study_id
    assert len(list(storage.iter_samples(session, study_id=study_id))) == 50
    assert list(storage.iter_samples(session, study_id=study_id + 1)) == []


def test_a_sample_without_a_cup_is_stored_with_null_there_and_nowhere_else(database, session, trial):
    """A real arm's samples: no simulated cup. A missing joint is still refused."""
    with SampleWriter(database) as writer:
        writer.append(trial.id, make_sample(0)._replace(cup_pos=None, cup_quat=None))
        writer.append(trial.id, make_sample(1))
        with pytest.raises(storage.InvalidValueError, match="a sample's q has 7 values"):
            writer.append(trial.id, make_sample(2)._replace(q=None))
    robot, simulated = storage.iter_samples(session, trial_ids=[trial.id])
    cup = [f"cup_{a}" for a in ("x", "y", "z", "qw", "qx", "qy", "qz")]
    assert [robot[c] for c in cup] == [None] * 7
    assert all(v is not None for k, v in robot.items() if k not in cup)
    assert simulated["cup_qx"] == 1.0


def test_a_sample_of_the_wrong_shape_is_refused_at_once(database, trial):
    with SampleWriter(database) as writer:
        with pytest.raises(storage.InvalidValueError, match=r"a sample's q has 7 values; got 6 \(trial \d+\)"):
            writer.append(trial.id, make_sample(0)._replace(q=(0.0,) * 6))


def test_samples_of_an_unknown_trial_or_with_nan_are_kept_and_reported(database, trial):
    writer = SampleWriter(database)
    writer.append(trial.id, make_sample(0))
    writer.append(987654, make_sample(1))
    writer.append(trial.id, make_sample(2)._replace(t=float("nan")))
    writer.append(trial.id, make_sample(3))
    assert writer.flush(timeout_s=5)
    status = writer.status
    assert (status.written, status.rejected, status.pending) == (2, 2, 0)
    assert "refused" in status.last_error
    with pytest.raises(storage.SamplesNotWrittenError, match="2 were refused"):
        writer.close()
    assert sorted(trial_id for trial_id, _, _ in writer.unwritten()) == [trial.id, 987654]
    assert stored_count(database, trial.id) == 2


def test_close_writes_what_is_left_and_then_refuses_samples(database, trial):
    writer = SampleWriter(database, flush_interval_s=30)
    for i in range(500):
        writer.append(trial.id, make_sample(i))
    writer.close()
    assert stored_count(database, trial.id) == 500
    assert writer.status.state is WriterState.closed
    with pytest.raises(storage.StorageError, match="closed"):
        writer.append(trial.id, make_sample(0))


def test_a_second_writer_continues_the_trial_numbering(database, session, trial):
    for start in (0, 10):
        with SampleWriter(database) as writer:
            for i in range(start, start + 10):
                writer.append(trial.id, make_sample(i))
    rows = list(storage.iter_samples(session, trial_ids=[trial.id]))
    assert [r["seq"] for r in rows] == list(range(20))
    assert [round(r["t"] * 60) for r in rows] == list(range(20))


#: one control period at 60 Hz [s]: no append may cost the loop a frame
FRAME_S = 1 / 60


def _outage(writer, changes, trial_id, release, total_before, *, failure_after_s):
    """Append at 120 Hz through an outage, then ``release`` it; returns (seconds until the
    writer reported ``failed``, the durations of the appends [s], samples appended)."""
    durations = []
    appended = 0
    gc.collect()
    gc.freeze()  # the test session's big heap would add collector pauses of tens of ms
    try:
        start = time.monotonic()
        while WriterState.failed not in changes:
            begin = time.perf_counter()
            writer.append(trial_id, make_sample(total_before + appended))
            durations.append(time.perf_counter() - begin)
            appended += 1
            time.sleep(1 / 120)
            if time.monotonic() - start > failure_after_s + 20:
                pytest.fail(f"the writer never reported a failure (changes: {changes})")
        to_failed = time.monotonic() - start
    finally:
        gc.unfreeze()
    assert writer.status.state is WriterState.failed
    assert writer.status.pending == appended, "samples must wait in memory during the outage"
    assert writer.status.last_error
    release()
    assert writer.flush(timeout_s=30), f"not written after the outage: {writer.status}"
    assert writer.status.state is WriterState.ok
    assert changes[-3:] == [WriterState.retrying, WriterState.failed, WriterState.ok]
    return to_failed, durations, appended


def _assert_appends_did_not_wait(durations):
    """Appends never wait for the database; the worst case is the GIL's switch interval
    (5 ms) while the writer's thread runs Python, still well inside a control period."""
    median_us = 1e6 * sorted(durations)[len(durations) // 2]
    # a wait on the database takes milliseconds; on a loaded 2-core machine an append that
    # does not wait has been measured at 1 to 60 us
    assert median_us < 500, f"median append {median_us:.0f} us during the outage"
    p99 = sorted(durations)[int(0.99 * (len(durations) - 1))]
    assert p99 < FRAME_S, f"1% of appends took {p99 * 1e3:.1f} ms or more"
    # a single append may lose the CPU to another process, but never for a database timeout
    assert max(durations) < 0.25, f"an append took {max(durations) * 1e3:.1f} ms"


def _writer(database, failure_after_s):
    changes: list[WriterState] = []
    writer = SampleWriter(database, flush_interval_s=0.1, retry_interval_s=0.1,
                          failure_after_s=failure_after_s,
                          on_state_change=lambda status: changes.append(status.state))
    return writer, changes


def test_sqlite_locked_by_another_writer_keeps_the_samples_until_it_is_free(tmp_path):
    """A real second connection holds SQLite's write lock for seconds."""
    path = tmp_path / "study.db"
    upgrade(f"sqlite:///{path}")
    database = Database(f"sqlite:///{path}", busy_timeout_s=0.05)
    try:
        with database.session() as session:
            trial = _make_trial(session)
        writer, changes = _writer(database, failure_after_s=1.0)
        for i in range(30):
            writer.append(trial.id, make_sample(i))
        assert writer.flush(timeout_s=5)
        locker = sqlite3.connect(path, isolation_level=None)
        locker.execute("BEGIN EXCLUSIVE")
        to_failed, durations, appended = _outage(
            writer, changes, trial.id, lambda: locker.execute("COMMIT"), 30, failure_after_s=1.0)
        locker.close()
        assert 0.9 <= to_failed < 5
        _assert_appends_did_not_wait(durations)
        writer.close()
        assert stored_count(database, trial.id) == 30 + appended
    finally:
        database.dispose()


@pytest.mark.slow
def test_postgres_stopped_and_restarted_loses_no_sample(private_postgres):
    """A real PostgreSQL server goes away for seconds and comes back on the same port."""
    admin_execute(private_postgres.admin_url, "CREATE DATABASE outage")
    url = database_url(private_postgres.admin_url, "outage")
    upgrade(url)
    database = Database(url, busy_timeout_s=1.0)
    try:
        with database.session() as session:
            trial = _make_trial(session)
        writer, changes = _writer(database, failure_after_s=1.0)
        for i in range(30):
            writer.append(trial.id, make_sample(i))
        assert writer.flush(timeout_s=5)
        private_postgres.stop()
        to_failed, durations, appended = _outage(
            writer, changes, trial.id, private_postgres.start, 30, failure_after_s=1.0)
        assert 0.9 <= to_failed < 10
        _assert_appends_did_not_wait(durations)
        writer.close()
        with database.session() as session:
            rows = list(storage.iter_samples(session, trial_ids=[trial.id]))
        assert [r["seq"] for r in rows] == list(range(30 + appended))
        assert [round(r["t"] * 60) for r in rows] == list(range(30 + appended))
    finally:
        database.dispose()


def _make_trial(session):
    study = storage.create_study(session, name="outage", protocol_name="p", protocol_yaml="x: 1")
    participant, _ = storage.enrol_participant(
        session, study_id=study.id,
        plan=storage.ConditionPlan(condition_order=["ms"], method="fixed"))
    return storage.start_trial(session, condition_run_id=participant.condition_runs[0].id,
                               step_id="c1.trial1", trial_index=1, kind="test")
