"""Two ``teleop-study serve`` processes on one database, as a lab behind a load balancer runs
them: each participant step is sent to both at the same instant, and still happens once.

The steps are serialised by the participant's row in the database (``lock_participant``),
not by a lock in one process's memory; with the lock in memory only, both processes read
the state before either wrote, both recorded the step, and the doubled session event left
the participant's state unreadable.
"""

from __future__ import annotations

import threading
from collections import Counter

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


@pytest.fixture
def two_servers(empty_database_url, tmp_path):
    """Two servers started at the same moment on one empty database (their migrations and
    start-up race too)."""
    protocol = str(protocol_file(tmp_path, TRIAL_S, page_needs=("input",)))
    servers = [ServerProcess(empty_database_url, tmp_path / name, protocol=protocol) for name in ("a", "b")]
    starting = [threading.Thread(target=s.start) for s in servers]
    for t in starting:
        t.start()
    for t in starting:
        t.join()
    for s in servers:
        assert s.proc is not None and s.proc.poll() is None, s.log_tail()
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


def session_actions(url: str, participant_id: int) -> Counter:
    db = Database(url)
    try:
        with db.session() as s:
            return Counter((e.payload["action"], e.payload.get("step"))
                           for e in storage.list_events(s, participant_id=participant_id, kind="session"))
    finally:
        db.dispose()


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
