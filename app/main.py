"""Builds the FastAPI app (and nothing else): ``create_app(settings)``.

At start it migrates the database, marks trials a stopped server left running as
interrupted, makes sure there is an admin account and a study, checks that every
map of the study loads, and starts the live hub; at shutdown it stops every live
session and writes what is buffered.
"""

from __future__ import annotations

import sys
from contextlib import asynccontextmanager
from functools import partial

from fastapi import FastAPI
from fastapi_offline import FastAPIOffline
from sqlalchemy.exc import OperationalError
from tenacity import RetryCallState, Retrying, retry_if_exception, stop_after_delay, wait_fixed

from app import __version__
from app.api.cross_origin import CrossOriginGuard
from app.api.errors import install_error_handlers
from app.api.main import api_router
from app.api.routes.viser_relay import viser_relay_router
from app.api.socket_cap import LinkSockets
from app.config import Settings, load_settings
from app.context import ServerContext
from app.db import Database
from app.db.migrate import upgrade
from app.db.server_presence import ServerPresence
from app.db.start_lock import start_lock
from app.live.heap import freeze_long_lived
from app.services.abandoned import AbandonPolicy
from app.services.conditions import StudyConditions
from app.services.demos import DemoStore
from app.services.flow import Flow
from app.services.left_behind import LeftBehindSweep
from app.services.live import LiveHub
from app.startup import ensure_admin_account, ensure_default_study, recover
from app.storage.errors import MigrationError

HEALTH_DB_MAX_AGE_S = 1.0  # the health route's database check is shared by callers within this [s]


def migrate_when_reachable(url: str, wait_s: float) -> None:
    """Apply the migrations, waiting up to ``wait_s`` for the database to answer (a
    container may start before its database does). Only a database that cannot be
    reached is waited for; a migration that fails is an error at once."""
    def unreachable(exc: BaseException) -> bool:
        return isinstance(exc, MigrationError) and isinstance(exc.__cause__, OperationalError)

    def waiting(state: RetryCallState) -> None:
        failed = state.outcome.exception() if state.outcome is not None else None  # set before every sleep
        print(f"teleop-study: waiting for the database ({failed})", file=sys.stderr, flush=True)

    Retrying(retry=retry_if_exception(unreachable), stop=stop_after_delay(wait_s), wait=wait_fixed(1.0),
             before_sleep=waiting, reraise=True)(upgrade, url)


def build_context(settings: Settings) -> ServerContext:
    """Everything the server holds, ready to serve."""
    migrate_when_reachable(settings.database_url, settings.database_wait_s)
    db = Database(settings.database_url, statement_timeout_s=settings.database_statement_timeout_s)
    presence = ServerPresence(db.engine)
    flow = Flow(server_id=presence.id)
    with start_lock(db.engine):  # another server starting on this database waits, and then finds it done
        presence.hold()
        recover(db, flow, presence.alive)  # other servers' running trials go on
        ensure_admin_account(db, settings)
        study_id = ensure_default_study(db, settings)
    conditions = StudyConditions(settings.map_root)
    with db.session() as s:
        conditions.check(flow.protocols.get(s, study_id))
    return ServerContext(settings=settings, db=db, flow=flow, conditions=conditions,
                         live=LiveHub(db, flow, conditions, workers=settings.live_workers,
                                      warm_workers=settings.live_warm_workers,
                                      abandon=AbandonPolicy(settings.live_idle_close_s, settings.live_away_close_s),
                                      view_origin=settings.view_origin, ray_address=settings.ray_address,
                                      robot=settings.robot_target),
                         study_id=study_id,
                         demo_store=DemoStore(settings.data_dir / "demos"),
                         presence=presence, sweep=LeftBehindSweep(db, flow, presence).start())


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or load_settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        ctx = build_context(settings)
        app.state.ctx = ctx
        freeze_long_lived()  # start-up objects live as long as the server: out of the collector's way
        try:
            yield
        finally:
            ctx.replays.close_all()
            ctx.sweep.close()
            ctx.live.close()
            ctx.presence.release()  # after the live sessions: their trials have ended
            ctx.db.dispose()

    # /docs and /redoc load Swagger UI and ReDoc from the installed fastapi-offline package,
    # not from a CDN: the lab's machine may have no internet. max_body_size: Starlette's body
    # limit answers 413 as soon as the Content-Length, or the bytes streamed so far, pass it
    make = FastAPIOffline if settings.api_docs else partial(FastAPI, docs_url=None, redoc_url=None)
    app = make(title="teleop-study", version=__version__, lifespan=lifespan, max_body_size=settings.max_body_bytes,
               description="Run user studies of data-driven teleoperation: the protocol, live "
                           "sessions in simulation, and everything they record.")
    install_error_handlers(app)
    app.add_middleware(CrossOriginGuard, allowed_origins=settings.allowed_origins)  # CSRF
    app.state.link_sockets = LinkSockets(settings.max_sockets_per_link)
    app.include_router(api_router())
    app.include_router(viser_relay_router(lambda key: app.state.ctx.live.port_of_key(key)  # a live view
                                          or app.state.ctx.replays.port_of_key(key),  # or a replay's
                                          head_script="/static/js/view-reporter.js"))

    @app.get("/api/health", tags=["health"])
    def health() -> dict:
        """The server answers (ok); whether its database does now; the live sessions; the
        sample writer's state and the samples it holds until the database takes them.
        The dashboard polls it to warn the experimenter of an outage."""
        ctx = app.state.ctx
        writer = ctx.live.writer_status()
        return {"ok": True, "database": ctx.db.backend,
                "database_reachable": ctx.db.reachable(max_age_s=HEALTH_DB_MAX_AGE_S),
                "live_sessions": len(ctx.live.sessions), "sample_writer": writer["state"],
                "samples_pending": writer["pending"], "failing_since": writer["failing_since"]}

    return app
