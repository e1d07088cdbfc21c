"""``teleop-study train``: train one action map and save it as a map folder."""

from __future__ import annotations

import argparse
import json

from app.cli.common import (
    add_json_option,
    add_training_options,
    preprocessing,
    sizes_by_variant,
    train_config,
    variant_list,
    write_json,
)


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("train", help="train an action map on demonstrations",
                       description="Train an action map; with --seeds S, S seeds train at once and the "
                                   "one with the lowest validation MSE is saved.")
    p.add_argument("--data", required=True, help=".npy task file, folder of them (with --task), or .npz demos")
    p.add_argument("--task", help="task (file stem) when --data is a folder")
    p.add_argument("--variant", required=True, type=lambda t: variant_list(t)[0],
                   help="variant id: scl, ae, ae_loss, noah, noah_loss")
    p.add_argument("--seeds", type=int, default=1, help="number of seeds, trained together (default 1)")
    p.add_argument("--seed", type=int, default=0, help="first seed (default 0)")
    p.add_argument("--with-gripper", action="store_true",
                   help="for .npz demos: add the gripper opening to the state")
    p.add_argument("--out", required=True, help="folder to write the map to")
    p.add_argument("--progress-jsonl", action="store_true",
                   help="instead of the progress bar, print one JSON line per epoch to standard output: "
                        '{"epoch": E, "epochs": N, "loss": L} (for a program that follows the training)')
    add_training_options(p, epochs=500)
    add_json_option(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from models.data import load_demonstrations, prepare_tuples
    from models.deploy import save_map
    from models.training import train_ensemble

    keys = ("joint_positions", "gripper") if args.with_gripper else ("joint_positions",)
    splits = prepare_tuples(load_demonstrations(args.data, task=args.task, state_keys=keys), k=args.k,
                            preprocessing=preprocessing(args))
    seeds = list(range(args.seed, args.seed + args.seeds))
    config = train_config(args)
    sizes = sizes_by_variant(args, [args.variant]).get(args.variant)

    def progress_line(epoch: int, loss: float) -> None:
        print(json.dumps({"epoch": epoch + 1, "epochs": config.epochs, "loss": loss}), flush=True)

    members = train_ensemble(args.variant, [splits] * len(seeds), seeds, config,
                             progress=not args.progress_jsonl,
                             on_epoch=progress_line if args.progress_jsonl else None, sizes=sizes)
    best = min(members, key=lambda m: m.validation_mse)
    selection = [{"seed": m.seed, "validation_mse": m.validation_mse} for m in members]
    out = save_map(best, args.out, extra={"seed_selection": selection})
    report = {"map": str(out), "variant": args.variant, "seed": best.seed,
              "validation_mse": best.validation_mse, "test_mse": best.test_mse,
              "train_seconds": best.train_seconds, "tuples": len(splits.train[0]), "seeds": selection,
              "preprocessing": splits.preprocessing.to_json(), "mse_units": splits.preprocessing.units(),
              "sizes": best.variant.sizes.to_json()}
    print(f"saved {args.variant} map (seed {best.seed}, validation MSE {best.validation_mse:.4g}, "
          f"{best.train_seconds:.1f} s) to {out}")
    write_json(args.json, report)
    return 0
