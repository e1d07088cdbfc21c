"""Live sessions on a real local Ray cluster (``ray.cluster_utils.Cluster``: a head and two
nodes, one session slot each), behind a real server with ``TELEOP_STUDY_RAY_ADDRESS``.

Two participants' sessions land on two nodes; a node is killed mid-trial and its
participant's trial is interrupted and offered again, and their session restarts on the
node left; the other participant goes through the whole short study meanwhile.
"""

from __future__ import annotations

import httpx
import pytest
from ray.cluster_utils import Cluster

from app import storage
from app.db import Database
from tests.app.faults.conftest import Page, protocol_file, wait_for
from tests.app.server.conftest import ServerProcess
from tests.app.server.test_study_e2e import enrol
from tests.app.services.conftest import answers_of

pytestmark = pytest.mark.slow


TRIAL_S = 4.0
SLOT = {"teleop_sessions": 1}


@pytest.fixture
def cluster():
    c = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "resources": SLOT})
    for _ in range(2):
        c.add_node(num_cpus=1, resources=SLOT)
    c.wait_for_nodes()
    yield c
    c.shutdown()


def state_of(base: str) -> dict:
    return httpx.get(base + "/state", timeout=10).json()


def node_of(admin: httpx.Client, participant_id: int) -> str:
    """The Ray node of the participant's live session, as the dashboard reports it."""
    def found():
        for s in admin.get("/api/admin/live").json()["sessions"]:
            if s["participant_id"] == participant_id and s["stats"].get("worker_node"):
                return s["stats"]["worker_node"]
        return None
    return wait_for(found, 20, f"participant {participant_id}'s session node")


def run_trial(base: str, step_id: str) -> None:
    httpx.post(f"{base}/trials/{step_id}/start", timeout=60).raise_for_status()
    wait_for(lambda: state_of(base)["step"]["id"] != step_id, TRIAL_S + 30, f"the end of {step_id}")


def to_the_end(base: str) -> dict:
    """Every step left of the protocol, trials included; the final state."""
    while True:
        state = state_of(base)
        step = state["step"]
        if state["status"] == "complete" or step is None:
            return state
        if step["kind"] == "trial":
            run_trial(base, step["id"])
        elif step["kind"] == "questionnaire":
            httpx.post(f"{base}/questionnaires/{step['id']}", json={"answers": answers_of(step["instrument"])},
                       timeout=30).raise_for_status()
        else:
            httpx.post(base + "/finish", timeout=30).raise_for_status()


def test_sessions_on_two_nodes_a_whole_study_and_a_node_killed_mid_trial(cluster, tmp_path):
    url = f"sqlite:///{tmp_path / 'study.db'}"
    protocol = str(protocol_file(tmp_path, TRIAL_S, page_needs=("input",)))
    server = ServerProcess(url, tmp_path / "server", protocol=protocol,
                           env={"TELEOP_STUDY_RAY_ADDRESS": cluster.address}).start()
    pages: list[Page] = []
    try:
        admin = server.admin()
        (one, token_one), (two, token_two) = enrol(server), enrol(server)
        bases = {one["id"]: f"{server.url}/api/p/{token_one}", two["id"]: f"{server.url}/api/p/{token_two}"}
        for pid, token in ((one["id"], token_one), (two["id"], token_two)):
            assert httpx.post(bases[pid] + "/consent", timeout=30).status_code == 200
            pages.append(Page(server.url, token, axes=[0.0, 0.0]))
            httpx.post(bases[pid] + "/trials/c1.trial1/start", timeout=60).raise_for_status()
        nodes = {pid: node_of(admin, pid) for pid in bases}
        assert len(set(nodes.values())) == 2, nodes  # one session per node: each node offers one slot

        head = cluster.head_node.node_id
        victim = next(pid for pid, node in nodes.items() if node != head)  # the head keeps the cluster
        survivor = next(pid for pid in bases if pid != victim)
        assert state_of(bases[victim])["running"]
        (node,) = [n for n in cluster.list_all_nodes() if n.node_id == nodes[victim]]
        cluster.remove_node(node, allow_graceful=False)

        state = wait_for(lambda: (lambda s: s if not s["running"] else None)(state_of(bases[victim])), 30,
                         "the lost node's trial ended")
        assert state["step"]["id"] == "c1.trial1" and state["status"] == "active"  # offered again
        db = Database(url)
        with db.session() as s:
            (lost,) = storage.list_trials(s, participant_id=victim)
        db.dispose()
        assert lost.status in (storage.TrialStatus.interrupted, storage.TrialStatus.aborted), lost.status

        # the participant's page comes back; their session starts again, on the node left
        pages.append(Page(server.url, token_one if victim == one["id"] else token_two, axes=[0.0, 0.0]))
        run_trial(bases[victim], "c1.trial1")
        assert node_of(admin, victim) not in (nodes[victim], nodes[survivor])

        assert to_the_end(bases[survivor])["status"] == "complete"  # a whole short study through the cluster
        db = Database(url)
        with db.session() as s:
            trials = storage.list_trials(s, participant_id=survivor)
            samples = storage.count_samples(s, trial_id=trials[0].id)
        db.dispose()
        assert all(t.status is storage.TrialStatus.completed for t in trials) and len(trials) >= 4
        assert samples >= 0.9 * 60 * TRIAL_S  # its samples came back from the node
        admin.close()
    finally:
        for page in pages:
            page.close()
        server.stop()
