"""Two ``teleop-study serve`` processes on one database, as a lab behind a load balancer runs
them: each participant step is sent to both at the same instant, and still happens once.

The steps are serialised by the participant's row in the database (``lock_participant``),
not by a lock in one process's memory; with the lock in memory only, both processes read
the state before either wrote, both recorded the step, and the doubled session event left
the participant's state unreadable.
"""

from __future__ import annotations

import threading
import time
from collections import Counter
from pathlib import Path

import httpx
import pytest

from app import storage
from app.db import Database
from study_protocol import get_instrument
from tests.app.faults.conftest import Page, protocol_file, wait_for
from tests.app.server.conftest import ServerProcess
from tests.app.server.test_study_e2e import enrol
from tests.app.services.conftest import answers_of

pytestmark = pytest.mark.slow

TRIAL_S = 1.0
RACERS = 12  # participants whose consent is raced


def start_together(url: str, folder: Path, names: tuple[str, ...], trial_s: float) -> list[ServerProcess]:
    """Servers started at the same moment on one database (their migrations and start-up
    race too), each in a folder of its own."""
    protocol = str(protocol_file(folder, trial_s, page_needs=("input",)))
    servers = [ServerProcess(url, folder / name, protocol=protocol) for name in names]
    starting = [threading.Thread(target=s.start) for s in servers]
    for t in starting:
        t.start()
    for t in starting:
        t.join()
    for s in servers:
        assert s.proc is not None and s.proc.poll() is None, s.log_tail()
    return servers


@pytest.fixture
def two_servers(empty_database_url, tmp_path):
    """Two servers on one empty database, started together, with trials of TRIAL_S."""
    servers = start_together(empty_database_url, tmp_path, ("a", "b"), TRIAL_S)
    yield servers, empty_database_url
    for s in servers:
        s.stop()


