"""``teleop-study demos generate``: scripted demonstrations of the cup task to a ``.npz`` file."""

from __future__ import annotations

import argparse

from app.cli.common import add_json_option, write_json


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demos", help="demonstrations of the cup task")
    dsub = p.add_subparsers(dest="demos", required=True, metavar="ACTION")
    g = dsub.add_parser("generate", help="play the scripted demonstrator and write a demonstration file",
                        description="Play N scripted demonstrations (grab, pour, dispose) in the simulated "
                                    "world, judge each with the study's detectors, and write them to a .npz "
                                    "file that `teleop-study train --data FILE` takes.")
    g.add_argument("--n", type=int, default=32, help="number of trajectories (default 32)")
    g.add_argument("--seed", type=int, default=0, help="seed of the run (default 0)")
    g.add_argument("--record-hz", type=float, default=15.0, help="sample rate kept in the file (default 15)")
    g.add_argument("--only-complete", action="store_true", help="leave out trajectories that missed a subtask")
    g.add_argument("--out", required=True, help="the .npz file to write")
    add_json_option(g)
    g.set_defaults(run=run_generate)


def run_generate(args: argparse.Namespace) -> int:
    from app.sim.demo_file import write_demo_file
    from app.sim.demo_generation import GenerationConfig, generate_demonstrations
    from app.sim.world import World

    if args.n < 1:
        raise SystemExit("teleop-study demos generate: error: --n must be at least 1")
    config = GenerationConfig(n=args.n, seed=args.seed, record_hz=args.record_hz,
                              only_complete=args.only_complete)
    trajectories, report = generate_demonstrations(World(), config)
    if not trajectories:
        print("no trajectory completed every subtask; nothing written")
        write_json(args.json, report)
        return 1
    write_demo_file(args.out, trajectories, report["sample_period_s"],
                    source=f"scripted demonstrator, seed {args.seed}")
    rates = report["success_rate"]
    print(f"wrote {report['trajectories_written']} trajectories ({report['tuples_written']} tuples with "
          f"k = {config.k}) to {args.out}; complete {rates['complete']:.0%} (grab {rates['grab']:.0%}, "
          f"pour {rates['pour']:.0%}, dispose {rates['dispose']:.0%})")
    write_json(args.json, {**report, "file": str(args.out)})
    return 0
