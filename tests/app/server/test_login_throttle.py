"""Login throttling on a real server (issue 15, point 6): failures slow an address down with
growing waits, a flood of wrong passwords for ``admin`` only slows the real experimenter
at another address (by a bounded hold) and never locks them out, and ``X-Forwarded-For``
is believed only from a proxy named in the settings.

Clients come from different loopback addresses (127.0.0.2, 127.0.0.3, ...: all of
127.0.0.0/8 reaches a server on 127.0.0.1), so each is an address of its own."""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor

import httpx
import pytest

from tests.app.server.conftest import ADMIN_PASSWORD, ServerProcess

WRONG = "not-the-password-0"


def client_at(server: ServerProcess, address: str) -> httpx.Client:
    """A client whose connections come from ``address``."""
    return httpx.Client(base_url=server.url, timeout=30,
                        transport=httpx.HTTPTransport(local_address=address))


def login(client: httpx.Client, password: str, username: str = "admin", **headers: str) -> httpx.Response:
    return client.post("/api/admin/login", json={"username": username, "password": password}, headers=headers)


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("throttle")
    s = ServerProcess(f"sqlite:///{tmp / 'study.db'}", tmp).start()
    yield s
    s.stop()


def test_a_flood_from_one_address_neither_rotates_past_the_limit_nor_locks_out_the_experimenter(server):
    attacker, experimenter = client_at(server, "127.0.0.1"), client_at(server, "127.0.0.2")
    # a rotating X-Forwarded-For from a client that is no trusted proxy changes nothing
    answers = [login(attacker, WRONG, **{"X-Forwarded-For": f"198.51.100.{i}"}) for i in range(12)]
    assert [r.status_code for r in answers[:5]] == [401] * 5
    assert {r.status_code for r in answers[5:]} == {429}, [r.status_code for r in answers]
    assert "from this address" in answers[5].json()["detail"] and answers[5].headers["Retry-After"] == "1"
    # the right password from the attacker's address waits too ...
    assert login(attacker, ADMIN_PASSWORD).status_code == 429
    # ... but the experimenter elsewhere logs in at once (at most a short hold on the name)
    started = time.monotonic()
    r = login(experimenter, ADMIN_PASSWORD)
    assert r.status_code == 200, r.text
    assert time.monotonic() - started < 5
    assert experimenter.get("/api/admin/me").json()["username"] == "admin"
    attacker.close(), experimenter.close()


def test_an_address_waits_longer_after_each_failure(server):
    client = client_at(server, "127.0.0.3")
    for _ in range(5):
        assert login(client, WRONG, username="anna").status_code == 401
    waits = []
    for _ in range(3):
        r = login(client, WRONG, username="anna")
        assert r.status_code == 429 and "try again in" in r.json()["detail"]
        waits.append(int(r.headers["Retry-After"]))
        time.sleep(waits[-1] + 0.1)
        assert login(client, WRONG, username="anna").status_code == 401  # checked once the wait is over
    assert waits == [1, 2, 4]
    client.close()


def test_wrong_passwords_for_admin_from_many_addresses_only_slow_the_name(server):
    """Ten failures from two addresses: the old rule (five per name) locked `admin` out
    everywhere for 15 minutes; now each attempt on the name is held, at most 3 s."""
    attackers = [client_at(server, f"127.0.0.{i}") for i in (4, 5)]

    def flood(client: httpx.Client) -> list[int]:
        return [login(client, WRONG).status_code for _ in range(5)]

    with ThreadPoolExecutor(2) as pool:
        codes = [c for result in pool.map(flood, attackers) for c in result]
    assert codes == [401] * 10
    experimenter = client_at(server, "127.0.0.6")
    started = time.monotonic()
    r = login(experimenter, ADMIN_PASSWORD)
    held = time.monotonic() - started
    assert r.status_code == 200, r.text
    assert 2.5 < held < 8, held  # slowed by the hold on the name (3 s), never refused
    for client in (*attackers, experimenter):
        client.close()


def test_a_trusted_proxy_names_the_client(tmp_path):
    """Behind a proxy named in TELEOP_STUDY_TRUSTED_PROXIES each client is counted by the
    address the proxy forwards, so one client's failures do not stop another's login."""
    server = ServerProcess(f"sqlite:///{tmp_path / 'study.db'}", tmp_path,
                           env={"TELEOP_STUDY_TRUSTED_PROXIES": "127.0.0.1"}).start()
    try:
        proxy = client_at(server, "127.0.0.1")
        for _ in range(5):
            assert login(proxy, WRONG, **{"X-Forwarded-For": "203.0.113.7"}).status_code == 401
        assert login(proxy, WRONG, **{"X-Forwarded-For": "203.0.113.7"}).status_code == 429
        r = login(proxy, ADMIN_PASSWORD, **{"X-Forwarded-For": "198.51.100.20"})
        assert r.status_code == 200, r.text
        # another client on loopback is no proxy: its X-Forwarded-For is not believed
        other = client_at(server, "127.0.0.2")
        for _ in range(5):
            assert login(other, WRONG, **{"X-Forwarded-For": "198.51.100.21"}).status_code == 401
        assert login(other, WRONG, **{"X-Forwarded-For": "198.51.100.22"}).status_code == 429
        proxy.close(), other.close()
    finally:
        server.stop()
