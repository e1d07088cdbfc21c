"""Reading a teleop-study database without :mod:`app` (docs/design.md section 2: arrows point one way).

The tables are named here in SQLAlchemy Core, with only the columns the
analysis reads, and nothing here ever writes. The samples table is reflected,
so a new sample column is exported without an edit here.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from sqlalchemy import (
    JSON,
    URL,
    Connection,
    DateTime,
    Engine,
    Float,
    Integer,
    MetaData,
    String,
    Table,
    column,
    create_engine,
    inspect,
    select,
    table,
)
from sqlalchemy.engine import make_url
from sqlalchemy.exc import ArgumentError, NoSuchModuleError, SQLAlchemyError

from analysis.errors import DatabaseReadError

STUDIES = table("studies", column("id", Integer), column("name", String))
PARTICIPANTS = table(
    "participants", column("id", Integer), column("study_id", Integer), column("code", String),
    column("enrolment_index", Integer), column("status", String),
    column("withdrawn_at", DateTime(timezone=True)))
ASSIGNMENTS = table(
    "assignments", column("participant_id", Integer), column("condition_order", JSON),
    column("method", String), column("latin_square_row", Integer), column("seed", Integer))
CONDITION_RUNS = table(
    "condition_runs", column("id", Integer), column("participant_id", Integer),
    column("condition_id", String), column("position", Integer))
TRIALS = table(
    "trials", column("id", Integer), column("condition_run_id", Integer),
    column("step_id", String), column("trial_index", Integer), column("kind", String),
    column("attempt", Integer), column("started_at", DateTime(timezone=True)),
    column("ended_at", DateTime(timezone=True)), column("duration_s", Float), column("paused_s", Float),
    column("waited_s", Float),
    column("status", String), column("resets", Integer),
    column("gripper_toggles", Integer), column("grab_s", Float), column("pour_s", Float),
    column("dispose_s", Float), column("outcome", String), column("override_outcome", String),
    column("override_note", String))
EVENTS = table(
    "events", column("id", Integer), column("participant_id", Integer),
    column("trial_id", Integer), column("time", DateTime(timezone=True)), column("kind", String),
    column("payload", JSON))
#: experimenter accounts: read only to take their names out of free text
ADMIN_USERS = table("admin_users", column("username", String))
QUESTIONNAIRES = table(
    "questionnaire_responses", column("id", Integer), column("participant_id", Integer),
    column("condition_id", String), column("instrument", String), column("answers", JSON))

_NEEDED = ("studies", "participants", "assignments", "condition_runs", "trials", "events",
           "questionnaire_responses", "samples")


def redact(url: str | URL) -> str:
    """The URL without its password, for messages."""
    try:
        return make_url(url).render_as_string(hide_password=True)
    except ArgumentError:
        return "<unparseable URL>"


def _normalised(url: str) -> URL:
    try:
        parsed = make_url(url)
    except ArgumentError as exc:
        raise DatabaseReadError(f"database URL {redact(url)!r} is malformed; expected "
                                "sqlite:///FILE or postgresql://USER:PASSWORD@HOST/DATABASE") \
            from exc
    if parsed.drivername in ("postgres", "postgresql", "postgresql+psycopg"):
        return parsed.set(drivername="postgresql+psycopg")
    if parsed.drivername in ("sqlite", "sqlite+pysqlite"):
        database = parsed.database
        if not database or database == ":memory:":
            raise DatabaseReadError("an in-memory SQLite database holds no study; give the file: "
                                    "sqlite:///PATH/TO/teleop-study.db")
        if not Path(database).expanduser().is_file():
            raise DatabaseReadError(f"there is no SQLite database file {database!r}")
        return parsed.set(drivername="sqlite")
    raise DatabaseReadError(f"database URL {redact(url)!r} uses {parsed.drivername!r}; "
                            "expected sqlite:///FILE or postgresql://...")


@dataclass
class StudyDatabase:
    """An open engine on a teleop-study database and the study to read from it."""

    engine: Engine
    study_id: int
    study_name: str
    url: str

    @contextmanager
    def connect(self) -> Iterator[Connection]:
        """A connection; a database error becomes :class:`DatabaseReadError`."""
        try:
            with self.engine.connect() as connection:
                yield connection
        except SQLAlchemyError as exc:
            raise DatabaseReadError(f"reading {redact(self.url)} failed: {_first_line(exc)}") \
                from exc

    def samples_table(self) -> Table:
        """The samples table as the database has it (reflected)."""
        try:
            return Table("samples", MetaData(), autoload_with=self.engine)
        except SQLAlchemyError as exc:
            raise DatabaseReadError(f"cannot read the samples table of {redact(self.url)}: "
                                    f"{_first_line(exc)}") from exc

    def close(self) -> None:
        """Release the engine's connections."""
        self.engine.dispose()

    def __enter__(self) -> StudyDatabase:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()


def _first_line(exc: BaseException) -> str:
    text = str(getattr(exc, "orig", None) or exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def open_study(url: str, study: str | None = None) -> StudyDatabase:
    """Open the database at ``url`` and choose the study named ``study``.

    With no name, the database must hold exactly one study. Raises
    :class:`DatabaseReadError` for a bad URL, an unreachable server, a database
    without teleop-study's tables, or a study name it does not hold (the
    message lists the names it does).
    """
    parsed = _normalised(url)
    try:
        engine = create_engine(parsed, pool_pre_ping=True)
    except (ArgumentError, NoSuchModuleError, ImportError) as exc:
        raise DatabaseReadError(f"cannot open {redact(url)}: {_first_line(exc)}") from exc
    try:
        with engine.connect() as connection:
            present = set(inspect(connection).get_table_names())
            missing = [t for t in _NEEDED if t not in present]
            if missing:
                raise DatabaseReadError(
                    f"{redact(url)} is not a teleop-study database (no table {', '.join(missing)}); "
                    "a study database is made by `teleop-study serve`")
            studies = connection.execute(select(STUDIES.c.id, STUDIES.c.name)
                                         .order_by(STUDIES.c.id)).all()
    except SQLAlchemyError as exc:
        engine.dispose()
        raise DatabaseReadError(f"cannot read {redact(url)}: {_first_line(exc)}") from exc
    except DatabaseReadError:
        engine.dispose()
        raise
    names = [name for _, name in studies]
    if not studies:
        engine.dispose()
        raise DatabaseReadError(f"{redact(url)} holds no study yet")
    if study is None:
        if len(studies) > 1:
            engine.dispose()
            raise DatabaseReadError(f"{redact(url)} holds {len(studies)} studies "
                                    f"({', '.join(names)}); choose one with --study NAME")
        study_id, name = studies[0]
    else:
        chosen = [(i, n) for i, n in studies if n == study]
        if not chosen:
            engine.dispose()
            raise DatabaseReadError(f"{redact(url)} has no study {study!r}; studies: "
                                    f"{', '.join(names)}")
        study_id, name = chosen[0]
    return StudyDatabase(engine=engine, study_id=int(study_id), study_name=str(name), url=url)
