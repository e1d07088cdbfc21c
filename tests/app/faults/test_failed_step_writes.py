"""A real server whose database refuses the session event of a step, on the SQLite file and
on PostgreSQL (a trigger fails every insert of a ``session`` event until it is dropped).

The step's other writes must not stay behind without it: a questionnaire whose event
failed is not stored, so the participant's retry goes through once the database takes
events again; a trial whose end could not be stored stays running until the server's
retry stores its end and its event together. Before, the answers stayed and every retry
was 409 "already submitted", and the trial was completed while the session still ran it:
stuck for good.
"""

from __future__ import annotations

import time

import httpx
import pytest
from sqlalchemy import create_engine, text

from app import storage
from app.db import Database
from tests.app.faults.conftest import Page, protocol_file, wait_for
from tests.app.server.conftest import ServerProcess
from tests.app.server.test_study_e2e import enrol
from tests.app.services.conftest import answers_of

pytestmark = pytest.mark.slow

TRIAL_S = 1.5

_REFUSE = {
    "sqlite": ["CREATE TRIGGER refuse_session_events BEFORE INSERT ON events WHEN NEW.kind = 'session' "
               "BEGIN SELECT RAISE(ABORT, 'the test refuses session events'); END"],
    "postgresql": [
        "CREATE FUNCTION refuse_session_events() RETURNS trigger LANGUAGE plpgsql AS $$ BEGIN "
        "IF NEW.kind = 'session' THEN RAISE EXCEPTION 'the test refuses session events'; END IF; "
        "RETURN NEW; END $$",
        "CREATE TRIGGER refuse_session_events BEFORE INSERT ON events FOR EACH ROW "
        "EXECUTE FUNCTION refuse_session_events()"],
}
_ALLOW = {"sqlite": ["DROP TRIGGER refuse_session_events"],
          "postgresql": ["DROP TRIGGER refuse_session_events ON events", "DROP FUNCTION refuse_session_events()"]}


def run_sql(url: str, statements: list[str]) -> None:
    engine = create_engine(Database(url).url)
    with engine.begin() as c:
        for statement in statements:
            c.execute(text(statement))
    engine.dispose()


@pytest.fixture
def study(empty_database_url, backend, tmp_path):
    """(server, base URL of the participant's API, participant id, backend) with consent given."""
    server = ServerProcess(empty_database_url, tmp_path,
                           protocol=str(protocol_file(tmp_path, TRIAL_S, page_needs=("input",)))).start()
    enrolled, token = enrol(server)
    base = f"{server.url}/api/p/{token}"
    assert httpx.post(base + "/consent").status_code == 200
    page = Page(server.url, token, axes=[0.0, 0.0])
    yield server, base, enrolled["id"], empty_database_url, backend
    page.close()
    server.stop()


def state(base: str) -> dict:
    return httpx.get(base + "/state", timeout=10).json()


def test_answers_whose_step_failed_are_not_kept_and_the_retry_goes_through(study):
    server, base, pid, url, backend = study
    httpx.post(base + "/trials/c1.trial1/start", timeout=30).raise_for_status()
    wait_for(lambda: state(base)["step"]["id"] == "c1.nasa_tlx", TRIAL_S + 15, "the questionnaire")
    answers = {"answers": answers_of("nasa_tlx")}

    run_sql(url, _REFUSE[backend])
    r = httpx.post(base + "/questionnaires/c1.nasa_tlx", json=answers, timeout=10)
    assert r.status_code >= 500, r.text
    assert state(base)["step"]["id"] == "c1.nasa_tlx"
    db = Database(url)
    with db.session() as s:
        assert storage.list_questionnaires(s, participant_id=pid) == []  # nothing half-stored
    run_sql(url, _ALLOW[backend])

    r = httpx.post(base + "/questionnaires/c1.nasa_tlx", json=answers, timeout=10)
    assert r.status_code == 200, r.text
    assert r.json()["step"]["id"] == "c1.likert"
    assert httpx.post(base + "/questionnaires/c1.nasa_tlx", json=answers, timeout=10).status_code == 200
    with db.session() as s:
        assert len(storage.list_questionnaires(s, participant_id=pid)) == 1  # the retry stored nothing again
    db.dispose()


def test_a_trial_end_whose_step_failed_is_stored_whole_when_the_database_takes_it(study):
    server, base, pid, url, backend = study
    httpx.post(base + "/trials/c1.trial1/start", timeout=30).raise_for_status()
    run_sql(url, _REFUSE[backend])
    time.sleep(TRIAL_S + 3.0)  # the trial has ended; the server keeps retrying to store its end
    db = Database(url)
    with db.session() as s:
        [trial] = storage.list_trials(s, participant_id=pid)
        assert trial.status is storage.TrialStatus.running  # not completed without its session event
    assert state(base)["running"]
    run_sql(url, _ALLOW[backend])

    wait_for(lambda: state(base)["step"]["id"] == "c1.nasa_tlx", 15, "the trial's end stored")
    with db.session() as s:
        [trial] = storage.list_trials(s, participant_id=pid)
        assert trial.status is storage.TrialStatus.completed
        finishes = [e for e in storage.list_events(s, participant_id=pid, kind="session")
                    if e.payload["action"] == "finish_trial"]
        assert len(finishes) == 1
    db.dispose()
    assert "could not store the end" not in server.log_tail(200)
