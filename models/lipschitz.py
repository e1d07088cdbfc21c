"""Lipschitz bound on weight matrices after Gouk et al. (2021).

After each optimiser step every constrained matrix is projected,
``W <- W / max(1, ||W||_2 / bound)``, with the spectral norm ||W||_2 estimated
by power iteration whose vectors persist across steps (so one iteration per
step converges as training goes). :func:`project_exact` uses the SVD and is
applied once after the last step, so the final weights meet the bound exactly.
"""

from __future__ import annotations

from typing import Mapping

import torch

from models.layers import ParamSpec

START_VECTOR_SEED_OFFSET = 104729  # keeps the start vectors apart from a seed's init and shuffle streams


class SpectralProjector:
    """Projects the constrained parameters of an M-member ensemble in place."""

    def __init__(self, specs: Mapping[str, ParamSpec], params: Mapping[str, torch.Tensor],
                 bound: float, iterations: int = 1, seeds: list[int] | None = None) -> None:
        """seeds: one per member, for the start vectors of its power iterations
        (so a member trains alike whichever members share its ensemble); default 0, 1, ..."""
        if bound <= 0:
            raise ValueError(f"Lipschitz bound must be positive, got {bound}")
        self.bound = float(bound)
        self.iterations = int(iterations)
        self._views: dict[str, tuple[int, int]] = {
            n: s.constrain_as for n, s in specs.items() if s.constrain_as is not None}
        m = next(iter(params.values())).shape[0]
        seeds = list(range(m)) if seeds is None else list(seeds)
        if len(seeds) != m:
            raise ValueError(f"need one seed per member, got {len(seeds)} seeds for {m} members")
        gens = [torch.Generator().manual_seed(START_VECTOR_SEED_OFFSET + int(s)) for s in seeds]
        self._u: dict[str, torch.Tensor] = {}
        for name, (rows, _) in self._views.items():
            u = torch.stack([torch.randn(rows, 1, generator=g) for g in gens])
            self._u[name] = u / u.norm(dim=1, keepdim=True)  # (M, rows, 1)

    def _matrix(self, params: Mapping[str, torch.Tensor], name: str) -> torch.Tensor:
        rows, cols = self._views[name]
        return params[name].view(-1, rows, cols)

    @torch.no_grad()
    def project(self, params: Mapping[str, torch.Tensor]) -> None:
        """One power-iteration estimate per matrix, then the projection (in place).
        Written with few calls: their overhead, not arithmetic, dominates here."""
        for name in self._views:
            w = self._matrix(params, name)  # (M, rows, cols)
            u = self._u[name]  # (M, rows, 1)
            for _ in range(self.iterations):
                v = w.mT @ u  # (M, cols, 1)
                v /= torch.linalg.vector_norm(v, dim=1, keepdim=True) + 1e-12
                wv = w @ v  # (M, rows, 1); ||wv|| estimates ||W||_2
                sigma = torch.linalg.vector_norm(wv, dim=1, keepdim=True)
                u = wv / (sigma + 1e-12)
            self._u[name] = u
            w /= (sigma / self.bound).clamp_(min=1.0)

    @torch.no_grad()
    def project_exact(self, params: Mapping[str, torch.Tensor]) -> None:
        """Exact projection by the largest singular value."""
        for name in self._views:
            w = self._matrix(params, name)
            sigma = torch.linalg.matrix_norm(w.double(), ord=2).float()
            w.div_(torch.clamp(sigma / self.bound, min=1.0).view(-1, 1, 1))


def spectral_norms(specs: Mapping[str, ParamSpec], params: Mapping) -> dict[str, float]:
    """||W||_2 of every constrained matrix of one member (NumPy or torch params without member axis)."""
    import numpy as np

    out = {}
    for name, spec in specs.items():
        if spec.constrain_as is not None:
            w = np.asarray(params[name], dtype=np.float64).reshape(spec.constrain_as)
            out[name] = float(np.linalg.norm(w, ord=2))
    return out
