"""What the server does once at start: migrate, recover, make sure there is an admin and a study."""

from __future__ import annotations

import secrets
import sys
from collections.abc import Callable

from sqlalchemy import select

from app import storage
from app.config import Settings
from app.db import Database
from app.db.models import AdminUser
from app.services import repair
from app.services.flow import Flow
from app.services.protocols import protocol_text
from study_protocol import parse_protocol

DEFAULT_STUDY = "default study"


def ensure_admin_account(db: Database, settings: Settings) -> str | None:
    """The configured admin account; with no password configured and no account yet, a
    generated password (returned and printed once; only its hash is stored)."""
    with db.session() as s:
        if settings.admin_password is not None:
            storage.ensure_admin(s, username=settings.admin_username,
                                 password=settings.admin_password.get_secret_value())
            return None
        if s.scalars(select(AdminUser.id)).first() is not None:
            return None
        generated = secrets.token_urlsafe(15)
        storage.create_admin(s, username=settings.admin_username, password=generated)
    print(f"teleop-study: created the admin account {settings.admin_username!r} with the password "
          f"{generated}\n  (shown once, only its hash is kept; set TELEOP_STUDY_ADMIN_PASSWORD to change it)",
          file=sys.stderr, flush=True)
    return generated


def ensure_default_study(db: Database, settings: Settings) -> int:
    """The id of the first study; at the very first start, one with the configured protocol."""
    with db.session() as s:
        studies = storage.list_studies(s)
        if studies:
            return studies[0].id
        name, text = protocol_text(settings.protocol)
        # a bad protocol stops the start with its line and field
        parse_protocol(text, name, max_steps=settings.max_protocol_steps)
        return storage.create_study(s, name=DEFAULT_STUDY, protocol_name=name, protocol_yaml=text).id


def recover(db: Database, flow: Flow, server_alive: Callable[[str | None], bool] | None = None) -> list[int]:
    """Trials a stopped server left running become interrupted (their samples stay), and
    half-written sessions are repaired (:mod:`app.services.repair`). server_alive: which
    servers still run (None: none but this one, which has started no trial yet)."""
    with db.session() as s:
        return repair.recover(s, flow, server_alive)
