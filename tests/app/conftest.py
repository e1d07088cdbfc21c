"""Fixtures of the app's tests: a migrated ``database`` on a real SQLite file and on a real
PostgreSQL server, so that every test using it runs against both backends.

PostgreSQL: ``TEST_POSTGRES_URL`` (an admin URL) when set, otherwise a throwaway
cluster started once per test session by ``scripts/postgres.sh`` and deleted at
the end; each test gets a fresh database copied from a migrated template. If the
server cannot start, the PostgreSQL tests are skipped locally and FAIL in CI
(the ``CI`` variable is set).
"""

from __future__ import annotations

import os
import subprocess
import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
POSTGRES_SCRIPT = REPO / "scripts" / "postgres.sh"

BACKENDS = ["sqlite", pytest.param("postgresql", marks=pytest.mark.slow)]


def unavailable(reason: str) -> None:
    """Skip locally; fail in CI, where a missing PostgreSQL is a broken set-up."""
    if os.environ.get("CI"):
        pytest.fail(f"{reason} (CI is set: PostgreSQL tests must run)", pytrace=False)
    pytest.skip(reason)


class PostgresCluster:
    """A throwaway PostgreSQL cluster run by ``scripts/postgres.sh``: start, stop, restart."""

    def __init__(self) -> None:
        self.directory: str | None = None
        self.admin_url: str | None = None

    def start(self) -> str:
        """Start (or restart, on the same port) the cluster; returns its admin URL."""
        command = ["bash", str(POSTGRES_SCRIPT), "start"]
        if self.directory:
            command.append(self.directory)
        done = subprocess.run(command, capture_output=True, text=True, timeout=180)
        if done.returncode != 0:
            raise RuntimeError(f"scripts/postgres.sh failed ({done.returncode}):\n{done.stderr}")
        exports = dict(line.removeprefix("export ").split("=", 1)
                       for line in done.stdout.splitlines() if line.startswith("export "))
        self.directory = exports["TEST_POSTGRES_DIR"]
        self.admin_url = exports["TEST_POSTGRES_URL"]
        return self.admin_url

    def stop(self) -> None:
        subprocess.run(["bash", str(POSTGRES_SCRIPT), "stop", str(self.directory)],
                       capture_output=True, check=True, timeout=120)

    def destroy(self) -> None:
        if self.directory:
            subprocess.run(["bash", str(POSTGRES_SCRIPT), "destroy", self.directory],
                           capture_output=True, timeout=120)


def database_url(admin_url: str, name: str) -> str:
    """The URL of database ``name`` on the server of ``admin_url``."""
    from sqlalchemy.engine import make_url

    return make_url(admin_url).set(database=name).render_as_string(hide_password=False)


def admin_execute(admin_url: str, *statements: str) -> None:
    """Run statements outside a transaction (CREATE/DROP DATABASE) as the admin."""
    import psycopg

    with psycopg.connect(admin_url, autocommit=True, connect_timeout=10) as connection:
        for statement in statements:
            connection.execute(statement)


def start_cluster_or_give_up() -> PostgresCluster:
    cluster = PostgresCluster()
    try:
        cluster.start()
    except (RuntimeError, OSError, subprocess.TimeoutExpired, KeyError) as exc:
        cluster.destroy()
        unavailable(f"cannot start PostgreSQL with scripts/postgres.sh: {exc}")
    return cluster


@pytest.fixture(scope="session")
def postgres_admin_url() -> Iterator[str]:
    """The admin URL of the session's PostgreSQL server."""
    given = os.environ.get("TEST_POSTGRES_URL")
    if given:
        yield given
        return
    cluster = start_cluster_or_give_up()
    try:
        assert cluster.admin_url is not None
        yield cluster.admin_url
    finally:
        cluster.destroy()


@pytest.fixture(scope="session")
def postgres_template(postgres_admin_url: str) -> Iterator[str]:
    """A database with every migration applied, copied for each test."""
    from app.db.migrate import upgrade

    name = f"teleop_template_{uuid.uuid4().hex[:8]}"
    admin_execute(postgres_admin_url, f"CREATE DATABASE {name}")
    try:
        upgrade(database_url(postgres_admin_url, name))
        yield name
    finally:
        admin_execute(postgres_admin_url, f"DROP DATABASE IF EXISTS {name} WITH (FORCE)")


def _fresh_postgres_database(request: pytest.FixtureRequest, template: str | None) -> str:
    admin_url = request.getfixturevalue("postgres_admin_url")
    name = f"teleop_test_{uuid.uuid4().hex[:12]}"
    source = f" TEMPLATE {template}" if template else ""
    admin_execute(admin_url, f"CREATE DATABASE {name}{source}")
    request.addfinalizer(lambda: admin_execute(admin_url, f"DROP DATABASE IF EXISTS {name} "
                                                          "WITH (FORCE)"))
    return database_url(admin_url, name)


@pytest.fixture(params=BACKENDS)
def backend(request: pytest.FixtureRequest) -> str:
    """``sqlite`` or ``postgresql``: tests using a database run once on each."""
    return request.param


@pytest.fixture
def empty_database_url(backend: str, request: pytest.FixtureRequest, tmp_path: Path) -> str:
    """The URL of an empty database (no tables) on the backend under test."""
    if backend == "sqlite":
        return f"sqlite:///{tmp_path / 'study.db'}"
    return _fresh_postgres_database(request, template=None)


@pytest.fixture
def database(backend: str, request: pytest.FixtureRequest, tmp_path: Path):
    """A migrated, empty :class:`app.db.Database` on the backend under test."""
    from app.db import Database
    from app.db.migrate import upgrade

    if backend == "sqlite":
        url = f"sqlite:///{tmp_path / 'study.db'}"
        upgrade(url)
    else:
        url = _fresh_postgres_database(request, template=request.getfixturevalue(
            "postgres_template"))
    db = Database(url)
    yield db
    db.dispose()


@pytest.fixture
def session(database):
    """A session on :func:`database`."""
    with database.session() as session:
        yield session


@pytest.fixture
def private_postgres() -> Iterator[PostgresCluster]:
    """A PostgreSQL cluster of this test alone, which it may stop and restart."""
    cluster = start_cluster_or_give_up()
    try:
        yield cluster
    finally:
        cluster.destroy()
