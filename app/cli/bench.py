"""``teleop-study bench {train,deploy,sim,live,client}``: benchmarks with their references, side by side."""

from __future__ import annotations

import argparse

from app.cli.common import add_json_option, write_json


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="benchmarks (training speed, deployment latency, live loop, browser client)")
    bsub = p.add_subparsers(dest="bench", required=True, metavar="BENCH")
    t = bsub.add_parser("train", help="batched trainer vs the plain PyTorch loop; 500-epoch study maps")
    t.add_argument("--epochs", type=int, default=6, help="epochs per speed measurement (default 6)")
    t.add_argument("--study-epochs", type=int, default=500, help="epochs of the study-map runs (default 500)")
    add_json_option(t)
    t.set_defaults(run=run_train)
    d = bsub.add_parser("deploy", help="latency of one (x, a) through each deployed variant")
    add_json_option(d)
    d.set_defaults(run=run_deploy)
    s = bsub.add_parser("sim", help="physics, control step, viser frame and client frame rate of the live loop")
    s.add_argument("--seconds", type=float, default=5.0, help="seconds of streaming to the client (default 5)")
    add_json_option(s)
    s.set_defaults(run=run_sim)
    live = bsub.add_parser("live", help="N live sessions at once against a server: loop rate, missed deadlines, "
                                        "input-to-frame latency, client frame rate, server CPU and memory")
    live.add_argument("--sessions", type=int, default=8, help="participant sessions at once (default 8)")
    live.add_argument("--seconds", type=float, default=30.0, help="seconds measured after the warm-up (default 30)")
    live.add_argument("--warmup", type=float, default=5.0, help="seconds of load before measuring (default 5)")
    live.add_argument("--url", help="a running server (default: start one on loopback with a temporary database); "
                                    "needs TELEOP_STUDY_ADMIN_PASSWORD, and its first trial must outlast the run")
    live.add_argument("--pid", type=int, help="with --url: the server's process id, to sample its CPU and memory")
    live.add_argument("--ray", metavar="ADDRESS",
                      help="the server it starts runs every session on this Ray cluster (e.g. a local one: "
                           "ray start --head --resources='{\"teleop_sessions\": 12}'); not with --url")
    live.add_argument("--find-max", action="store_true",
                      help="runs of 1, 2, 4, 6, 8, ... sessions: the largest number that meets the targets")
    add_json_option(live)
    live.set_defaults(run=run_live)
    c = bsub.add_parser("client", help="the participant's page in chromium (software WebGL, the view rendering): "
                                       "start to first frame, stale-input share, render and send rates, "
                                       "with and without CPU throttling")
    c.add_argument("--seconds", type=float, default=30.0,
                   help="length of the trial with the moving stick (the second one; default 30)")
    c.add_argument("--first-trial", type=float, default=20.0,
                   help="length of the first trial (default 20: long enough for a throttled first load)")
    c.add_argument("--throttle", type=float, nargs="+", default=[1.0, 4.0], metavar="RATE",
                   help="CPU throttling rates to run, 1 = none (default: 1 4)")
    c.add_argument("--repeats", type=int, default=1, help="runs per rate and tree; the table shows medians")
    c.add_argument("--viewport", type=int, nargs=2, default=[1280, 900], metavar=("WIDTH", "HEIGHT"),
                   help="the page's window [CSS px] (default 1280 900, a laptop's screen)")
    c.add_argument("--at", metavar="REF", help="measure this commit (in a temporary git worktree) instead of "
                                               "the checkout as it is (default: the checkout, changes included)")
    c.add_argument("--reference", metavar="REF",
                   help="also measure this commit, side by side, with ratios (default: none)")
    add_json_option(c)
    c.set_defaults(run=run_client)


def run_train(args: argparse.Namespace) -> int:
    from bench.train import run

    write_json(args.json, run(epochs=args.epochs, study_epochs=args.study_epochs))
    return 0


def run_deploy(args: argparse.Namespace) -> int:
    from bench.deploy import run

    write_json(args.json, run())
    return 0


def run_sim(args: argparse.Namespace) -> int:
    from bench.sim import run

    write_json(args.json, run(stream_seconds=args.seconds))
    return 0


def run_live(args: argparse.Namespace) -> int:
    from bench.live import run

    if args.sessions < 1 or args.seconds <= 0:
        print("teleop-study bench live: --sessions must be at least 1 and --seconds positive")
        return 2
    if args.ray and args.url:
        print("teleop-study bench live: --ray sets up the server it starts; with --url, start that server "
              "with TELEOP_STUDY_RAY_ADDRESS instead")
        return 2
    result = run(args.sessions, args.seconds, url=args.url, pid=args.pid, find_max=args.find_max,
                 warmup_s=args.warmup, ray=args.ray)
    write_json(args.json, result)
    return 0


def run_client(args: argparse.Namespace) -> int:
    from bench.client import run

    if args.seconds <= 0 or args.first_trial <= 0 or args.repeats < 1 or min(args.throttle) < 1:
        print("teleop-study bench client: --seconds and --first-trial must be positive, --repeats at least 1 "
              "and every --throttle rate at least 1")
        return 2
    result = run(args.seconds, first_trial_s=args.first_trial, throttles=tuple(args.throttle),
                 repeats=args.repeats, at=args.at, reference=args.reference, viewport=tuple(args.viewport))
    write_json(args.json, result)
    return 0
