"""Entry point of ``teleop-study``: builds the sub-command parsers and runs one."""

from __future__ import annotations

import argparse
import sys

from app.cli import analyze, audit, bench, demos, drive, evaluate, export, pilot, serve, sim, train

COMMANDS = (serve, demos, train, evaluate, audit, drive, analyze, export, bench, sim, pilot)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="teleop-study",
        description="Run and analyse user studies of data-driven teleoperation.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in COMMANDS:
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from analysis.errors import AnalysisError
    from app.sim.errors import SimError
    from models.errors import ModelsError

    try:
        return int(args.run(args) or 0)
    except (ModelsError, SimError, AnalysisError) as exc:
        print(f"teleop-study {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
