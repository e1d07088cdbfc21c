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


def add_training_options(parser: argparse.ArgumentParser, epochs: int) -> None:
    parser.add_argument("--epochs", type=int, default=epochs, help=f"training epochs (default {epochs})")
    parser.add_argument("--k", type=int, default=3, help="finite-difference span in samples (default 3)")
    parser.add_argument("--lipschitz-bound", type=float, default=5.0,
                        help="spectral-norm bound per weight matrix; 0 switches it off (default 5)")


def train_config(args: argparse.Namespace):
    from models.training import TrainConfig

    return TrainConfig(epochs=args.epochs, lipschitz_bound=args.lipschitz_bound or None)
