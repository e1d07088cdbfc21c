"""PostgreSQL stopped for several seconds in the middle of a trial, then started again: the
session goes on (the robot moves, the status keeps coming), the samples wait in memory and
are written when the database is back, nothing is lost (about 60 samples per second of the
trial, numbered without a gap, a button press made during the outage among the events), and
the experimenter is told (``sample_writer`` on ``/api/health``, then on ``/api/admin/live``)."""

from __future__ import annotations

import time

import httpx
import pytest
from sqlalchemy import func, select

from app import storage
from app.db import Database
from app.db.models import TrialSample
from tests.app.conftest import admin_execute, database_url
from tests.app.faults.conftest import Page, protocol_file, wait_for
from tests.app.server.conftest import ServerProcess
from tests.app.server.test_study_e2e import enrol

pytestmark = pytest.mark.slow

TRIAL_S = 22.0
OUTAGE_S = 7.0  # longer than the writer's failure_after_s (5 s): the state becomes "failed"


def health(url: str) -> dict:
    return httpx.get(url + "/api/health", timeout=5.0).json()


def test_the_trial_survives_a_database_outage_and_loses_no_sample(private_postgres, tmp_path):
    admin_url = private_postgres.admin_url
    admin_execute(admin_url, "CREATE DATABASE outage")
    url = database_url(admin_url, "outage")
    server = ServerProcess(url, tmp_path, protocol=str(protocol_file(tmp_path, TRIAL_S))).start()
    page = None
    try:
        enrolled, token = enrol(server)
        admin = server.admin()  # logged in while the database is there
        base = f"{server.url}/api/p/{token}"
        assert httpx.post(base + "/consent").status_code == 200
        page = Page(server.url, token, axes=[0.6, 0.3])
        state = httpx.post(base + "/trials/c1.trial1/start", timeout=30).json()
        assert state["running"]
        time.sleep(3.0)

        private_postgres.stop()
        down_at = time.monotonic()
        states = [wait_for(lambda: health(server.url)["sample_writer"] != "ok" and health(server.url), 10,
                           "the writer reporting the outage")["sample_writer"]]
        page.buttons["gripper"] += 1  # a press while the database is away: its event must not be lost
        while time.monotonic() - down_at < OUTAGE_S:
            states.append(health(server.url)["sample_writer"])
            time.sleep(0.25)
        statuses = page.of("status", since=down_at + 0.5)
        private_postgres.start()
        up_at = time.monotonic()

        assert "failed" in states, states  # told: samples waiting longer than the writer tolerates
        assert len(statuses) >= 10 * (OUTAGE_S - 1) * 0.8  # the page kept getting its status
        t_left = [s["t_left"] for s in statuses]
        assert all(s["running"] for s in statuses) and t_left == sorted(t_left, reverse=True) and t_left[0] > t_left[-1]
        wait_for(lambda: health(server.url)["sample_writer"] == "ok", 30, "the writer writing again")
        writer = admin.get("/api/admin/live").json()["sample_writer"]
        assert writer["state"] == "ok" and writer["rejected"] == 0 and writer["pending"] < 200, writer
        assert writer["written"] >= 60 * (up_at - down_at) * 0.9  # the backlog is in

        wait_for(lambda: not httpx.get(base + "/state").json()["running"], TRIAL_S + 20, "the trial's end")
        page.close()
        page = None
        db = Database(url)
        with db.session() as s:
            trial = storage.list_trials(s, participant_id=enrolled["id"])[0]
            assert trial.status.value == "completed"  # its end was stored after the outage
            n = storage.count_samples(s, trial_id=trial.id)
            top = s.scalar(select(func.max(TrialSample.seq)).where(TrialSample.trial_id == trial.id))
            kinds = [e.kind for e in storage.list_events(s, participant_id=enrolled["id"])]
        db.dispose()
        assert 0.9 * 60 * TRIAL_S <= n <= 60 * TRIAL_S + 5, n
        assert top == n - 1  # numbered without a gap: nothing lost in the middle
        assert "gripper" in kinds and "trial_end" in kinds, kinds
        admin.close()
    finally:
        if page is not None:
            page.close()
        server.stop()
