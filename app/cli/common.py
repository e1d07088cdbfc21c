"""Helpers shared by the sub-commands."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any


def write_json(path: str | Path | None, payload: Any) -> None:
    """Write ``payload`` as indented JSON when a path was given (``--json PATH``)."""
    if path is None:
        return
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(payload, indent=2))


def add_json_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", metavar="PATH", help="also write machine-readable results to PATH")


def variant_list(text: str) -> list[str]:
    """Comma- or space-separated variant ids, checked against the registry."""
    from models import known_variants

    ids = [v for v in text.replace(",", " ").split() if v]
    unknown = [v for v in ids if v not in known_variants()]
    if unknown:
        raise argparse.ArgumentTypeError(
            f"unknown variants {unknown}; known variants: {', '.join(known_variants())}")
    return ids


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def _size_spec(text: str) -> tuple[str | None, str, int]:
    """``[VARIANT.]FIELD=VALUE`` -> (variant or None, field, value)."""
    key, sep, value = text.partition("=")
    variant, dot, name = key.rpartition(".")
    try:
        number = int(value)
    except ValueError:
        number = None
    if not sep or not name or number is None:
        raise argparse.ArgumentTypeError(f"expected [VARIANT.]FIELD=INTEGER such as noah.feature_layers=2, "
                                         f"got {text!r}")
    return (variant if dot else None), name, number


def add_training_options(parser: argparse.ArgumentParser, epochs: int) -> None:
    parser.add_argument("--epochs", type=int, default=epochs, help=f"training epochs (default {epochs})")
    parser.add_argument("--k", type=int, default=3, help="finite-difference span in samples (default 3)")
    parser.add_argument("--lipschitz-bound", type=float, default=5.0,
                        help="spectral-norm bound per weight matrix; 0 switches it off (default 5)")
    parser.add_argument("--normalise", choices=("standard", "none"), default="standard",
                        help="standard: standardise states and scale velocities to unit RMS (default); "
                             "none: train in data units (the paper mentions no normalisation); "
                             "the map file records the choice")
    parser.add_argument("--position-scale", type=_positive, default=1.0, metavar="S",
                        help="multiply the position columns (px, py, pz) of pose data such as RoboTasks9, "
                             "which are in cm, by S: 0.01 trains in metres (default 1; changes nothing "
                             "under --normalise standard)")
    parser.add_argument("--sizes", type=_size_spec, action="append", default=[], metavar="[VARIANT.]FIELD=N",
                        help="a network size other than the default, e.g. noah.feature_layers=2 (NOAH's "
                             "two-layer state network; the default is the paper's one layer); without "
                             "VARIANT it applies to every variant trained; repeat for several")


def train_config(args: argparse.Namespace):
    from models.training import TrainConfig

    return TrainConfig(epochs=args.epochs, lipschitz_bound=args.lipschitz_bound or None)


def preprocessing(args: argparse.Namespace):
    """The :class:`models.preprocessing.Preprocessing` of ``--normalise`` and ``--position-scale``."""
    from models.preprocessing import Preprocessing

    return Preprocessing(args.normalise, args.position_scale)


def sizes_by_variant(args: argparse.Namespace, variants: list[str]) -> dict:
    """``--sizes`` as {variant id: its sizes dataclass}, only for variants with a size changed.
    A field the variant does not have raises SizesError (a ModelsError: one line, status 2)."""
    from models.registry import sizes_type
    from models.sizes import SizesError

    named = [v for v, _, _ in args.sizes if v is not None]
    stray = sorted(set(named) - set(variants))
    if stray:
        raise SizesError(f"--sizes names {stray}, which this run does not train (it trains {variants})")
    out = {}
    for variant in variants:
        changes = {f: n for v, f, n in args.sizes if v in (None, variant)}
        if changes:
            out[variant] = sizes_type(variant).from_json(changes, where=f"--sizes for {variant}")
    return out
