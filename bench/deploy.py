"""Deployment latency: one (x, a) through a deployed map, per variant.

The reference is the trained PyTorch module called on the same single tuple,
so the ratio shows what the NumPy deployment form buys in the 60 Hz loop.
"""

from __future__ import annotations

import time

import numpy as np
import torch

from models.data import prepare_tuples
from models.deploy import deploy
from models.registry import known_variants
from models.synthetic import linear_map_demonstrations
from models.torch_ops import TORCH_OPS
from models.training import TrainConfig, train_ensemble


def _median_call_us(fn, repeats: int = 2000, rounds: int = 7) -> float:
    for _ in range(200):
        fn()
    per_round = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        for _ in range(repeats):
            fn()
        per_round.append((time.perf_counter() - t0) / repeats * 1e6)
    return float(np.median(per_round))


def run(variants: list[str] | None = None) -> dict:
    splits = prepare_tuples(linear_map_demonstrations(8, 100, seed=0))
    x = splits.test[0][:1]
    out = {}
    for v in variants or known_variants():
        member = train_ensemble(v, [splits], [0], TrainConfig(epochs=1), progress=False)[0]
        m = deploy(member, np.float32)  # as load_map() gives it to the live loop
        a = m.latent_from_stick(np.array([[0.5, -0.3]]))
        deployed = _median_call_us(lambda: m(x, a))
        p = {k: torch.from_numpy(val) for k, val in member.params.items()}
        xt = torch.from_numpy(x).float()
        at = torch.from_numpy(a).float()[:, None]
        with torch.inference_mode():
            ref = _median_call_us(lambda: member.variant.decode(p, xt, at, TORCH_OPS), repeats=500)
        out[v] = {"deployed_us": deployed, "torch_module_us": ref, "speedup": ref / deployed}
        print(f"{v:10s} deployed map {deployed:6.1f} us per (x, a); torch module {ref:6.1f} us; "
              f"{ref / deployed:.1f}x")
    return out
