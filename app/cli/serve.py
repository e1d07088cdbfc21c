"""``teleop-study serve``: the study server (SQLite file by default, the paper's protocol)."""

from __future__ import annotations

import argparse
import sys


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("serve", help="run the study server",
                       description="Run the study server: participant links, live sessions in simulation "
                                   "(or on a real Franka: --robot franka), "
                                   "the experimenter's API. Settings come from the environment "
                                   "(DATABASE_URL, TELEOP_STUDY_ADMIN_PASSWORD, TELEOP_STUDY_HOST, "
                                   "TELEOP_STUDY_PORT, TELEOP_STUDY_PROTOCOL...); options here win.")
    p.add_argument("--host", help="address to listen on (default 127.0.0.1)")
    p.add_argument("--port", type=int, help="port (default 8000)")
    p.add_argument("--database-url", help="e.g. sqlite:///study.db or postgresql://user:pw@host/db")
    p.add_argument("--protocol", help="protocol of the study made at the first start: default, short, or a file")
    p.add_argument("--robot", choices=["sim", "franka"],
                   help="the arm the sessions drive: sim (MuJoCo, the default) or franka (a real one, through franky)")
    p.add_argument("--robot-host", help="the Franka's FCI address, with --robot franka")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    import uvicorn

    from app.config import ConfigError, load_settings
    from app.main import create_app

    overrides = {k: v for k, v in {"host": args.host, "port": args.port, "database_url": args.database_url,
                                   "protocol": args.protocol, "robot": args.robot,
                                   "robot_host": args.robot_host}.items() if v is not None}
    try:
        settings = load_settings(**overrides)
    except ConfigError as exc:
        print(f"teleop-study serve: {exc}", file=sys.stderr)
        return 2
    robot = settings.robot_target
    if robot is not None:  # hardware mode: the robot must answer before anyone is invited
        from app.robot.errors import RobotUnavailableError

        print(f"teleop-study: connecting to the Franka at {robot.host}...", file=sys.stderr, flush=True)
        try:
            robot.open().close()
        except RobotUnavailableError as exc:
            print(f"teleop-study serve: {exc}", file=sys.stderr)
            return 2
        print(f"teleop-study: hardware mode, the Franka at {robot.host} (max {robot.limits.max_joint_velocity:g} "
              "rad/s per joint)", file=sys.stderr, flush=True)
    docs = " (API docs at /docs)" if settings.api_docs else ""
    scheme = "https" if settings.tls_certfile is not None else "http"
    print(f"teleop-study: serving on {scheme}://{settings.host}:{settings.port}/{docs}", file=sys.stderr, flush=True)
    if settings.public_url is not None:
        print(f"teleop-study: participant links use {settings.public_url}", file=sys.stderr, flush=True)
    # X-Forwarded-For/-Proto only from the proxies named in the settings: uvicorn's default
    # believes them from loopback, which let any local client pick its address
    trusted = list(settings.trusted_proxies)
    uvicorn.run(create_app(settings), host=settings.host, port=settings.port, log_level="warning",
                ws_per_message_deflate=False, ws_max_size=65536, timeout_graceful_shutdown=5,
                proxy_headers=bool(trusted), forwarded_allow_ips=trusted or None,
                ssl_certfile=settings.tls_certfile, ssl_keyfile=settings.tls_keyfile)
    return 0
