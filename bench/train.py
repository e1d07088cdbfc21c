"""Training speed: the project's batched trainer against the plain reference loop.

Measures, in one run on study-sized data (32 trajectories, 9270 tuples):
sample-steps per second (tuples processed per second, summed over ensemble
members) of the reference and of the trainer for one model and for ensembles,
their ratios, and the wall time of complete 500-epoch study maps.
"""

from __future__ import annotations

import time

import numpy as np

from bench.reference_training import train_plain
from models.data import prepare_tuples
from models.memory import freed_memory_retained, retains_freed_memory
from models.synthetic import linear_map_demonstrations, study_sized_lengths
from models.training import TrainConfig, train_ensemble


def _epoch_times(variant: str, splits, members: int, epochs: int) -> list[float]:
    stamps = [time.perf_counter()]
    train_ensemble(variant, [splits] * members, list(range(members)), TrainConfig(epochs=epochs),
                   progress=False, on_epoch=lambda e, loss: stamps.append(time.perf_counter()))
    return list(np.diff(stamps)[1:])  # the first epoch includes set-up


def run(epochs: int = 6, ensembles: tuple[int, ...] = (1, 5, 25), study_epochs: int = 500,
        study_variants: tuple[str, ...] = ("noah", "ae_loss", "scl")) -> dict:
    splits = prepare_tuples(linear_map_demonstrations(32, study_sized_lengths(9270), seed=0))
    x, xdot = splits.train
    n = splits.normalisation
    xn, xdn = (x - n.x_mean) / n.x_std, xdot / n.xdot_scale
    tuples = len(xn)
    # The trainer keeps freed memory in the heap while it trains (models.memory): the
    # reference runs first as a user's loop would, then again inside the same setting,
    # to show how much of the gain that setting alone gives.
    heap_set_before = retains_freed_memory()
    ref_med = float(np.median(train_plain(xn, xdn, epochs)["epoch_seconds"][1:]))
    with freed_memory_retained():
        ref_heap_med = float(np.median(train_plain(xn, xdn, epochs)["epoch_seconds"][1:]))
    result: dict = {
        "data": {"trajectories": 32, "tuples_total": 9270, "tuples_train": tuples},
        "reference": {"variant": "ae", "epoch_s_median": ref_med, "sample_steps_per_s": tuples / ref_med,
                      "heap_retained_freed_memory": heap_set_before,
                      "epoch_s_median_heap_retaining_freed_memory": ref_heap_med},
        "trainer": {},
    }
    print(f"reference plain loop (ae, 1 model): {ref_med:.3f} s/epoch, {tuples / ref_med:,.0f} sample-steps/s"
          f"{' (heap setting already on)' if heap_set_before else ''}; with the trainer's heap setting "
          f"{ref_heap_med:.3f} s/epoch")
    for m in ensembles:
        med = float(np.median(_epoch_times("ae", splits, m, epochs)))
        rate = m * tuples / med
        result["trainer"][f"ae_x{m}"] = {"members": m, "epoch_s_median": med, "sample_steps_per_s": rate,
                                         "ratio_vs_reference": rate / result["reference"]["sample_steps_per_s"]}
        print(f"trainer ae x{m:<3d} {med:.3f} s/epoch, {rate:,.0f} sample-steps/s, "
              f"{rate / result['reference']['sample_steps_per_s']:.1f}x the reference")
    result["study_map"] = {}
    for v in study_variants:
        t0 = time.perf_counter()
        member = train_ensemble(v, [splits], [0], TrainConfig(epochs=study_epochs), progress=True)[0]
        wall = time.perf_counter() - t0
        result["study_map"][v] = {"epochs": study_epochs, "seconds": wall, "validation_mse": member.validation_mse}
        print(f"study map {v:10s} {study_epochs} epochs on 9270 tuples: {wall:.1f} s")
    return result
