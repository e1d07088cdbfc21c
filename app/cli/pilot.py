"""``teleop-study pilot``: scripted participants through a whole study, against a server."""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

from app.cli.common import add_json_option, write_json

PASSWORD_ENV = "TELEOP_STUDY_ADMIN_PASSWORD"
DEFAULT_DATABASE = "sqlite:///teleop-pilot.db"


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "pilot", help="scripted participants go through a whole study (a pilot, a load test, a demo)",
        description="N scripted participants go through the protocol over HTTP and WebSocket, as browsers "
                    "would, answering the questionnaires from a seeded model; the study stays in the "
                    "database. Without --url a server is started on --database-url (a SQLite file "
                    f"teleop-pilot.db in the working directory by default). With --url, {PASSWORD_ENV} "
                    "must hold the experimenter's password (to enrol).")
    p.add_argument("--participants", type=int, default=4, help="how many (default 4)")
    p.add_argument("--protocol", default="short", help="a bundled protocol (default, short) or a YAML file "
                                                       "(default short)")
    p.add_argument("--url", help="a running server, e.g. http://127.0.0.1:8000")
    p.add_argument("--database-url", help=f"the database of the started server (default {DEFAULT_DATABASE})")
    p.add_argument("--seed", type=int, default=0, help="seed of the answers and the stick's dither (default 0)")
    p.add_argument("--steering", choices=("via", "constant"), default="via",
                   help="via: toward via-points of the demonstrations, seen in the 3-D view; "
                        "constant: a constant push (default via)")
    p.add_argument("--concurrency", type=int, default=8, help="participants at once (default 8, at most 16)")
    add_json_option(p)
    p.set_defaults(run=run)


def _absolute_sqlite(url: str) -> str:
    """A relative SQLite path made absolute (the started server runs in a folder of its own)."""
    prefix = "sqlite:///"
    if url.startswith(prefix) and not url.startswith(prefix + "/") and url != "sqlite://":
        return prefix + str(Path(url[len(prefix):]).resolve())
    return url


def run(args: argparse.Namespace) -> int:
    from app.pilot.run import PilotConfig, print_summary, run_pilot
    from app.pilot.server import LocalServer

    if args.participants < 1:
        print("teleop-study pilot: --participants must be at least 1", file=sys.stderr)
        return 2
    config = PilotConfig(participants=args.participants, protocol=args.protocol, seed=args.seed,
                         steering=args.steering, concurrency=args.concurrency)
    if args.url:
        password = os.environ.get(PASSWORD_ENV)
        if not password:
            print(f"teleop-study pilot: --url needs the experimenter's password in {PASSWORD_ENV}", file=sys.stderr)
            return 2
        result = run_pilot(args.url, password, config)
    else:
        database_url = _absolute_sqlite(args.database_url or DEFAULT_DATABASE)
        with tempfile.TemporaryDirectory(prefix="teleop-pilot-") as tmp:
            server = LocalServer(database_url, tmp, protocol=args.protocol,
                                 admin_password=os.environ.get(PASSWORD_ENV)).start()
            try:
                print(f"pilot: server on {server.url} (database {database_url.split('@')[-1]})")
                result = run_pilot(server.url, server.admin_password, config)
            finally:
                server.stop()
    print_summary(result)
    write_json(args.json, result)
    return 0 if all(r["status"] == "complete" for r in result["participants"]) else 1
