"""The reference: a plain PyTorch training loop for one ``ae`` map.

One nn.Module, a DataLoader over batches of 256, Adam, and the spectral-norm
projection by ``torch.linalg.matrix_norm(ord=2)`` after every step: the loop
one would write first. Same architecture and loss as the project's ``ae``.
"""

from __future__ import annotations

import time

import numpy as np
import torch
from torch import nn
from torch.utils.data import DataLoader, TensorDataset

from models.variants.ae import AutoencoderSizes

ENCODER_HIDDEN, HIDDEN = AutoencoderSizes().encoder_hidden, AutoencoderSizes().hidden


def _mlp(sizes: list[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
        layers.append(nn.Linear(a, b))
        if i < len(sizes) - 2:
            layers.append(nn.Tanh())
    return nn.Sequential(*layers)


class PlainAE(nn.Module):
    def __init__(self, nx: int, na: int, nd: int) -> None:
        super().__init__()
        self.enc = _mlp([nx + nd, ENCODER_HIDDEN, ENCODER_HIDDEN, na])
        self.dec = _mlp([nx + na, HIDDEN, HIDDEN, nd])

    def forward(self, x: torch.Tensor, xdot: torch.Tensor) -> torch.Tensor:
        a = self.enc(torch.cat([x, xdot], -1))
        return self.dec(torch.cat([x, a], -1))


def train_plain(x: np.ndarray, xdot: np.ndarray, epochs: int, bound: float = 5.0, seed: int = 0) -> dict:
    """Train PlainAE on normalised arrays (N, nx), (N, nd); returns seconds per epoch."""
    torch.manual_seed(seed)
    model = PlainAE(x.shape[1], 2, xdot.shape[1])
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    loader = DataLoader(TensorDataset(torch.from_numpy(x).float(), torch.from_numpy(xdot).float()),
                        batch_size=256, shuffle=True)
    weights = [m.weight for m in model.modules() if isinstance(m, nn.Linear)]
    times = []
    for _ in range(epochs):
        t0 = time.perf_counter()
        for xb, xdb in loader:
            loss = 0.5 * ((xdb - model(xb, xdb)) ** 2).sum(-1).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
            with torch.no_grad():
                for w in weights:
                    w.div_(torch.clamp(torch.linalg.matrix_norm(w, ord=2) / bound, min=1.0))
        times.append(time.perf_counter() - t0)
    return {"epoch_seconds": times, "final_loss": float(loss.detach())}
