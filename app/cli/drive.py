"""``teleop-study drive``: how well maps do the cup task in the simulated world, driven by
the scripted stick policy toward the via-points of demonstrations (a first look at a map
before people are asked)."""

from __future__ import annotations

import argparse

from app.cli.common import add_json_option, write_json


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("drive", help="drive maps through the cup task with the scripted stick policy",
                       description="For each map, play the stick policy toward the via-points of each "
                                   "demonstration (every --every-th of the file) in the simulated world and "
                                   "report grab, pour, dispose and full success as the study's detectors judge.")
    p.add_argument("maps", nargs="+", help="map folders (from teleop-study train)")
    p.add_argument("--demos", required=True, help="demonstration file (.npz) whose via-points to follow")
    p.add_argument("--every", type=int, default=1, help="use every n-th demonstration (default 1: all)")
    p.add_argument("--speed-gain", type=float, default=1.0, help="speed gain of the maps (default 1)")
    add_json_option(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from app.sim.controllers import ActionMapControl
    from app.sim.demo_file import SUBTASKS, read_demo_file
    from app.sim.stick_policy import ViaPointStickPolicy, joint_scale
    from app.sim.world import World
    from models import load_map

    every = read_demo_file(args.demos)[0]
    trajectories = every[::max(1, args.every)]
    scale = joint_scale(every)  # one yardstick for every map, from the whole file
    world = World()
    report: dict = {"demos": args.demos, "demonstrations": len(trajectories),
                    "joint_scale_rad": [round(float(v), 6) for v in scale], "maps": {}}
    for path in args.maps:
        m = load_map(path)
        policy = ViaPointStickPolicy(world, ActionMapControl(m, speed_gain=args.speed_gain), scale)
        runs = []
        for traj in tqdm(trajectories, desc=f"drive {path}", unit="demo"):
            world.reset_scene()
            runs.append(policy.run(traj))
        rates: dict[str, float] = {s: sum(r["events"][s] is not None for r in runs) / len(runs) for s in SUBTASKS}
        rates["complete"] = sum(all(v is not None for v in r["events"].values()) for r in runs) / len(runs)
        report["maps"][path] = {"variant": m.variant, "success_rate": rates, "runs": runs}
        print(f"{path} ({m.variant}): complete {rates['complete']:.0%}, grab {rates['grab']:.0%}, "
              f"pour {rates['pour']:.0%}, dispose {rates['dispose']:.0%} over {len(runs)} demonstrations")
    write_json(args.json, report)
    return 0
