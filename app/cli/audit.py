"""``teleop-study audit MAP``: teleoperation properties of a trained map on held-out states."""

from __future__ import annotations

import argparse

from app.cli.common import add_json_option, write_json


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("audit", help="measure a map's teleoperation properties",
                       description="Oddness, drift, reversibility, monotonicity and Lipschitz estimates "
                                   "on the test states of the map's own data.")
    p.add_argument("map", help="map folder written by `teleop-study train`")
    p.add_argument("--data", help="demonstration data (default: the map's recorded source)")
    p.add_argument("--seed", type=int, default=0)
    add_json_option(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from models import DataError, load_map
    from models.data import load_demonstrations, prepare_tuples
    from models.evaluation.properties import audit_map

    m = load_map(args.map)
    d = m.meta["data"]
    source = args.data or d["source"]
    demos = load_demonstrations(source, task=d.get("task"), state_keys=tuple(d.get("state_keys") or
                                                                            ("joint_positions",)))
    splits = prepare_tuples(demos, k=int(d["k"]), split_seed=int(d.get("split_seed", 0)),
                            preprocessing=m.preprocessing)  # the map's own: its fingerprint includes it
    if args.data is None and splits.fingerprint != d["fingerprint"]:
        raise DataError(f"{source} has changed since the map was trained "
                        f"(fingerprint {splits.fingerprint}, map says {d['fingerprint']}); pass --data")
    result = {"map": args.map, "variant": m.variant, "data": source, **audit_map(m, splits.test[0], args.seed)}
    width = max(len(k) for k in result)
    for key, value in result.items():
        print(f"{key:<{width}}  {value:.4g}" if isinstance(value, float) else f"{key:<{width}}  {value}")
    write_json(args.json, result)
    return 0
