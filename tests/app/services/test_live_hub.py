"""The live hub called directly (no HTTP) on a real database with real worker processes:
a participant's live session opens, a trial of the short protocol (4 s) starts, waits for
the page, runs on the input that arrives and ends by time; what the session reported is
stored, and closing the session ends its worker."""

from __future__ import annotations

import json
import os
import time

import numpy as np
import pytest

from app import storage
from app.services.conditions import StudyConditions
from app.services.flow import Flow
from app.services.live import LiveHub
from tests.app.live.conftest import StickFeeder, wait_until
from tests.app.services.conftest import run_step, session_events

TRAINING_S = 4.0  # the short protocol's first trial [s]
PAGE_READY = json.dumps({"type": "page", "view": True, "input": "gamepad", "render_fps": 60.0})


@pytest.fixture
def hub(database, tmp_path):
    """A live hub with a worker process per session; its first condition (mode switching) needs no map."""
    live = LiveHub(database, Flow(), StudyConditions(tmp_path / "maps"), max_sessions=2, workers=True)
    yield live
    live.close()


def start_first_trial(database, hub: LiveHub, participant_id: int) -> tuple[str, int]:
    """Consent, then the first trial through the hub: its step id and stored trial id."""
    where = run_step(database, participant_id, hub.flow.consent)
    assert where.step is not None
    step_id = where.step.id
    started = run_step(database, participant_id, lambda db, p: hub.start_trial(db, p, step_id))
    assert started.state.running and started.state.step == step_id
    with database.session() as s:
        trial = storage.running_trial(s, participant_id=participant_id)
        assert trial is not None
        return step_id, trial.id


def stored_kinds(database, participant_id: int) -> list[str]:
    with database.session() as s:
        return [e.kind for e in storage.list_events(s, participant_id=participant_id)]


def worker_gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def test_a_trial_waits_for_the_page_runs_on_its_input_ends_by_time_and_is_stored(database, hub, participant_id):
    step_id, trial_id = start_first_trial(database, hub, participant_id)
    wait_until(lambda: hub.status_of(participant_id)["running"], 2, "the worker's status of the trial")
    status = hub.status_of(participant_id)
    assert status["running"] and status["clock"] == "waiting" and status["t_left"] == TRAINING_S
    assert status["trial_id"] == trial_id and status["pages_open"] == 0
    assert set(status["waiting_for"]) == {"page"}
    assert hub.view_path(participant_id) == f"/viser/{hub.key_of(participant_id)}/"
    assert hub.participant_status(participant_id)["running"]
    runtime = hub.existing(participant_id)
    channel = runtime.open_input()
    home = runtime.joint_positions()
    began = time.monotonic()
    with StickFeeder(channel, lambda t: (1.0, 0.0)):
        channel.receive(PAGE_READY)
        wait_until(lambda: hub.status_of(participant_id)["clock"] == "running", 5, "the clock to start")
        wait_until(lambda: "ticks" in hub.status_of(participant_id)["stats"], 5, "the worker's loop statistics")
        stats = hub.status_of(participant_id)["stats"]
        assert stats["worker_pid"] == runtime.pid and stats["ticks"] > 0 and stats["loop_errors"] == {}
        wait_until(lambda: not hub.status_of(participant_id)["running"], TRAINING_S + 5, "the trial to end")
    assert time.monotonic() - began > TRAINING_S
    assert np.abs(runtime.joint_positions() - home).max() > 0.01  # the stick moved the arm
    hub.settle()  # the trial's end stored, after its samples
    assert hub.status_of(participant_id)["trial_id"] is None
    assert hub.status_of(participant_id)["last_end"] == {"trial_id": trial_id, "reason": "completed"}
    with database.session() as s:
        trial = storage.get_trial(s, trial_id=trial_id)
        assert trial.status is storage.TrialStatus.completed
        assert trial.duration_s == pytest.approx(TRAINING_S, abs=0.05) and trial.paused_s == 0.0
        assert trial.waited_s > 0  # the page came after the start
        samples = storage.count_samples(s, trial_id=trial_id)
    # about 60 a second on the worker's real clock, less what a busy machine gives up
    assert 0.75 * 60 * TRAINING_S < samples <= 60 * TRAINING_S + 2
    assert session_events(database, participant_id)[-1] == {"action": "finish_trial", "step": step_id}
    wait_until(lambda: "trial_end" in stored_kinds(database, participant_id), 5, "the live events stored")
    kinds = stored_kinds(database, participant_id)
    assert kinds.index("trial_start") < kinds.index("clock_start") < kinds.index("trial_end")


