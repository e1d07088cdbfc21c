"""Schemathesis against the server's own OpenAPI schema: generated requests to every
documented operation, logged in as the experimenter and as nobody, never get a 5xx,
and the server (and a participant's live loop) keeps running."""

from __future__ import annotations

import os
from pathlib import Path

import httpx
import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from tests.app.server.conftest import ADMIN_PASSWORD, ServerProcess

# a few examples per operation keep the suite's time; TELEOP_STUDY_FUZZ_EXAMPLES=200 for a long run
EXAMPLES = int(os.environ.get("TELEOP_STUDY_FUZZ_EXAMPLES", "12"))
LOGOUT = "/api/admin/logout"  # would end the fuzzer's own login


@pytest.fixture(scope="module")
def fuzzed_server(tmp_path_factory):
    """A server on its own SQLite file, with the experimenter's login token and one participant."""
    workdir: Path = tmp_path_factory.mktemp("fuzz")
    server = ServerProcess(f"sqlite:///{workdir / 'fuzz.db'}", workdir).start()
    login = httpx.post(server.url + "/api/admin/login", json={"username": "admin", "password": ADMIN_PASSWORD})
    server.token = login.headers["X-Session-Token"]
    auth = {"Authorization": f"Bearer {server.token}"}
    study = httpx.get(server.url + "/api/admin/studies", headers=auth).json()[0]
    httpx.post(f"{server.url}/api/admin/studies/{study['id']}/participants", json={}, headers=auth).raise_for_status()
    yield server
    server.stop()


def app_schema() -> dict:
    """The OpenAPI schema the server publishes at /openapi.json (built without starting it:
    the tests are generated when this module is collected)."""
    from app.config import load_settings
    from app.main import create_app

    return create_app(load_settings(database_url="sqlite://", admin_password=ADMIN_PASSWORD)).openapi()


schema = schemathesis.openapi.from_dict(app_schema()).exclude(path=LOGOUT)

# integers past a double's range (1 followed by 400 zeros): JSON holds them, float() overflows
PAST_FLOAT = st.integers(min_value=2 ** 1024, max_value=10 ** 400) | st.integers(min_value=-10 ** 400,
                                                                                  max_value=-2 ** 1024)


@st.composite
def _with_huge_integers(draw, value):
    """``value`` with some of its scalars (numbers, strings, ...) replaced by huge integers."""
    if isinstance(value, dict):
        return {k: draw(_with_huge_integers(v)) for k, v in value.items()}
    if isinstance(value, list):
        return [draw(_with_huge_integers(v)) for v in value]
    return draw(PAST_FLOAT) if draw(st.booleans()) else value


@schema.hook
def flatmap_body(context, body):
    """Half of the generated bodies carry integers past float range where scalars were."""
    return st.just(body) | _with_huge_integers(body)


FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck))


def call(case, server, headers: dict[str, str]):
    response = case.call(base_url=server.url, headers=headers, timeout=30)
    assert response.status_code < 500, (
        f"{case.method} {case.formatted_path} -> {response.status_code}: {response.text[:300]}\n"
        f"{case.as_curl_command()}")
    return response


@schema.parametrize()
@FUZZ
def test_the_experimenter_s_requests_never_get_a_server_error(case, fuzzed_server):
    call(case, fuzzed_server, {"Authorization": f"Bearer {fuzzed_server.token}"})


@schema.parametrize()
@FUZZ
def test_anonymous_requests_never_get_a_server_error_nor_an_admin_route(case, fuzzed_server):
    response = call(case, fuzzed_server, {})
    if case.path.startswith("/api/admin/") and case.path != "/api/admin/login":
        assert response.status_code in (400, 401, 403, 405, 422, 429), (case.path, response.status_code)


def test_the_published_schema_is_the_one_fuzzed(fuzzed_server):
    assert httpx.get(fuzzed_server.url + "/openapi.json").json() == app_schema()


def test_the_server_is_healthy_after_the_fuzzing(fuzzed_server):
    assert httpx.get(fuzzed_server.url + "/api/health", timeout=10).status_code == 200
    assert fuzzed_server.proc.poll() is None
