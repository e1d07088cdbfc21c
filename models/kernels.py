"""Compiled forward passes of the deployed maps for one (x, a), the live loop's call.

On arrays this small NumPy's per-call dispatch dominates, so these numba kernels do a
deployed map's arithmetic in one compiled call, each mirroring its variant's NumPy
deployment form line for line (the tests compare the two); batches keep the NumPy path.
Weights are as deployed (``DeployedMap``); with ``fastmath`` results agree with NumPy's to
float32 rounding, and compiled code is cached beside this file.
The figures and the weights' layout: docs/performance.md, "models/kernels.py".
"""

from __future__ import annotations

import numpy as np
from numba import njit

EPS = 1e-12  # as models.variants.scl.EPS


@njit(cache=True, fastmath=True)
def dense(x, w, b, tanh):  # pragma: no cover - compiled
    """w @ x + b[0], then tanh if ``tanh``: x (in,), w (out, in), b (1, out) -> (out,)."""
    n_out, n_in = w.shape
    out = b[0].copy()
    for j in range(n_in):
        xj = x[j]
        for i in range(n_out):
            out[i] += w[i, j] * xj
    if tanh:
        for i in range(n_out):
            out[i] = np.tanh(out[i])
    return out


@njit(cache=True, fastmath=True)
def matvec(w, x):  # pragma: no cover - compiled
    """w @ x for a C-ordered w (out, in) and x (in,)."""
    n_out, n_in = w.shape
    out = np.zeros(n_out, dtype=x.dtype)
    for i in range(n_out):
        acc = out[i]
        for j in range(n_in):
            acc += w[i, j] * x[j]
        out[i] = acc
    return out


@njit(cache=True, fastmath=True)
def mlp3(x, w0, b0, w1, b1, w2, b2):  # pragma: no cover - compiled
    """Three dense layers, tanh after the first two (models.layers.mlp with 3 layers)."""
    return dense(dense(dense(x, w0, b0, True), w1, b1, True), w2, b2, False)


@njit(cache=True, fastmath=True)
def ae_single(x, a, w0, b0, w1, b1, w2, b2, scale):  # pragma: no cover - compiled
    """AE: MLP(concat(x, a)) * scale."""
    xa = np.empty(x.shape[0] + a.shape[0], dtype=x.dtype)
    xa[:x.shape[0]] = x
    xa[x.shape[0]:] = a
    return mlp3(xa, w0, b0, w1, b1, w2, b2) * scale


@njit(cache=True, fastmath=True)
def scl_single(x, a, w0, b0, w1, b1, w2, b2, scale, d, n):  # pragma: no cover - compiled
    """SCL: Q a, Q the Gram-Schmidt columns of diag(scale) phi(x) (models.variants.scl)."""
    m = mlp3(x, w0, b0, w1, b1, w2, b2)  # (d * n,), row-major d x n
    q = np.empty((d, n), dtype=m.dtype)
    for i in range(d):
        for j in range(n):
            q[i, j] = m[i * n + j] * scale[i]
    for j in range(n):  # v_j minus its part along each earlier (already unit) column
        for k in range(j):
            dot = q[0, k] * q[0, j]
            for i in range(1, d):
                dot += q[i, k] * q[i, j]
            for i in range(d):
                q[i, j] -= dot * q[i, k]
        sq = q[0, j] * q[0, j]
        for i in range(1, d):
            sq += q[i, j] * q[i, j]
        norm = sq ** 0.5 + EPS
        for i in range(d):
            q[i, j] /= norm
    out = np.zeros(d, dtype=m.dtype)
    for i in range(d):
        for j in range(n):
            out[i] += q[i, j] * a[j]
    return out


@njit(cache=True, fastmath=True)
def noah_single(x, a, pw0, pb0, pw1, pb1, two_layers, h_all, b_all, ends, h, d, scale):  # pragma: no cover
    """NOAH: W^3 tanh(W^2 tanh(W^1 a)) * scale with W^i(x) = H^i phi(x) + B^i
    (models.variants.noah; ``ends``: where W^1, W^2, W^3 end in the stacked product);
    phi has one tanh layer (pw0, pb0), or two when ``two_layers`` (then pw1, pb1 too)."""
    phi = dense(x, pw0, pb0, True)
    if two_layers:
        phi = dense(phi, pw1, pb1, True)
    flat = dense(phi, h_all, b_all, False)
    na = a.shape[0]
    z1 = np.tanh(matvec(flat[0:ends[0]].reshape((h, na)), a))
    z2 = np.tanh(matvec(flat[ends[0]:ends[1]].reshape((h, h)), z1))
    return matvec(flat[ends[1]:ends[2]].reshape((d, h)), z2) * scale