def test_closing_the_session_aborts_its_trial_and_ends_its_worker(database, hub, participant_id):
    step_id, trial_id = start_first_trial(database, hub, participant_id)
    runtime = hub.existing(participant_id)
    assert runtime.alive and not worker_gone(runtime.pid)
    assert hub.close_session(participant_id, "the test is over")
    assert not runtime.alive and worker_gone(runtime.pid)
    assert hub.existing(participant_id) is None and hub.status_of(participant_id) is None
    assert hub.view_path(participant_id) is None
    with database.session() as s:
        assert storage.get_trial(s, trial_id=trial_id).status is storage.TrialStatus.aborted
        assert storage.running_trial(s, participant_id=participant_id) is None
    assert session_events(database, participant_id)[-1] == {"action": "interrupt_trial", "step": step_id}
    wait_until(lambda: "session_closed" in stored_kinds(database, participant_id), 5, "the closing stored")
    with database.session() as s:
        (closed,) = storage.list_events(s, participant_id=participant_id, kind="session_closed")
    assert closed.payload == {"reason": "the test is over", "trial_id": trial_id}
    assert not hub.close_session(participant_id, "again")  # nothing left to close


def test_a_warm_worker_serves_the_next_session_at_once_and_is_replaced(database, tmp_path, participant_id):
    """With an idle worker kept started, a participant's session is ready in well under a
    second (a worker of its own takes seconds), reports as its own, and the pool refills."""
    hub = LiveHub(database, Flow(), StudyConditions(tmp_path / "maps"), max_sessions=2, workers=True,
                  warm_workers=1)
    try:
        wait_until(lambda: hub.warm.ready == 1, 60, "the idle worker")
        idle_pid = hub.warm._ready[0].pid
        began = time.monotonic()
        runtime = hub.runtime(participant_id)
        assert time.monotonic() - began < 1.0 and runtime.pid == idle_pid
        wait_until(lambda: hub.warm.ready == 1, 60, "a new idle worker")
        assert hub.warm._ready[0].pid != idle_pid
        step_id, trial_id = start_first_trial(database, hub, participant_id)
        assert hub.existing(participant_id) is runtime
        channel = runtime.open_input()
        with StickFeeder(channel, lambda t: (1.0, 0.0)):
            channel.receive(PAGE_READY)
            wait_until(lambda: not hub.status_of(participant_id)["running"], TRAINING_S + 10, "the trial to end")

        def stored_status() -> storage.TrialStatus:
            hub.settle()
            with database.session() as s:
                return storage.get_trial(s, trial_id=trial_id).status

        # what the warm worker reported went to this participant; the end may come in the
        # worker's next batch after the status that shows it (seen once on a loaded CI machine)
        wait_until(lambda: stored_status() is storage.TrialStatus.completed, 10, "the trial stored as completed")
        with database.session() as s:
            assert storage.count_samples(s, trial_id=trial_id) > 0.75 * 60 * TRAINING_S
        wait_until(lambda: "trial_end" in stored_kinds(database, participant_id), 5, "the live events stored")
        spare = hub.warm._ready[0]
    finally:
        hub.close()
    assert worker_gone(spare.pid) and worker_gone(runtime.pid)  # the idle one closed with the hub
