"""NOAH and NOAH (Loss): a hypernetwork generates a bias-free odd subnetwork.

Features phi(x) in R^w; layer weights W^i(x) = H^i phi(x) + B^i; subnetwork
xdot = W^3(x) tanh(W^2(x) tanh(W^1(x) a)). With an odd activation and no
biases, f(x, -a) = -f(x, a) and f(x, 0) = 0 hold exactly.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from models.layers import Array, ParamSpec, linear, linear_specs, mlp
from models.registry import register
from models.sizes import Sizes
from models.variants.base import Variant


@dataclass(frozen=True)
class NoahSizes(Sizes):
    """``features`` w of phi(x) from ``feature_layers`` tanh layers (state_dim -> w [-> w]),
    and ``subnet_hidden`` h units of the generated subnetwork. One feature layer is the
    paper's network (64,672 decoder parameters on 7-D data, its "approximately 65,000");
    two give 67,024 (the project's maps before sizes were recorded)."""

    features: int = 48
    feature_layers: int = 1
    subnet_hidden: int = 32


class NoahMap(Variant):
    """About 65k decoder parameters with the default sizes, as the paper reports."""

    state_input_layers = (*Variant.state_input_layers, ("dec.phiW0", "dec.phib0"))
    sizes_type = NoahSizes
    sizes: NoahSizes  # an instance of sizes_type (Variant.__init__ checks)
    legacy_sizes = {"feature_layers": 2}

    odd_by_construction = True

    def __init__(self, state_dim: int, action_dim: int, velocity_dim: int, sizes: NoahSizes | None = None) -> None:
        super().__init__(state_dim, action_dim, velocity_dim, sizes)
        ends = np.cumsum([0] + [o * i for o, i in self._subnet_shapes()])
        #: columns of W^i in the stacked product, and the shape of W^i
        self._stacked_columns = [(slice(int(a), int(b)), shape)
                                 for a, b, shape in zip(ends[:-1], ends[1:], self._subnet_shapes())]

    def _subnet_shapes(self) -> list[tuple[int, int]]:
        """(out, in) of the generated layers W^1, W^2, W^3."""
        h = self.sizes.subnet_hidden
        return [(h, self.action_dim), (h, h), (self.velocity_dim, h)]

    def decoder_specs(self) -> dict[str, ParamSpec]:
        w = self.sizes.features
        specs = linear_specs("dec.phi", [self.state_dim] + [w] * self.sizes.feature_layers)
        for i, (n_out, n_in) in enumerate(self._subnet_shapes(), start=1):
            specs[f"dec.H{i}"] = ParamSpec((n_out * n_in, w), w * n_in, constrain_as=(n_out * n_in, w))
            specs[f"dec.B{i}"] = ParamSpec((1, n_out * n_in), n_in, constrain_as=(n_out, n_in))
        return specs

    def layer_weights(self, p: Mapping[str, Array], x: Array, ops: SimpleNamespace) -> list[Array]:
        """W^i(x) for i = 1..3: x (*L, nx) -> list of (*L, out_i, in_i).

        Deployed parameters hold the H^i stacked (see :meth:`deployment_params`), so a
        live call makes one product instead of three; training keeps them apart,
        which measured faster there (no copy per step)."""
        phi = mlp(p, "dec.phi", self.sizes.feature_layers, x, ops, out_activation=True)  # (*L, w)
        lead = x.shape[:-1]
        shapes = self._subnet_shapes()
        if "dec.H_all" not in p:
            return [linear(phi, p[f"dec.H{i}"], p[f"dec.B{i}"]).reshape(*lead, n_out, n_in)
                    for i, (n_out, n_in) in enumerate(shapes, start=1)]
        flat = linear(phi, p["dec.H_all"], p["dec.B_all"])  # (*L, sum of out_i * in_i)
        return [flat[..., cols].reshape(*lead, n_out, n_in) for cols, (n_out, n_in) in self._stacked_columns]

    def deployment_params(self, p: dict[str, Array], x_mean: Array, x_std: Array) -> dict[str, Array]:
        p = super().deployment_params(p, x_mean, x_std)
        stacked = {"dec.H_all": np.concatenate([p[f"dec.H{i}"] for i in (1, 2, 3)], 0),
                   "dec.B_all": np.concatenate([p[f"dec.B{i}"] for i in (1, 2, 3)], 1)}
        return {**p, **stacked}

    def decode(self, p: Mapping[str, Array], x: Array, a: Array, ops: SimpleNamespace) -> Array:
        # The K latent copies of a state share its generated weights.
        w1, w2, w3 = self.layer_weights(p, x, ops)
        z = ops.tanh(ops.matvec(w1, a))  # (*L, K, h)
        z = ops.tanh(ops.matvec(w2, z))
        return ops.matvec(w3, z)  # (*L, K, d)

    def single_kernel(self, p, velocity_scale):
        if "dec.H_all" not in p or self.sizes.feature_layers > 2:  # not the deployed layout, or no kernel
            return None
        from models.kernels import noah_single

        two = self.sizes.feature_layers == 2
        # with one feature layer, the second layer's arguments are unused placeholders of the same types
        second = (p["dec.phiW1"], p["dec.phib1"]) if two else (p["dec.phiW0"], p["dec.phib0"])
        args = (p["dec.phiW0"], p["dec.phib0"], *second, two, p["dec.H_all"], p["dec.B_all"])
        ends = np.array([cols.stop for cols, _ in self._stacked_columns], dtype=np.int64)
        h, d = self.sizes.subnet_hidden, self.velocity_dim
        return lambda x, a: noah_single(x, a, *args, ends, h, d, velocity_scale)


register("noah", NoahMap, display_name="NOAH")
register("noah_loss", NoahMap, odd_loss=True, display_name="NOAH (Loss)")
