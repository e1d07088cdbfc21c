"""``teleop-study eval {regression,linearity,simteleop}``: the paper's offline experiments."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from app.cli.common import (
    add_json_option,
    add_training_options,
    preprocessing,
    sizes_by_variant,
    train_config,
    variant_list,
    write_json,
)

if TYPE_CHECKING:
    from models.evaluation.linearity import Axis

ALL_VARIANTS = "scl,ae,ae_loss,noah,noah_loss"
LATENT_NORMS = [float(r) for r in np.round(np.geomspace(1e-3, 10.0, 17), 6)]  # 4 per decade
STICK_NORMS = [float(r) for r in np.round(np.linspace(0.1, 3.0, 12), 3)]


def _common(p: argparse.ArgumentParser, epochs: int, seeds: int, data_required: bool = True) -> None:
    p.add_argument("--data", required=data_required,
                   help="folder of .npy tasks (e.g. RoboTasks9) or one file"
                        + ("" if data_required else " (leave it out to show only --study-maps)"))
    p.add_argument("--tasks", nargs="+", help="task names (default: every file in --data)")
    p.add_argument("--variants", type=variant_list, default=variant_list(ALL_VARIANTS),
                   help=f"comma-separated variant ids (default {ALL_VARIANTS})")
    p.add_argument("--seeds", type=int, default=seeds, help=f"seeds per task and variant (default {seeds})")
    add_training_options(p, epochs=epochs)
    p.add_argument("--maps", metavar="DIR",
                   help="keep every trained map in DIR and reuse those trained on the same data with the "
                        "same settings and seed: a grid run in parts, or interrupted, resumes; linearity and "
                        "simteleop can share one training")
    add_json_option(p)


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("eval", help="offline experiments: regression, linearity, simteleop")
    esub = p.add_subparsers(dest="experiment", required=True, metavar="EXPERIMENT")

    r = esub.add_parser("regression", help="Table I: log10 test MSE per task and variant, Tukey HSD")
    _common(r, epochs=1000, seeds=5)
    r.add_argument("--markdown", metavar="PATH", help="write the Markdown table here too")
    r.add_argument("--plot", metavar="PNG", help="plot the table here too (per seed and mean ± std)")
    r.set_defaults(run=run_regression)

    lin = esub.add_parser("linearity", help="Fig. 4: cosine of f and its linearisation against ||a||")
    _common(lin, epochs=1000, seeds=5, data_required=False)
    lin.add_argument("--axis", choices=("latent", "stick"), default="latent",
                     help="latent: the norm of the latent action a, with the data latents' median and 95th "
                          "percentile marked (default, the paper's axis); stick: the stick deflection, 1 = full")
    lin.add_argument("--norms", type=float, nargs="+",
                     help=f"the norms on that axis (default latent {LATENT_NORMS[0]:g} to {LATENT_NORMS[-1]:g} "
                          f"in {len(LATENT_NORMS)} log steps; stick {STICK_NORMS[0]:g} to {STICK_NORMS[-1]:g})")
    lin.add_argument("--study-maps", nargs="+", metavar="MAP", default=[],
                     help="map folders (e.g. maps/scl maps/ae_loss maps/noah) shown in a panel of their own, "
                          "on the test split of the demonstrations each was trained on")
    lin.add_argument("--plot", metavar="PNG", default="linearity.png", help="plot file (default linearity.png)")
    lin.set_defaults(run=run_linearity)

    sim = esub.add_parser("simteleop", help="Fig. 5: simulated teleoperation, map vs its linearisation")
    _common(sim, epochs=1000, seeds=1)
    sim.add_argument("--norms", type=float, nargs="+", default=[0.25, 0.5, 1.0, 1.5, 2.0],
                     help="action (stick) norms")
    sim.add_argument("--actions", type=int, default=64, help="sampled actions per step (default 64)")
    sim.add_argument("--sampling", choices=("gaussian", "disc"), default="gaussian",
                     help="gaussian: N(0, I) times the norm, drawn at every step (default, the paper's); "
                          "disc: uniform in the disc of the norm, drawn once per trajectory")
    sim.add_argument("--trajectories", type=int, default=3, help="demonstrations per task (default 3)")
    sim.add_argument("--plot", metavar="PNG", default="simteleop.png", help="plot file (default simteleop.png)")
    sim.set_defaults(run=run_simteleop)

    merge = esub.add_parser("merge", help="join the --json parts of a grid run in pieces into one "
                                          "Table I, Fig. 4 and Fig. 5")
    merge.add_argument("parts", nargs="+", metavar="PART",
                       help="--json files of eval regression, linearity and simteleop runs (each kind is "
                            "joined with its own; e.g. docs/results/paper-way/parts/*.json)")
    merge.add_argument("--out", required=True, metavar="DIR",
                       help="folder for regression.{json,md,png}, linearity.{json,png}, simteleop.{json,png}")
    merge.set_defaults(run=run_merge)


def _grid(args: argparse.Namespace):
    from analysis.offline.grid import load_tasks, train_grid

    sizes = sizes_by_variant(args, args.variants)
    splits = load_tasks(args.data, args.tasks, k=args.k, preprocessing=preprocessing(args))
    return splits, train_grid(splits, args.variants, list(range(args.seeds)), train_config(args),
                              cache=args.maps, sizes=sizes)


def _config(args: argparse.Namespace, splits: dict) -> dict:
    return {"data": None if args.data is None else str(args.data), "tasks": list(splits),
            "variants": args.variants, "seeds": args.seeds,
            "epochs": args.epochs, "k": args.k, "lipschitz_bound": args.lipschitz_bound,
            "batch_size": 256, "lr": 1e-3, "maps": args.maps,
            "preprocessing": preprocessing(args).to_json(), "mse_units": preprocessing(args).units(),
            "sizes": {v: s.to_json() for v, s in sizes_by_variant(args, args.variants).items()}}


def run_regression(args: argparse.Namespace) -> int:
    from analysis.offline.regression import markdown_table, regression_table

    splits, grid = _grid(args)
    table = regression_table(grid)
    md = markdown_table(table, units=preprocessing(args).units())
    print(md)
    if args.markdown:
        Path(args.markdown).write_text(md + "\n")
    result: dict[str, object] = {"config": _config(args, splits), "tasks": table}
    if args.plot:
        from analysis.offline.figures import plot_regression

        result["plot"] = str(plot_regression(table, args.plot))
        print(f"plot: {result['plot']}")
    write_json(args.json, result)
    return 0


def run_linearity(args: argparse.Namespace) -> int:
    from analysis.offline.figures import plot_linearity
    from models.deploy import deploy

    norms = np.asarray(args.norms or (LATENT_NORMS if args.axis == "latent" else STICK_NORMS))
    # the saved maps first: a wrong folder is told before the hours of training
    if args.data is None and not args.study_maps:
        raise SystemExit("teleop-study eval linearity: give --data (maps to train), --study-maps (saved maps) "
                         "or both")
    study = {folder: _study_map_linearity(folder, norms, args.axis) for folder in args.study_maps}
    splits, grid = _grid(args) if args.data is not None else ({}, {})
    results = {task: {v: _linearity_of([deploy(m) for m in ms], splits[task].test, norms, args.axis)
                      for v, ms in per.items()} for task, per in grid.items()}
    plot = plot_linearity(results, args.plot, study_maps=study)
    key = "latent_norms" if args.axis == "latent" else "stick_norms"
    for task, per in {**results, **({"study maps": study} if study else {})}.items():
        for v, c in per.items():
            where = c.get("data_latents")
            print(f"{task:24s} {v:10s} cosine at ||{'a' if args.axis == 'latent' else 's'}||={c[key][-1]:g}: "
                  f"{c['cosine_mean'][-1]:.4f}" + (f"; data latents' median {where['median']:.3g}, "
                                                   f"95th percentile {where['p95']:.3g}" if where else ""))
    print(f"plot: {plot}")
    write_json(args.json, {"config": {**_config(args, splits), "axis": args.axis, "norms": norms.tolist(),
                                      "study_maps": args.study_maps},
                           "plot": str(plot), "tasks": results, "study_maps": study})
    return 0


def _linearity_of(maps: list, test: tuple[np.ndarray, np.ndarray], norms: np.ndarray, axis: Axis) -> dict:
    """One variant's seeds on one task's test split: the curve over seeds, and where its
    data latents lie (each seed's median and 95th percentile, averaged over seeds)."""
    from models.evaluation.linearity import across_seeds, data_latent_norms, linearity_curve

    out = across_seeds([linearity_curve(m, test[0], norms, axis=axis) for m in maps])
    latents = [data_latent_norms(m, *test) for m in maps]
    out["data_latents"] = {q: float(np.mean([d[q] for d in latents])) for q in ("median", "p95")}
    return out


def _study_map_linearity(folder: str, norms: np.ndarray, axis: Axis) -> dict:
    """A saved map on the test split of the demonstrations its map.json names (a path as
    recorded, else beside the map's folder), prepared as it was trained."""
    from analysis.offline.grid import load_tasks
    from models.deploy import load_map
    from models.errors import DataError
    from models.preprocessing import Preprocessing

    m = load_map(folder, dtype=np.float64)
    data = m.meta["data"]
    source = Path(data["source"])
    if not source.exists():
        source = Path(folder).parent / source.name
    if not source.exists():
        raise DataError(f"{folder}: its demonstrations {data['source']} are neither there nor beside the map")
    (splits,) = load_tasks(source, None, k=int(data["k"]),
                           preprocessing=Preprocessing.from_json(m.meta.get("preprocessing"))).values()
    if data.get("fingerprint") and splits.fingerprint != data["fingerprint"]:
        raise DataError(f"{folder}: {source} is not the data the map was trained on (fingerprint "
                        f"{splits.fingerprint}, the map's {data['fingerprint']})")
    return {"variant": m.variant, **_linearity_of([m], splits.test, norms, axis)}


def run_simteleop(args: argparse.Namespace) -> int:
    from analysis.offline.figures import plot_simteleop
    from models.deploy import deploy
    from models.evaluation.simteleop import simteleop

    splits, grid = _grid(args)
    results = {}
    for task, per in grid.items():
        trajs = splits[task].demos.trajectories[-args.trajectories:]
        results[task] = {v: simteleop(deploy(ms[0]), trajs, args.norms, n_actions=args.actions,
                                      sampling=args.sampling) for v, ms in per.items()}
        for v, r in results[task].items():
            best, lin = r["nonlinear"]["best"], r["linearised"]["best"]
            print(f"{task:24s} {v:10s} final distance at the best norm, map {best['distance_mean']:.3f} "
                  f"(norm {best['stick_norm']:g}) / linearised {lin['distance_mean']:.3f} "
                  f"(norm {lin['stick_norm']:g})")
    plot = plot_simteleop(results, args.plot)
    print(f"plot: {plot}")
    write_json(args.json, {"config": {**_config(args, splits), "actions": args.actions, "norms": args.norms,
                                      "sampling": args.sampling, "trajectories": args.trajectories},
                           "plot": str(plot), "tasks": results})
    return 0


def run_merge(args: argparse.Namespace) -> int:
    from analysis.offline.figures import plot_linearity, plot_regression, plot_simteleop
    from analysis.offline.merge import merge_parts, regression_of
    from analysis.offline.regression import markdown_table

    merged = merge_parts(args.parts)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for kind, m in merged.items():
        cells = sum(len(per) for per in m.tasks.values())
        print(f"{kind}: {cells} task x variant cells from {len(m.files)} parts")
        result: dict[str, object] = {"config": {**m.config, "tasks": list(m.tasks), "parts": m.files}}
        if kind == "regression":
            table = regression_of(m)
            md = markdown_table(table, units=str(m.config.get("mse_units", "")))
            print(md)
            (out / "regression.md").write_text(md + "\n")
            result |= {"tasks": table, "plot": str(plot_regression(table, out / "regression.png"))}
        elif kind == "linearity":
            result |= {"tasks": m.tasks, "study_maps": m.study_maps,
                       "plot": str(plot_linearity(m.tasks, out / "linearity.png", study_maps=m.study_maps))}
        else:
            result |= {"tasks": m.tasks, "plot": str(plot_simteleop(m.tasks, out / "simteleop.png"))}
        write_json(out / f"{kind}.json", result)
        print(f"{kind}: {out / (kind + '.json')}, plot {result['plot']}")
    return 0
