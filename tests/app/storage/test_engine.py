"""Database URLs and the connection settings of each backend."""

from __future__ import annotations

import pytest
import sqlalchemy as sa

from app.db import Database, normalise_url
from app.storage import DatabaseURLError


@pytest.mark.parametrize(("given", "driver"), [
    ("postgresql://u:p@localhost/db", "postgresql+psycopg"),
    ("postgres://u:p@localhost/db", "postgresql+psycopg"),
    ("postgresql+psycopg://u:p@localhost/db", "postgresql+psycopg"),
    ("sqlite:///teleop-study.db", "sqlite"),
    ("sqlite+pysqlite:///x.db", "sqlite"),
])
def test_urls_are_normalised(given, driver):
    assert normalise_url(given).drivername == driver


@pytest.mark.parametrize(("given", "message"), [
    ("mysql://u:secret-pw@h/db", "uses 'mysql'"),
    ("postgresql+psycopg2://u:secret-pw@h/db", "driver psycopg"),
    ("not a url", "malformed"),
])
def test_unsupported_urls_are_refused_without_their_password(given, message):
    with pytest.raises(DatabaseURLError, match=message) as caught:
        normalise_url(given)
    assert "secret-pw" not in str(caught.value)


def test_sqlite_runs_in_wal_mode_with_foreign_keys_and_a_busy_timeout(tmp_path):
    with Database(f"sqlite:///{tmp_path / 'x.db'}", busy_timeout_s=2.5) as db, \
            db.engine.connect() as connection:
        assert connection.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"
        assert connection.exec_driver_sql("PRAGMA foreign_keys").scalar() == 1
        assert connection.exec_driver_sql("PRAGMA busy_timeout").scalar() == 2500


def test_sqlite_file_folder_is_created(tmp_path):
    with Database(f"sqlite:///{tmp_path / 'new' / 'study.db'}") as db, db.engine.connect():
        pass
    assert (tmp_path / "new" / "study.db").is_file()


def test_foreign_keys_are_enforced(session):
    from app.db.models import Participant

    session.add(Participant(study_id=12345, code="P001", token_hash="0" * 64, enrolment_index=0))
    with pytest.raises(sa.exc.IntegrityError):
        session.commit()


@pytest.mark.slow
def test_postgres_goes_through_psycopg(postgres_admin_url):
    assert postgres_admin_url.startswith("postgresql://")
    with Database(postgres_admin_url) as db, db.engine.connect() as connection:
        assert db.engine.dialect.driver == "psycopg" and db.backend == "postgresql"
        assert connection.execute(sa.text("SELECT 1")).scalar() == 1


@pytest.mark.slow
def test_postgres_cancels_a_statement_past_the_statement_timeout(postgres_admin_url):
    with Database(postgres_admin_url, statement_timeout_s=0.3) as db, db.engine.connect() as connection:
        with pytest.raises(sa.exc.OperationalError, match="statement timeout"):
            connection.execute(sa.text("SELECT pg_sleep(3)"))
    with Database(postgres_admin_url) as db, db.engine.connect() as connection:  # no timeout by default
        assert connection.execute(sa.text("SELECT 1 FROM pg_sleep(0.5)")).scalar() == 1


def test_two_databases_are_independent(tmp_path):
    from app.db.migrate import upgrade

    urls = [f"sqlite:///{tmp_path / name}" for name in ("a.db", "b.db")]
    for url in urls:
        upgrade(url)
    with Database(urls[0]) as a, Database(urls[1]) as b:
        with a.session() as session:
            from app import storage
            storage.create_study(session, name="only in a", protocol_name="p", protocol_yaml="x: 1")
        with b.session() as session:
            assert storage.list_studies(session) == []
        assert "study.db" not in repr(a) and "a.db" in repr(a)


def test_reachable_answers_from_a_fresh_check_or_one_young_enough(private_postgres):
    """PostgreSQL stopped and started: a check says so at once; an answer at most
    max_age_s old is reused (the health route shares one check a second)."""
    from tests.app.conftest import admin_execute, database_url

    admin_execute(private_postgres.admin_url, "CREATE DATABASE reach")
    db = Database(database_url(private_postgres.admin_url, "reach"))
    try:
        assert db.reachable()
        private_postgres.stop()
        assert db.reachable(max_age_s=60.0)  # the answer of a moment ago
        assert not db.reachable()  # a fresh check
        assert not db.reachable(max_age_s=60.0)
        private_postgres.start()
        assert db.reachable()
    finally:
        db.dispose()
