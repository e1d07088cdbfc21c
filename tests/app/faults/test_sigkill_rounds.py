"""SIGKILL of the server at random moments (seeded): in a trial, in a questionnaire and between
steps. After each restart everything the participant was told was saved is there, and the
participant resumes where they were (an interrupted trial as a new attempt); in the end the
study is complete, with no answer stored twice."""

from __future__ import annotations

import random
import threading

import httpx
import pytest

from app import storage
from app.db import Database
from app.pilot.participant import ScriptedParticipant
from tests.app.faults.conftest import wait_for
from tests.app.server.conftest import ServerProcess
from tests.app.server.test_study_e2e import enrol

pytestmark = pytest.mark.slow

SEED = 20240611
PHASES = ("trial", "questionnaire", "between")


def _state(url: str, token: str) -> dict | None:
    try:
        r = httpx.get(f"{url}/api/p/{token}/state", timeout=2.0)
        return r.json() if r.status_code == 200 else None
    except httpx.HTTPError:
        return None


def _moment(phase: str, url: str, token: str, rng: random.Random) -> float:
    """Wait until the participant is in ``phase``; the seeded delay before the kill [s]."""
    def there() -> bool:
        s = _state(url, token)
        if not s or s["step"] is None:
            return False
        step = s["step"]
        if phase == "trial":
            return s["running"]
        if phase == "questionnaire":
            return step["kind"] == "questionnaire"
        return step["kind"] == "trial" and not s["running"] and step["id"] != "c1.trial1"  # after a questionnaire

    wait_for(there, 120, f"the participant reaching a {phase}")
    return {"trial": rng.uniform(0.5, 3.0), "questionnaire": rng.uniform(0.1, 1.0),
            "between": rng.uniform(0.1, 0.8)}[phase]


def _check_saved(db: Database, pid: int, order: list[str], done: list[tuple[str, str]]) -> None:
    """Every trial and questionnaire the server acknowledged is stored."""
    with db.session() as s:
        trials = storage.list_trials(s, participant_id=pid)
        answers = storage.list_questionnaires(s, participant_id=pid)
    completed = {t.step_id for t in trials if t.status.value == "completed"}
    stored = {(a.condition_id, a.instrument) for a in answers}
    for kind, step_id in done:
        if kind == "trial":
            assert step_id in completed, (step_id, [(t.step_id, t.status.value) for t in trials])
        elif kind == "questionnaire":
            position, instrument = step_id.split(".")
            assert (order[int(position[1:]) - 1], instrument) in stored, (step_id, stored)
    assert len(answers) == len(stored)  # nothing stored twice


def test_sigkill_in_a_trial_a_questionnaire_and_between_them_loses_nothing(tmp_path):
    rng = random.Random(SEED)
    url = f"sqlite:///{tmp_path / 'study.db'}"
    server = ServerProcess(url, tmp_path).start()
    enrolled, token = enrol(server)
    pid, order = enrolled["id"], enrolled["condition_order"]
    db = Database(url)
    done: list[tuple[str, str]] = []
    try:
        for phase in PHASES:
            p = ScriptedParticipant(server.url, token, think_s=1.0, answer_s=1.2)
            errors: list[BaseException] = []
            runner = threading.Thread(target=lambda: _run(p, errors), daemon=True)
            runner.start()
            delay = _moment(phase, server.url, token, rng)
            threading.Event().wait(delay)
            before = _state(server.url, token)
            server.kill()
            runner.join(30)
            assert not runner.is_alive() and errors, f"the participant did not notice the kill in the {phase}"
            p.close()
            done += p.done
            _check_saved(db, pid, order, done)
            server = ServerProcess(url, tmp_path).start()
            after = _state(server.url, token)
            assert after is not None and after["status"] == "active"
            if before["running"]:  # killed in a trial: offered again as a new attempt
                assert after["step"]["id"] == before["step"]["id"] and not after["running"]
                assert after["attempt"] >= 1 and "interrupted" in after["next"]
            else:  # nothing was in flight: the same step
                assert after["step"]["id"] == before["step"]["id"] and not after["running"]
            _check_saved(db, pid, order, done)
        p = ScriptedParticipant(server.url, token)
        final = p.run()
        p.close()
        done += p.done
        assert final["status"] == "complete"
        _check_saved(db, pid, order, done)
        with db.session() as s:
            trials = storage.list_trials(s, participant_id=pid)
            answers = storage.list_questionnaires(s, participant_id=pid)
            status = storage.get_participant(s, participant_id=pid).status.value
        assert status == "completed"
        by_step: dict[str, list] = {}
        for t in sorted(trials, key=lambda t: t.attempt):
            by_step.setdefault(t.step_id, []).append((t.attempt, t.status.value))
        assert len(by_step) == 2 * len(order)  # a training and a test trial per condition
        for step_id, attempts in by_step.items():  # interrupted attempts, then one completed
            assert [a for a, _ in attempts] == list(range(1, len(attempts) + 1)), (step_id, attempts)
            assert [st for _, st in attempts] == ["interrupted"] * (len(attempts) - 1) + ["completed"]
        assert sum(len(a) > 1 for a in by_step.values()) >= 1  # the trial killed in round one
        assert sorted((a.condition_id, a.instrument) for a in answers) == sorted(
            (c, i) for c in order for i in ("nasa_tlx", "likert"))
    finally:
        server.stop()
        db.dispose()


def _run(p: ScriptedParticipant, errors: list[BaseException]) -> None:
    try:
        p.run()
    except BaseException as exc:  # noqa: BLE001 - the server was killed under it
        errors.append(exc)
