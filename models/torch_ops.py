"""The torch side of :mod:`models.layers`: its ops on tensors, and the members'
initialisation. Only training imports it, so the deployment form stays NumPy."""

from __future__ import annotations

import math
from collections.abc import Mapping
from types import SimpleNamespace

import torch

from models.layers import ParamSpec


def _torch_matvec(w: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
    # A product and a sum over the last axis: for many tiny matrices its backward
    # measured 2-5x faster than torch's batched matmul on this CPU.
    return (w.unsqueeze(-3) * z.unsqueeze(-2)).sum(-1)


TORCH_OPS = SimpleNamespace(
    tanh=torch.tanh,
    matvec=_torch_matvec,
    cat=lambda xs, axis: torch.cat(xs, dim=axis),
    sum_keep=lambda x, axis: x.sum(axis, keepdim=True),
    expand=lambda x, shape: x.expand(*shape),
)


def init_params(specs: Mapping[str, ParamSpec], seeds: list[int]) -> dict[str, torch.Tensor]:
    """Initialise each member from its own seed, so a seed's weights do not depend
    on which other members share the ensemble. Returns float32 tensors (M, *shape)."""
    out: dict[str, torch.Tensor] = {}
    members = []
    for seed in seeds:
        g = torch.Generator().manual_seed(int(seed))
        members.append({
            name: (torch.rand(spec.shape, generator=g) * 2 - 1) / math.sqrt(spec.fan_in)
            for name, spec in specs.items()
        })
    for name in specs:
        out[name] = torch.stack([m[name] for m in members])
    return out
