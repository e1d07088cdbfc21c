"""Train every (task, variant, seed) of an experiment, batching what can share an ensemble.

With a ``cache`` folder every trained member is kept as a map folder,
``CACHE/<task>/<variant>/seed<k>/`` (``<variant>.<tag>`` for a preprocessing or sizes
other than the defaults, e.g. ``noah.none-p0.01``, so that the two never overwrite each
other), and a later run reuses every member trained on the same data with the same
settings and seed, training only the rest: a
paper-sized grid (hours here) can run in parts, variant by variant or after an
interruption, and the three experiments can share the maps of one training.
"""

from __future__ import annotations

import sys
from collections import defaultdict
from pathlib import Path

from models.data import TupleSplits, list_tasks, load_demonstrations, prepare_tuples
from models.deploy import load_member, save_map
from models.preprocessing import Preprocessing
from models.sizes import Sizes
from models.training import TrainConfig, TrainedMember, train_ensemble

Grid = dict[str, dict[str, list[TrainedMember]]]  # task -> variant -> one member per seed


def load_tasks(data: str | Path, tasks: list[str] | None, k: int = 3,
               preprocessing: Preprocessing = Preprocessing()) -> dict[str, TupleSplits]:
    """Tuples of each task, prepared with ``preprocessing``: ``data`` is a folder of .npy
    tasks or a single file."""
    path = Path(data)
    if path.is_dir():
        names = tasks or list_tasks(path)
        return {t: prepare_tuples(load_demonstrations(path, task=t), k=k, preprocessing=preprocessing)
                for t in names}
    demos = load_demonstrations(path)
    return {demos.name: prepare_tuples(demos, k=k, preprocessing=preprocessing)}


def member_folder(cache: Path, task: str, variant: str, seed: int, tag: str = "") -> Path:
    """Where a member is kept; ``tag`` names a preprocessing or sizes other than the defaults."""
    return cache / task / (f"{variant}.{tag}" if tag else variant) / f"seed{seed}"


def _tag(splits: TupleSplits, sizes: Sizes | None) -> str:
    return "-".join(t for t in (splits.preprocessing.tag, sizes.tag if sizes else "") if t)


def train_grid(splits: dict[str, TupleSplits], variants: list[str], seeds: list[int],
               config: TrainConfig, progress: bool = True, cache: str | Path | None = None,
               sizes: dict[str, Sizes] | None = None) -> Grid:
    """One ensemble per variant and training-set size: tasks of equal size and all
    seeds train together. With ``cache``, members found there are loaded, only the
    others train (as one ensemble), and every newly trained member is saved there.
    ``sizes``: network sizes by variant id (a variant left out has its defaults)."""
    sizes = sizes or {}
    grid: Grid = {task: {} for task in splits}
    by_size: dict[int, list[str]] = defaultdict(list)
    for task, s in splits.items():
        by_size[len(s.train[0])].append(task)
    cache_dir = Path(cache) if cache is not None else None
    for variant in variants:
        for tasks in by_size.values():
            pairs = [(t, s) for t in tasks for s in seeds]
            members: list[TrainedMember | None] = [None] * len(pairs)
            tags = {t: _tag(splits[t], sizes.get(variant)) for t in tasks}
            if cache_dir is not None:
                members = [load_member(member_folder(cache_dir, t, variant, s, tags[t]), variant, splits[t], s,
                                       config, sizes.get(variant)) for t, s in pairs]
                reused = sum(m is not None for m in members)
                if reused and progress:
                    print(f"{variant}: {reused} of {len(pairs)} maps reused from {cache_dir}", file=sys.stderr)
            # a member trains alike in any ensemble (its own init, shuffle and start-vector
            # streams), so only the missing ones train
            missing = [i for i, m in enumerate(members) if m is None]
            if missing:
                trained = train_ensemble(variant, [splits[pairs[i][0]] for i in missing],
                                         [pairs[i][1] for i in missing], config, progress,
                                         sizes=sizes.get(variant))
                for i, m in zip(missing, trained):
                    members[i] = m
                    if cache_dir is not None:
                        task, seed = pairs[i]
                        save_map(m, member_folder(cache_dir, task, variant, seed, tags[task]))
            for (t, _), member in zip(pairs, members):
                assert member is not None  # loaded, or trained just above
                grid[t].setdefault(variant, []).append(member)
    return grid
