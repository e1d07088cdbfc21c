"""Train every (task, variant, seed) of an experiment, batching what can share an ensemble."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

from models.data import TupleSplits, list_tasks, load_demonstrations, prepare_tuples
from models.training import TrainConfig, TrainedMember, train_ensemble

Grid = dict[str, dict[str, list[TrainedMember]]]  # task -> variant -> one member per seed


def load_tasks(data: str | Path, tasks: list[str] | None, k: int = 3) -> dict[str, TupleSplits]:
    """Tuples of each task: ``data`` is a folder of .npy tasks or a single file."""
    path = Path(data)
    if path.is_dir():
        names = tasks or list_tasks(path)
        return {t: prepare_tuples(load_demonstrations(path, task=t), k=k) for t in names}
    demos = load_demonstrations(path)
    return {demos.name: prepare_tuples(demos, k=k)}


def train_grid(splits: dict[str, TupleSplits], variants: list[str], seeds: list[int],
               config: TrainConfig, progress: bool = True) -> Grid:
    """One ensemble per variant and training-set size: tasks of equal size and all
    seeds train together."""
    grid: Grid = {task: {} for task in splits}
    by_size: dict[int, list[str]] = defaultdict(list)
    for task, s in splits.items():
        by_size[len(s.train[0])].append(task)
    for variant in variants:
        for tasks in by_size.values():
            members = [splits[t] for t in tasks for _ in seeds]
            trained = train_ensemble(variant, members, [s for _ in tasks for s in seeds], config, progress)
            for i, task in enumerate(tasks):
                grid[task][variant] = trained[i * len(seeds):(i + 1) * len(seeds)]
    return grid
