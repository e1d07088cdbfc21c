"""Lipschitz bound on weight matrices after Gouk et al. (2021).

After each optimiser step every constrained matrix is projected,
``W <- W / max(1, ||W||_2 / bound)``, with the spectral norm ||W||_2 estimated
by power iteration whose vectors persist across steps (so one iteration per
step converges as training goes). :func:`project_exact` uses the SVD and is
applied once after the last step, so the final weights meet the bound exactly.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import torch
from numba import njit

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
        if self.iterations < 1:
            raise ValueError(f"need at least one power iteration per step, got {iterations}")
        self._views: dict[str, tuple[int, int]] = {
            n: s.constrain_as for n, s in specs.items() if s.constrain_as is not None}
        m = next(iter(params.values())).shape[0]
        seeds = list(range(m)) if seeds is None else list(seeds)
        if len(seeds) != m:
            raise ValueError(f"need one seed per member, got {len(seeds)} seeds for {m} members")
        gens = [torch.Generator().manual_seed(START_VECTOR_SEED_OFFSET + int(s)) for s in seeds]
        self._u: dict[str, np.ndarray] = {}
        for name, (rows, _) in self._views.items():
            u = torch.stack([torch.randn(rows, generator=g) for g in gens])
            self._u[name] = (u / u.norm(dim=1, keepdim=True)).numpy()  # (M, rows) float32

    def project(self, params: Mapping[str, torch.Tensor]) -> None:
        """One power-iteration estimate per matrix, then the projection (in place).

        A compiled loop over the members' matrices: as about 50 small torch calls it
        took 0.4 ms (AE) to 0.8 ms (NOAH) of a 4.5 ms training step, nearly all call
        overhead; the arithmetic is about 0.3 MFLOP per member."""
        for name, (rows, cols) in self._views.items():
            w = params[name].detach().view(-1, rows, cols).numpy()  # shares the parameter's memory
            _power_iterate_and_project(w, self._u[name], self.bound, self.iterations)

    @torch.no_grad()
    def project_exact(self, params: Mapping[str, torch.Tensor]) -> None:
        """Exact projection by the largest singular value."""
        for name in self._views:
            w = params[name].view(-1, *self._views[name])
            sigma = torch.linalg.matrix_norm(w.double(), ord=2).float()
            w.div_(torch.clamp(sigma / self.bound, min=1.0).view(-1, 1, 1))


@njit(cache=True, fastmath=True)
def _power_iterate_and_project(w, u, bound, iterations):  # pragma: no cover - compiled
    """For each member m: ``iterations`` power iterations on w[m] (rows, cols) from
    u[m] (rows,), which keeps the last left vector; then w[m] /= max(1, sigma / bound)
    with sigma = ||w[m] v|| the estimate of ||w[m]||_2. w (M, rows, cols) float32,
    C-ordered, and u change in place; sums accumulate in float64."""
    n_members, rows, cols = w.shape
    v = np.empty(cols, dtype=np.float64)
    for m in range(n_members):
        sigma = 0.0
        for _ in range(iterations):
            v[:] = 0.0
            for i in range(rows):  # v = W^T u, row by row (contiguous reads)
                ui = u[m, i]
                for j in range(cols):
                    v[j] += w[m, i, j] * ui
            norm = np.sqrt(np.sum(v * v)) + 1e-12
            v /= norm
            sq = 0.0
            for i in range(rows):  # u = W v / ||W v||
                acc = 0.0
                for j in range(cols):
                    acc += w[m, i, j] * v[j]
                u[m, i] = acc
                sq += acc * acc
            sigma = np.sqrt(sq)
            for i in range(rows):
                u[m, i] /= sigma + 1e-12
        scale = sigma / bound
        if scale > 1.0:
            for i in range(rows):
                for j in range(cols):
                    w[m, i, j] /= scale


def spectral_norms(specs: Mapping[str, ParamSpec], params: Mapping) -> dict[str, float]:
    """||W||_2 of every constrained matrix of one member (NumPy or torch params without member axis)."""
    out = {}
    for name, spec in specs.items():
        if spec.constrain_as is not None:
            w = np.asarray(params[name], dtype=np.float64).reshape(spec.constrain_as)
            out[name] = float(np.linalg.norm(w, ord=2))
    return out
