"""The fast trainer: M models (seeds, or tasks of equal size) as one batched ensemble.

The loss per member is ``0.5 ||xdot - f(x, g(x, xdot))||^2`` in normalised
units, plus for the ``_loss`` variants the odd regulariser
``||-xdot - f(x, -a)||^2 + ||f(x, g(x, 0))||^2 + ||g(x, 0)||^2``: the mirrored
and zero-velocity tuples share the state features of the mini-batch. Adam
(lr 1e-3, batch 256) updates every member independently (it is elementwise),
and the Lipschitz projection follows every step. AE and AE (Loss) compute the
same loss and gradients by hand (:mod:`models.autoencoder_step`); the other
variants use autograd on :func:`loss_terms`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np
import torch
from tqdm.auto import tqdm

from models.autoencoder_step import AutoencoderStep
from models.data import TupleSplits
from models.lipschitz import SpectralProjector
from models.memory import freed_memory_retained
from models.registry import make_variant
from models.sizes import Sizes
from models.torch_ops import TORCH_OPS, init_params
from models.variants.base import Variant

SHUFFLE_SEED_OFFSET = 7919  # keeps the shuffle stream apart from the init stream of a seed


@dataclass(frozen=True)
class TrainConfig:
    """Hyper-parameters of one training run (the paper's defaults)."""

    epochs: int = 500
    batch_size: int = 256
    lr: float = 1e-3
    lipschitz_bound: float | None = 5.0  # per weight matrix; None switches the projection off
    power_iterations: int = 1
    odd_weight: float = 1.0
    action_dim: int = 2  # latent actions: the joystick's two axes

    def __post_init__(self) -> None:
        if self.epochs < 1 or self.batch_size < 1 or self.lr <= 0:
            raise ValueError(f"epochs and batch_size must be >= 1 and lr > 0, got {self}")

    def to_json(self) -> dict:
        return asdict(self)


@dataclass
class TrainedMember:
    """One trained model: float32 parameters without the member axis, and its scores."""

    variant: Variant
    seed: int
    params: dict[str, np.ndarray]
    splits: TupleSplits
    config: TrainConfig
    validation_mse: float  # training units (splits.preprocessing.units()), mean over tuples and dimensions
    test_mse: float
    train_seconds: float  # wall time of the whole ensemble run


def _normalised(splits: TupleSplits, part: str) -> tuple[torch.Tensor, torch.Tensor]:
    x, xdot = getattr(splits, part)
    n = splits.normalisation
    return (torch.from_numpy((x - n.x_mean) / n.x_std).float(),
            torch.from_numpy(xdot / n.xdot_scale).float())


def _stack(members: list[TupleSplits], part: str) -> tuple[torch.Tensor, torch.Tensor]:
    """(M, N, dim) tensors; one shared copy (expanded, no memory) when all members share data."""
    if all(s is members[0] for s in members):
        x, xd = _normalised(members[0], part)
        m = len(members)
        return x.expand(m, *x.shape), xd.expand(m, *xd.shape)
    pairs = [_normalised(s, part) for s in members]
    sizes = {len(p[0]) for p in pairs}
    if len(sizes) != 1:
        raise ValueError(f"ensemble members need equal {part} sizes, got {sorted(sizes)}")
    return torch.stack([p[0] for p in pairs]), torch.stack([p[1] for p in pairs])


def loss_terms(variant: Variant, p: dict[str, torch.Tensor], x: torch.Tensor, xdot: torch.Tensor,
               odd_weight: float) -> torch.Tensor:
    """Loss per member: x (M, B, nx), xdot (M, B, d) -> (M,)."""
    ops = TORCH_OPS
    if not variant.odd_loss:
        a = variant.encode(p, x, xdot, ops)
        f = variant.decode(p, x, a.unsqueeze(2), ops)[:, :, 0]
        return 0.5 * ((xdot - f) ** 2).sum(-1).mean(-1)
    b = x.shape[1]
    both = variant.encode(p, torch.cat([x, x], 1), torch.cat([xdot, torch.zeros_like(xdot)], 1), ops)
    a, a0 = both[:, :b], both[:, b:]
    if variant.odd_by_construction:
        # f(x, -a) = -f(x, a) exactly (NOAH (Loss)): a third fewer decodes, the same loss
        f = variant.decode(p, x, torch.stack([a, a0], 2), ops)  # (M, B, 2, d)
        f_a, f_mirrored, f_zero = f[:, :, 0], -f[:, :, 0], f[:, :, 1]
    else:
        f = variant.decode(p, x, torch.stack([a, -a, a0], 2), ops)  # (M, B, 3, d)
        f_a, f_mirrored, f_zero = f[:, :, 0], f[:, :, 1], f[:, :, 2]
    recon = 0.5 * ((xdot - f_a) ** 2).sum(-1).mean(-1)
    odd = (((-xdot - f_mirrored) ** 2).sum(-1) + (f_zero ** 2).sum(-1) + (a0 ** 2).sum(-1)).mean(-1)
    return recon + odd_weight * odd


@torch.no_grad()
def reconstruction_mse(variant: Variant, p: dict[str, torch.Tensor], x: torch.Tensor,
                       xdot: torch.Tensor, chunk: int = 4096) -> torch.Tensor:
    """Mean squared error of f(x, g(x, xdot)) per member, normalised units: -> (M,)."""
    total = torch.zeros(x.shape[0], dtype=torch.float64)
    for s in range(0, x.shape[1], chunk):
        xb, xdb = x[:, s:s + chunk], xdot[:, s:s + chunk]
        a = variant.encode(p, xb, xdb, TORCH_OPS)
        f = variant.decode(p, xb, a.unsqueeze(2), TORCH_OPS)[:, :, 0]
        total += ((xdb - f) ** 2).sum((1, 2)).double()
    return total / (x.shape[1] * x.shape[2])


def _flat_leaves(init: dict[str, torch.Tensor]) -> tuple[dict[str, torch.Tensor], torch.Tensor]:
    """The parameters as leaf views into one flat buffer, and their .grad as views into
    the buffer's .grad, so that Adam updates all of them in one fused kernel and zeroing
    every gradient is one fill. Backward adds into the existing grads in place.
    (Per parameter, Adam and zeroing cost 0.4 ms of a 4.5 ms AE (Loss) step: call overhead.)
    Returns (params by name, the flat buffer to optimise)."""
    total = sum(t.numel() for t in init.values())
    flat, grad = torch.empty(total), torch.zeros(total)
    params, start = {}, 0
    for name, t in init.items():
        view = flat[start:start + t.numel()].view(t.shape)
        view.copy_(t)
        params[name] = view.requires_grad_()
        view.grad = grad[start:start + t.numel()].view(t.shape)
        start += t.numel()
    flat.grad = grad
    return params, flat


def train_ensemble(variant_id: str, members: list[TupleSplits], seeds: list[int],
                   config: TrainConfig = TrainConfig(), progress: bool = True,
                   on_epoch: Callable[[int, float], None] | None = None,
                   sizes: Sizes | None = None) -> list[TrainedMember]:
    """Train one model per (data, seed) pair as a single batched ensemble.

    members: the data of each member (the same object repeated for seeds on one task);
    seeds: one per member, it fixes the initialisation and the shuffling;
    on_epoch(epoch, mean_loss): called after every epoch (for progress reports);
    sizes: the variant's network sizes (None: its defaults, :mod:`models.sizes`).
    """
    if len(members) != len(seeds) or not members:
        raise ValueError(f"need one seed per member, got {len(members)} members and {len(seeds)} seeds")
    with freed_memory_retained():  # reuse freed activations instead of page-faulting fresh ones each step
        return _train_batched(variant_id, members, seeds, config, progress, on_epoch, sizes)


def _train_batched(variant_id: str, members: list[TupleSplits], seeds: list[int], config: TrainConfig,
                   progress: bool, on_epoch: Callable[[int, float], None] | None,
                   sizes: Sizes | None) -> list[TrainedMember]:
    """The training loop of :func:`train_ensemble`, its arguments checked."""
    first = members[0]
    variant = make_variant(variant_id, first.train[0].shape[1], config.action_dim, first.train[1].shape[1],
                           sizes)
    specs = variant.param_specs()
    params, flat = _flat_leaves(init_params(specs, seeds))
    opt = torch.optim.Adam([flat], lr=config.lr, fused=True)
    # AE and AE (Loss): the same loss and gradients with a hand-written backward (17% faster)
    by_hand = AutoencoderStep(variant, params, config.odd_weight) if AutoencoderStep.supports(variant) else None
    projector = (SpectralProjector(specs, params, config.lipschitz_bound, config.power_iterations,
                                   seeds=seeds) if config.lipschitz_bound else None)
    x, xdot = _stack(members, "train")
    m, n = x.shape[0], x.shape[1]
    rows = torch.arange(m).unsqueeze(1)
    shufflers = [torch.Generator().manual_seed(int(s) + SHUFFLE_SEED_OFFSET) for s in seeds]
    start = time.perf_counter()
    bar = tqdm(range(config.epochs), desc=f"train {variant_id} x{m}", unit="epoch",
               disable=not progress, leave=False)
    for epoch in bar:
        perm = torch.stack([torch.randperm(n, generator=g) for g in shufflers])  # (M, N)
        x_epoch, xdot_epoch = x[rows, perm], xdot[rows, perm]  # shuffled once: batches are views
        epoch_loss = 0.0
        for s in range(0, n, config.batch_size):
            xb, xdb = x_epoch[:, s:s + config.batch_size], xdot_epoch[:, s:s + config.batch_size]
            if by_hand is not None:
                loss = by_hand(xb, xdb).sum()  # writes every .grad
            else:
                loss = loss_terms(variant, params, xb, xdb, config.odd_weight).sum()
                assert flat.grad is not None  # _flat_leaves gave it its buffer
                flat.grad.zero_()  # not opt.zero_grad(), which would unlink the parameters' grads
                loss.backward()
            opt.step()
            if projector is not None:
                projector.project(params)
            epoch_loss += float(loss.detach()) * xb.shape[1]
        mean_loss = epoch_loss / (n * m)
        bar.set_postfix(loss=f"{mean_loss:.4g}", refresh=False)
        if on_epoch is not None:
            on_epoch(epoch, mean_loss)
    if projector is not None:
        projector.project_exact(params)
    elapsed = time.perf_counter() - start
    val = reconstruction_mse(variant, params, *_stack(members, "validation"))
    test = reconstruction_mse(variant, params, *_stack(members, "test"))
    return [TrainedMember(variant, int(seed), {k: v[i].detach().numpy().copy() for k, v in params.items()},
                          splits, config, float(val[i]), float(test[i]), elapsed)
            for i, (seed, splits) in enumerate(zip(seeds, members))]
