"""SCL: state-conditioned linear, f(x, a) = phi(x) a.

At deployment the columns of the velocity-space matrix diag(s) phi(x) are
orthonormalised by Gram-Schmidt, so each latent axis moves the robot along a
unit direction and the two directions are orthogonal.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import SimpleNamespace

from models.layers import Array, ParamSpec, linear_specs, mlp
from models.registry import register
from models.sizes import Sizes
from models.variants.base import Variant

EPS = 1e-12


@dataclass(frozen=True)
class SclSizes(Sizes):
    """phi: ``layers`` dense layers, ``hidden`` tanh units."""

    hidden: int = 256
    layers: int = 3


def gram_schmidt(m: Array, ops: SimpleNamespace) -> Array:
    """Orthonormalise the columns of m: (..., d, n) -> Q (..., d, n), classical
    Gram-Schmidt column by column (m = Q R with R = Q^T m upper triangular).
    Inner products are written as matmuls, the cheapest call on tiny arrays."""
    q_cols: list[Array] = []
    for j in range(m.shape[-1]):
        v = m[..., j:j + 1]  # (..., d, 1)
        for q in q_cols:
            v = v - (q.mT @ v) * q
        q_cols.append(v / ((v.mT @ v) ** 0.5 + EPS))
    return q_cols[0] if len(q_cols) == 1 else ops.cat(q_cols, -1)


class StateConditionedLinearMap(Variant):
    """phi(x): by default three layers of 256 tanh units giving a d x n matrix (about 71k parameters)."""

    state_input_layers = (*Variant.state_input_layers, ("dec.W0", "dec.b0"))
    sizes_type = SclSizes
    sizes: SclSizes  # an instance of sizes_type (Variant.__init__ checks)

    odd_by_construction = True

    def decoder_specs(self) -> dict[str, ParamSpec]:
        z = self.sizes
        sizes = [self.state_dim] + [z.hidden] * (z.layers - 1) + [self.velocity_dim * self.action_dim]
        return linear_specs("dec.", sizes)

    def matrix(self, p: Mapping[str, Array], x: Array, ops: SimpleNamespace) -> Array:
        """phi(x): (*L, nx) -> (*L, d, n), in normalised velocity units."""
        return mlp(p, "dec.", self.sizes.layers, x, ops).reshape(*x.shape[:-1], self.velocity_dim, self.action_dim)

    def decode(self, p: Mapping[str, Array], x: Array, a: Array, ops: SimpleNamespace) -> Array:
        return ops.matvec(self.matrix(p, x, ops), a)

    def deployed_matrix(self, p: Mapping[str, Array], x: Array, ops: SimpleNamespace,
                        velocity_scale: Array) -> Array:
        """Q (*L, d, n): the columns of diag(s) phi(x), orthonormalised, in data units."""
        return gram_schmidt(self.matrix(p, x, ops) * velocity_scale.reshape(-1, 1), ops)

    def decode_deployed(self, p, x, a, ops, velocity_scale):
        return a @ self.deployed_matrix(p, x, ops, velocity_scale).mT  # Q a, data units

    def deployed_latent(self, p, x, a, ops, velocity_scale):
        # a' = R a with R = Q^T diag(s) phi(x): then Q a' = diag(s) phi(x) a.
        scaled = self.matrix(p, x, ops) * velocity_scale.reshape(-1, 1)
        q = gram_schmidt(scaled, ops)
        return (q.mT @ scaled @ a.mT).mT

    def single_kernel(self, p, velocity_scale):
        if self.sizes.layers != 3:  # the kernel is written for three layers
            return None
        from models.kernels import scl_single

        args = tuple(p[f"dec.{k}{i}"] for i in range(3) for k in ("W", "b"))
        d, n = self.velocity_dim, self.action_dim
        return lambda x, a: scl_single(x, a, *args, velocity_scale, d, n)


register("scl", StateConditionedLinearMap, display_name="SCL")
