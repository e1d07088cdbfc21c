"""The deployment files: docker compose with PostgreSQL, and the app waiting for its database.

No Docker engine runs on the project's machines, so the compose file is checked
as data, and the configuration it describes (the app on PostgreSQL, migrations at
start) runs in the server tests against a real PostgreSQL server.
"""

from __future__ import annotations

import re
import threading
import time
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]


def test_compose_has_the_app_and_postgres_with_volume_healthcheck_and_no_default_secret():
    compose = yaml.safe_load((ROOT / "docker-compose.yml").read_text())
    app, db = compose["services"]["app"], compose["services"]["db"]
    assert db["image"].startswith("postgres:")
    assert "pgdata" in compose["volumes"] and any(v.startswith("pgdata:") for v in db["volumes"])
    assert "pg_isready" in " ".join(db["healthcheck"]["test"])
    assert app["depends_on"]["db"]["condition"] == "service_healthy"
    env = app["environment"]
    assert env["DATABASE_URL"].startswith("postgresql://")
    # every secret must be given: ${VAR:?message} refuses to start without it
    for value in (env["TELEOP_STUDY_ADMIN_PASSWORD"], db["environment"]["POSTGRES_PASSWORD"], env["DATABASE_URL"]):
        for var in re.findall(r"\$\{([A-Z_]*PASSWORD)([^}]*)\}", value):
            assert var[1].startswith(":?"), value
    dockerfile = (ROOT / "Dockerfile").read_text()
    assert 'torch==2.13.0' in dockerfile and "HEALTHCHECK" in dockerfile and "USER teleop" in dockerfile
    assert 'CMD ["teleop-study", "serve"]' in dockerfile


def test_compose_can_put_https_in_front_of_the_app():
    compose = yaml.safe_load((ROOT / "docker-compose.yml").read_text())
    app, proxy = compose["services"]["app"], compose["services"]["proxy"]
    assert proxy["profiles"] == ["https"] and "--to app:8000" in proxy["command"]  # only when asked for
    assert "443:443" in proxy["ports"] and any(v.startswith("caddydata:") for v in proxy["volumes"])
    assert {"TELEOP_STUDY_PUBLIC_URL", "TELEOP_STUDY_TRUSTED_PROXIES"} <= set(app["environment"])


@pytest.mark.slow
def test_the_start_waits_for_a_database_that_comes_up_late(private_postgres):
    from app.db.migrate import current_revision, head_revision
    from app.main import migrate_when_reachable
    from tests.app.conftest import admin_execute, database_url

    url = private_postgres.admin_url
    admin_execute(url, "CREATE DATABASE late_app")
    target = database_url(url, "late_app")
    private_postgres.stop()
    restarter = threading.Timer(3.0, private_postgres.start)
    restarter.start()
    t0 = time.monotonic()
    migrate_when_reachable(target, wait_s=60)
    restarter.join()
    assert time.monotonic() - t0 >= 2.5
    assert current_revision(target) == head_revision()
