"""``teleop-study sim view``: the cup task in a local browser page, driven from the page."""

from __future__ import annotations

import argparse
import sys


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sim", help="the simulated world (open it in a browser)")
    ssub = p.add_subparsers(dest="sim", required=True, metavar="SIM")
    v = ssub.add_parser("view", help="open the world in a local viser page with on-page controls",
                        description="Runs the cup task at its control rate and streams it to a viser page "
                                    "on 127.0.0.1, with a virtual stick (two sliders), the gripper, both "
                                    "resets, the mode button and the subtasks on the page.")
    who = v.add_mutually_exclusive_group()
    who.add_argument("--map", metavar="PATH",
                     help="drive the arm with this map folder (from `teleop-study train`)")
    who.add_argument("--mode-switching", action="store_true",
                     help="drive the arm by mode switching, the paper's baseline (the default)")
    v.add_argument("--speed-gain", type=float, default=1.0, help="speed gain of a map (default 1)")
    v.add_argument("--port", type=int, default=8080, help="port of the page; 0 picks a free one (default 8080)")
    v.add_argument("--seconds", type=float, help="stop after S seconds (default: run until Ctrl-C)")
    v.set_defaults(run=run_view)


def _controller(args: argparse.Namespace):
    """(controller, whether the map's state includes the gripper opening)."""
    from app.sim.controllers import ActionMapControl, ModeSwitching

    if args.map is None:
        return ModeSwitching(), False
    from models import load_map
    from models.errors import InputError

    m = load_map(args.map)
    if m.state_dim not in (7, 8):
        raise InputError(f"{args.map}: the map's state has {m.state_dim} values; the world gives 7 joint "
                         "positions, or 8 with the gripper opening")
    return ActionMapControl(m, speed_gain=args.speed_gain), m.state_dim == 8


def run_view(args: argparse.Namespace) -> int:
    from app.sim.errors import SimError
    from app.sim.viewer.loop import open_viewer
    from app.sim.world import World, WorldConfig

    try:
        controller, with_gripper = _controller(args)
        world = World(config=WorldConfig(state_includes_gripper=with_gripper))
        server, loop = open_viewer(world, controller, port=args.port)
    except (SimError, ValueError) as exc:  # models' errors are reported by main()
        from models.errors import ModelsError

        if isinstance(exc, ModelsError):
            raise
        print(f"teleop-study sim view: error: {exc}", file=sys.stderr)
        return 2
    try:
        print(f"open http://127.0.0.1:{server.get_port()}/ (Ctrl-C to stop)", flush=True)
        ticks = loop.run(args.seconds)
        print(f"ran {ticks} control steps ({ticks * world.dt:.1f} s of simulated time)")
    finally:
        server.stop()
    return 0
