"""Many scripted demonstrations at once, with a report of each one's subtasks.

This is what ``teleop-study demos generate`` runs: every trajectory gets its own
seed derived from the run's seed, is played on one world at the control rate,
judged by the study's own detectors, and kept at ``record_hz``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from tqdm import tqdm

from app.sim.demo_file import SUBTASKS, Trajectory
from app.sim.demonstrator import Demonstrator
from app.sim.errors import SimError
from app.sim.world import World

#: 32 trajectories of about 21 s at 15 Hz give about 10k tuples with k = 3 (the paper had 9270)
DEFAULT_RECORD_HZ = 15.0


@dataclass(frozen=True)
class GenerationConfig:
    n: int = 32
    seed: int = 0
    record_hz: float = DEFAULT_RECORD_HZ  # must divide the control rate
    k: int = 3  # finite-difference span the report counts tuples for
    only_complete: bool = False  # drop trajectories that missed a subtask


def trajectory_seed(seed: int, index: int) -> int:
    """Independent seeds per trajectory (runs with neighbouring seeds share none)."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])


def generate_demonstrations(world: World, config: GenerationConfig = GenerationConfig(),
                            progress: bool = True) -> tuple[list[Trajectory], dict]:
    """Play ``config.n`` scripted demonstrations; returns the kept trajectories and a report."""
    every = round(1.0 / (world.dt * config.record_hz))
    if every < 1 or abs(every * world.dt * config.record_hz - 1.0) > 1e-6:
        raise SimError(f"record_hz {config.record_hz} must divide the control rate {1 / world.dt:g} Hz")
    demo = Demonstrator(world)
    kept, rows = [], []
    bar = tqdm(range(config.n), desc="demonstrations", unit="demo", disable=not progress)
    for i in bar:
        seed = trajectory_seed(config.seed, i)
        traj = demo.run(seed).every(every)
        tuples = max(0, len(traj.time_s) - config.k)
        row: dict[str, Any] = {"index": i, "seed": seed, "samples": len(traj.time_s), "tuples": tuples,
               "duration_s": float(traj.time_s[-1]), "complete": traj.complete,
               **{s: traj.events[s] is not None for s in SUBTASKS},
               **{f"{s}_s": traj.events[s] for s in SUBTASKS}}
        rows.append(row)
        if traj.complete or not config.only_complete:
            kept.append(traj)
        bar.set_postfix(complete=f"{sum(r['complete'] for r in rows)}/{len(rows)}")
    report = {
        "config": {"n": config.n, "seed": config.seed, "record_hz": config.record_hz, "k": config.k,
                   "only_complete": config.only_complete},
        "sample_period_s": every * world.dt,
        "success_rate": {s: float(np.mean([r[s] for r in rows])) for s in (*SUBTASKS, "complete")},
        "trajectories_written": len(kept),
        "tuples_written": sum(max(0, len(t.time_s) - config.k) for t in kept),
        "trajectories": rows,
    }
    return kept, report
