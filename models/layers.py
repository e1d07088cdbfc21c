"""Ensemble-batched building blocks shared by the variants.

In training every parameter carries a leading *member* axis M, so that one
forward pass trains M independent models at once (seeds, or tasks with equal
data sizes); deployed parameters have no member axis. The same functions run on
``torch.Tensor`` for training and on ``numpy.ndarray`` for deployment: they use
only ``@``, ``.mT``, ``reshape`` and the ``ops`` given; ``ops.matvec(w, z)``
applies per-tuple matrices w (*L, out, in) to K vectors z (*L, K, in) -> (*L, K, out).
This module does not import torch (a live session's worker never loads it); the
torch ops and the initialisation are in :mod:`models.torch_ops`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import numpy as np

Array = Any  # torch.Tensor or numpy.ndarray with the same layout

NUMPY_OPS = SimpleNamespace(
    tanh=np.tanh,
    matvec=lambda w, z: z @ w.mT,
    cat=lambda xs, axis: np.concatenate(xs, axis=axis),
    sum_keep=lambda x, axis: x.sum(axis, keepdims=True),
    expand=np.broadcast_to,
)


@dataclass(frozen=True)
class ParamSpec:
    """Shape and initialisation of one parameter (without the member axis).

    ``fan_in`` sets the uniform init bound 1/sqrt(fan_in) (PyTorch's Linear
    default); ``constrain_as`` is the (rows, cols) matrix view whose spectral
    norm the Lipschitz projection bounds, or None for unconstrained (biases).
    """

    shape: tuple[int, ...]
    fan_in: int
    constrain_as: tuple[int, int] | None = None


def linear_specs(prefix: str, sizes: list[int]) -> dict[str, ParamSpec]:
    """Specs of an MLP with layer sizes ``sizes`` (inputs first): W{i} (out, in), b{i} (1, out)."""
    specs: dict[str, ParamSpec] = {}
    for i, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:])):
        specs[f"{prefix}W{i}"] = ParamSpec((n_out, n_in), n_in, constrain_as=(n_out, n_in))
        specs[f"{prefix}b{i}"] = ParamSpec((1, n_out), n_in)
    return specs


def linear(h: Array, w: Array, b: Array) -> Array:
    """h @ w.T + b over the last axis.

    With a member axis (training), w is (M, out, in), b (M, 1, out) and h (M, ..., in);
    without it (deployment), w is (out, in), b (1, out) and h (..., in). Batched torch
    tensors add the bias inside the product (``baddbmm``: one pass over the output less)."""
    if w.ndim == 2:
        return h @ w.mT + b
    lead = h.shape[:-1]
    h3 = h.reshape(w.shape[0], -1, h.shape[-1])
    if not isinstance(h3, np.ndarray):  # a torch tensor: torch is loaded already
        import torch

        return torch.baddbmm(b, h3, w.mT).reshape(*lead, w.shape[-2])
    return (h3 @ w.mT + b).reshape(*lead, w.shape[-2])


def mlp(p: Mapping[str, Array], prefix: str, n_layers: int, h: Array, ops: SimpleNamespace,
        out_activation: bool = False) -> Array:
    """An MLP with tanh between layers over the last axis: (..., in) -> (..., out)."""
    for i in range(n_layers):
        h = linear(h, p[f"{prefix}W{i}"], p[f"{prefix}b{i}"])
        if i < n_layers - 1 or out_activation:
            h = ops.tanh(h)
    return h


def count_params(specs: Mapping[str, ParamSpec], prefix: str = "") -> int:
    """Number of scalar parameters of one member whose names start with ``prefix``."""
    return sum(math.prod(s.shape) for n, s in specs.items() if n.startswith(prefix))

