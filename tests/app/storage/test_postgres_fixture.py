"""The test set-up itself: PostgreSQL tests fail in CI when the server cannot start."""

from __future__ import annotations

import pytest

from tests.app.conftest import PostgresCluster, admin_execute, unavailable


def test_a_missing_server_fails_in_ci(monkeypatch):
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="CI is set"):
        unavailable("cannot start PostgreSQL")


def test_a_missing_server_skips_elsewhere(monkeypatch):
    monkeypatch.delenv("CI", raising=False)
    with pytest.raises(pytest.skip.Exception):
        unavailable("cannot start PostgreSQL")


@pytest.mark.slow
def test_the_script_restarts_a_cluster_on_its_port_with_its_data(private_postgres):
    first = private_postgres.admin_url
    admin_execute(first, "CREATE DATABASE kept")
    private_postgres.stop()
    assert private_postgres.start() == first
    admin_execute(first, "DROP DATABASE kept")  # fails if the data were not kept


def test_a_cluster_object_starts_nothing_by_itself():
    cluster = PostgresCluster()
    assert cluster.directory is None and cluster.admin_url is None
    cluster.destroy()  # harmless without a cluster
