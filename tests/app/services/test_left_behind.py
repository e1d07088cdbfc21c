"""The sweep of servers sharing a database, on SQLite and PostgreSQL: a trial whose server
is gone is interrupted once two sweeps in a row found that server stopped, and a server
that was missing for one sweep only (a database restart drops every lock until each
server's next sweep takes its own again) keeps its trial."""

from __future__ import annotations

import pytest

from app import storage
from app.db.server_presence import ServerPresence
from app.services.flow import Flow
from app.services.left_behind import LeftBehindSweep
from tests.app.services.conftest import next_step, run_step, where_now


def start_a_trial(database, flow: Flow, participant_id: int) -> int:
    """Walk to the first trial and start it (on ``flow``'s server); its id."""
    while True:
        where, _ = where_now(database, flow, participant_id)
        step = where.step
        assert step is not None  # the short protocol has a trial before its end
        if step.kind == "trial":
            return run_step(database, participant_id, lambda db, p: flow.start_trial(db, p, step.id)).trial_id
        run_step(database, participant_id, next_step(flow, where))


@pytest.fixture
def other_server(database):
    """Another server's presence on the database, holding its lock."""
    presence = ServerPresence(database.engine).hold()
    yield presence
    presence.release()


@pytest.fixture
def sweep(database):
    presence = ServerPresence(database.engine).hold()
    yield LeftBehindSweep(database, Flow(server_id=presence.id), presence)
    presence.release()


def status(database, trial_id: int) -> storage.TrialStatus:
    with database.session() as s:
        return storage.get_trial(s, trial_id=trial_id).status


def test_a_stopped_servers_trial_is_interrupted_at_the_second_sweep_that_finds_it_stopped(
        database, participant_id, other_server, sweep):
    trial_id = start_a_trial(database, Flow(server_id=other_server.id), participant_id)
    assert sweep.sweep() == [] and status(database, trial_id) is storage.TrialStatus.running  # it runs
    other_server.release()  # the server stops
    assert sweep.sweep() == [] and status(database, trial_id) is storage.TrialStatus.running  # once: maybe a restart
    assert sweep.sweep() == [trial_id] and status(database, trial_id) is storage.TrialStatus.interrupted


def test_a_server_missing_for_one_sweep_only_keeps_its_trial(database, participant_id, other_server, sweep):
    trial_id = start_a_trial(database, Flow(server_id=other_server.id), participant_id)
    other_server.release()  # its lock dropped, as by a database restart ...
    assert sweep.sweep() == []
    other_server.hold()  # ... and taken again at its own next sweep
    assert sweep.sweep() == [] and sweep.sweep() == []
    assert status(database, trial_id) is storage.TrialStatus.running
