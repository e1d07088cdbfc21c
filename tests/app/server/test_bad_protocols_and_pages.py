"""Hostile protocol uploads and the headers of what the server serves (issue 15 point 7),
through the real app on a real SQLite file: each bad protocol is a 422 that says what and
where, never a 500 nor a hint of what exists on the server; the analysis report carries
its CSP and ``nosniff``; ``/docs`` loads nothing from elsewhere."""

from __future__ import annotations

import re
import time
from importlib import resources

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import update

from app.config import load_settings
from app.db import Database
from app.db.migrate import upgrade
from app.db.models import Study
from app.main import create_app
from tests.app.server.conftest import ADMIN_PASSWORD
from tests.app.server.test_access import app_client, login  # noqa: F401 (fixture)
from tests.app.test_export_roundtrip import scripted_study

SHORT = resources.files("study_protocol").joinpath("protocols", "short.yaml").read_text()


def upload(client: TestClient, text: str, name: str = "hostile"):
    return client.post("/api/admin/studies", json={"name": name, "protocol_yaml": text})


def test_a_seed_past_64_bits_is_refused_at_upload_and_enrolment_still_works(app_client):  # noqa: F811
    _, client = app_client
    login(client)
    r = upload(client, SHORT.replace("seed: 0", f"seed: {2 ** 63}"))
    assert r.status_code == 422
    assert re.search(r"line \d+, seed: a seed is at most 9223372036854775807", r.json()["detail"])
    r = upload(client, SHORT.replace("seed: 0", f"seed: {2 ** 63 - 1}").replace("latin_square", "random"))
    assert r.status_code == 201, r.text
    assert client.post(f"/api/admin/studies/{r.json()['id']}/participants", json={}).status_code == 201


def test_deep_nesting_is_a_quick_422(app_client):  # noqa: F811
    _, client = app_client
    login(client)
    started = time.perf_counter()
    r = upload(client, SHORT + "description: " + "[" * 1000 + "]" * 1000 + "\n")
    assert r.status_code == 422 and "nested more than 12 levels deep" in r.json()["detail"]
    assert time.perf_counter() - started < 2.0  # about 0.2 s idle; room for a loaded CI machine


def test_a_protocol_with_too_many_steps_is_refused_at_upload(app_client):  # noqa: F811
    _, client = app_client
    login(client)
    # 10,000 trials in a few kilobytes: aliases of one trial
    trials = "trials:\n  - &t {kind: test, duration_s: 1}\n" + "  - *t\n" * 9_999
    text = SHORT[:SHORT.index("trials:")] + trials + "questionnaires: [nasa_tlx, likert]\n"
    r = upload(client, text)
    assert r.status_code == 422
    assert re.search(r"line \d+, trials: a session of this protocol has 40,010 steps .* at most 300",
                     r.json()["detail"])
    assert len(client.get("/api/admin/studies").json()) == 1  # nothing was made


def test_the_step_cap_is_a_setting(tmp_path):
    settings = load_settings(database_url=f"sqlite:///{tmp_path / 'study.db'}", admin_password=ADMIN_PASSWORD,
                             protocol="short", max_protocol_steps=10)
    with pytest.raises(Exception, match="has 18 steps .* at most 10"):  # the short protocol has 18
        with TestClient(create_app(settings)):
            pass


@pytest.mark.parametrize("reference", ["../../../../etc", "../../../../no-such-folder", "maps/../../..",
                                       "maps/../../../../tmp"])
def test_a_map_outside_the_map_root_is_refused_without_saying_what_exists(app_client, reference):  # noqa: F811
    _, client = app_client
    login(client)
    r = upload(client, SHORT.replace("map: maps/noah", f"map: {reference}"))
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    assert detail == (f"condition 'noah': map {reference!r} is outside the server's map folder; give a map "
                      "folder inside it, such as maps/noah")


def test_a_missing_map_inside_the_root_names_it_as_the_protocol_does(app_client):  # noqa: F811
    _, client = app_client
    login(client)
    r = upload(client, SHORT.replace("map: maps/noah", "map: maps/no_such_map"))
    assert r.status_code == 503
    assert "maps/no_such_map" in r.json()["detail"] and "/maps/" not in r.json()["detail"].replace(
        "maps/no_such_map", "")  # no absolute path of the server


@pytest.fixture
def study_with_data(tmp_path):
    """A server on a study of the default protocol with six participants' data."""
    url = f"sqlite:///{tmp_path / 'study.db'}"
    upgrade(url)
    db = Database(url)
    scripted_study(db)
    with db.session() as s:  # the study as the server would have stored it: the protocol's text
        s.execute(update(Study).values(protocol_yaml=resources.files("study_protocol").joinpath(
            "protocols", "default.yaml").read_text()))
        s.commit()
    db.dispose()
    settings = load_settings(database_url=url, admin_password=ADMIN_PASSWORD, protocol="default")
    with TestClient(create_app(settings)) as client:
        login(client)
        yield client


def test_the_analysis_report_carries_its_csp_and_nosniff(study_with_data):
    client = study_with_data
    study = client.get("/api/admin/studies").json()[0]
    r = client.get(f"/api/admin/data/studies/{study['id']}/report")
    assert r.status_code == 200, r.text
    assert r.headers["x-content-type-options"] == "nosniff"
    csp = r.headers["content-security-policy"]
    assert "default-src 'none'" in csp and "script-src" not in csp and "img-src data:" in csp
    # the one inline style the report has is the one the policy allows, by its hash
    import base64
    import hashlib

    style = re.search(r"<style>(.*?)</style>", r.text, re.S).group(1)
    digest = base64.b64encode(hashlib.sha256(style.encode()).digest()).decode()
    assert f"style-src 'sha256-{digest}'" in csp
    assert "<script" not in r.text


def test_api_docs_load_nothing_from_elsewhere(app_client):  # noqa: F811
    _, client = app_client
    for page in ("/docs", "/redoc"):
        html = client.get(page).text
        sources = re.findall(r"""(?:src|href)\s*[=:]\s*["']([^"']+)["']""", html)
        assert sources, html
        for source in sources:
            assert source.startswith("/"), (page, source)  # this server only: the lab may be offline
            assert client.get(source).status_code == 200, source


def test_api_docs_can_be_turned_off(tmp_path):
    settings = load_settings(database_url=f"sqlite:///{tmp_path / 'study.db'}", admin_password=ADMIN_PASSWORD,
                             protocol="short", api_docs=False)
    with TestClient(create_app(settings)) as client:
        assert client.get("/docs").status_code == 404 and client.get("/redoc").status_code == 404
        assert client.get("/openapi.json").status_code == 200