def at_once(*calls) -> list[httpx.Response]:
    """Each call in its own thread, released together."""
    gate, out = threading.Barrier(len(calls)), [None] * len(calls)

    def run(i, call):
        gate.wait()
        out[i] = call()

    threads = [threading.Thread(target=run, args=(i, c)) for i, c in enumerate(calls)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    return out  # type: ignore[return-value]


def stored(url: str, read, participant_id: int):
    """``read(session, participant_id=...)`` (a storage listing) on a connection of its own."""
    db = Database(url)
    try:
        with db.session() as s:
            return read(s, participant_id=participant_id)
    finally:
        db.dispose()


def session_actions(url: str, participant_id: int) -> Counter:
    events = stored(url, lambda s, participant_id: storage.list_events(s, participant_id=participant_id,
                                                                        kind="session"), participant_id)
    return Counter((e.payload["action"], e.payload.get("step")) for e in events)


def test_each_step_sent_to_both_servers_at_once_happens_once(two_servers):
    (a, b), url = two_servers
    enrolled = [enrol(a if i % 2 else b) for i in range(RACERS)]
    assert len({e["code"] for e, _ in enrolled}) == RACERS  # enrolments through both are distinct

    for body, token in enrolled:
        replies = at_once(*(lambda s=s: httpx.post(f"{s.url}/api/p/{token}/consent", timeout=30) for s in (a, b)))
        assert [r.status_code for r in replies] == [200, 200], [r.text for r in replies]
        assert session_actions(url, body["id"])[("consent", "consent")] == 1

    # one participant through the whole protocol: the trials on server a (their page is
    # there), every other step sent to both at once, the questionnaires once with the same
    # answers (a retry: both 200) and once with different ones (one 409)
    body, token = enrolled[0]
    page = Page(a.url, token, axes=[0.0, 0.0])
    bases = [f"{s.url}/api/p/{token}" for s in (a, b)]
    different = True
    try:
        while True:
            state = httpx.get(bases[1] + "/state", timeout=10).json()
            step = state["step"]
            if state["status"] == "complete" or step is None:
                break
            if step["kind"] == "trial":
                httpx.post(f"{bases[0]}/trials/{step['id']}/start", timeout=30).raise_for_status()
                wait_for(lambda: httpx.get(bases[1] + "/state", timeout=10).json()["step"]["id"] != step["id"],
                         TRIAL_S + 20, f"the end of {step['id']}")
            elif step["kind"] == "questionnaire":
                answers = answers_of(step["instrument"])
                top = get_instrument(step["instrument"]).maximum  # valid answers, but other ones
                other = dict.fromkeys(answers, top) if different else answers
                replies = at_once(*(lambda base=base, a_=a_: httpx.post(
                    f"{base}/questionnaires/{step['id']}", json={"answers": a_}, timeout=30)
                    for base, a_ in zip(bases, (answers, other))))
                codes = sorted(r.status_code for r in replies)
                assert codes == ([200, 409] if different else [200, 200]), [r.text for r in replies]
                different = not different
            else:
                assert step["kind"] == "final", step
                replies = at_once(*(lambda base=base: httpx.post(base + "/finish", timeout=30) for base in bases))
                assert [r.status_code for r in replies] == [200, 200], [r.text for r in replies]
    finally:
        page.close()
    actions = session_actions(url, body["id"])
    assert actions[("finish", "final")] == 1
    assert all(n == 1 for (action, _), n in actions.items() if action != "start_trial"), actions
    for base in bases:
        assert httpx.get(base + "/state", timeout=10).json()["status"] == "complete"

    # a withdrawal by the participant on one server and by the experimenter on the other
    body, token = enrolled[1]
    admin = a.admin()
    replies = at_once(lambda: httpx.post(f"{b.url}/api/p/{token}/withdraw", timeout=30),
                      lambda: admin.post(f"/api/admin/participants/{body['id']}/withdraw",
                                         json={"reason": "raced"}))
    admin.close()
    assert all(r.status_code in (200, 409) for r in replies) and 200 in [r.status_code for r in replies], \
        [r.text for r in replies]
    assert session_actions(url, body["id"])[("withdraw", None)] == 1


def test_a_server_started_beside_a_trial_leaves_it_and_a_killed_servers_trial_is_offered_again(
        empty_database_url, tmp_path):
    """A trial runs on server a. A third server starting on the database leaves it running
    (its start-up interrupts only trials of servers that stopped). Then a is killed: within a
    sweep, another server interrupts that trial, and the participant, sent to server b, takes
    it again as attempt 2."""
    url = empty_database_url
    a, b = start_together(url, tmp_path, ("a", "b"), trial_s=120.0)
    c = None
    page = None
    try:
        body, token = enrol(a)
        bases = {s: f"{s.url}/api/p/{token}" for s in (a, b)}
        assert httpx.post(bases[a] + "/consent", timeout=30).status_code == 200
        page = Page(a.url, token, axes=[0.0, 0.0])
        httpx.post(bases[a] + "/trials/c1.trial1/start", timeout=30).raise_for_status()
        wait_for(lambda: httpx.get(bases[b] + "/state", timeout=10).json()["running"], 30, "the trial running")
        (first,) = stored(url, storage.list_trials, body["id"])
        assert first.status is storage.TrialStatus.running and first.server_id is not None

        c = ServerProcess(url, tmp_path / "c", protocol=str(tmp_path / "faults.yaml")).start()
        assert stored(url, storage.list_trials, body["id"])[0].status is storage.TrialStatus.running  # c left it alone
        assert httpx.get(bases[b] + "/state", timeout=10).json()["running"]

        a.kill()
        page.close()
        page = None
        killed = time.monotonic()
        state = wait_for(lambda: (lambda st: st if not st["running"] else None)(
            httpx.get(bases[b] + "/state", timeout=10).json()), 30, "the killed server's trial interrupted")
        print(f"interrupted {time.monotonic() - killed:.1f} s after the kill")
        assert state["step"]["id"] == "c1.trial1"  # offered again
        (first,) = stored(url, storage.list_trials, body["id"])
        assert first.status is storage.TrialStatus.interrupted
        events = [e for e in stored(url, storage.list_events, body["id"]) if e.kind == "trial_interrupted"]
        assert [e.payload["reason"] for e in events] == ["its server stopped"]

        page = Page(b.url, token, axes=[0.0, 0.0])  # the participant, now on server b
        httpx.post(bases[b] + "/trials/c1.trial1/start", timeout=30).raise_for_status()
        wait_for(lambda: httpx.get(bases[b] + "/state", timeout=10).json()["running"], 30, "the trial again")
        second = stored(url, storage.list_trials, body["id"])[-1]
        assert second.attempt == 2 and second.status is storage.TrialStatus.running
        assert second.server_id not in (None, first.server_id)
    finally:
        if page is not None:
            page.close()
        for s in (a, b, c):
            if s is not None:
                s.stop()
