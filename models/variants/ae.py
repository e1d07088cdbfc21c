"""AE and AE (Loss): the decoder is an MLP on concat(x, a)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import SimpleNamespace

from models.layers import Array, ParamSpec, linear_specs, mlp
from models.registry import register
from models.sizes import Sizes
from models.variants.base import Variant


@dataclass(frozen=True)
class AutoencoderSizes(Sizes):
    """The decoder MLP: ``layers`` dense layers, ``hidden`` tanh units."""

    hidden: int = 256
    layers: int = 3


class AutoencoderMap(Variant):
    """f(x, a) = MLP(concat(x, a)), by default three layers of 256 tanh units (about 70k parameters)."""

    state_input_layers = (*Variant.state_input_layers, ("dec.W0", "dec.b0"))
    sizes_type = AutoencoderSizes
    sizes: AutoencoderSizes  # an instance of sizes_type (Variant.__init__ checks)

    def decoder_specs(self) -> dict[str, ParamSpec]:
        z = self.sizes
        sizes = [self.state_dim + self.action_dim] + [z.hidden] * (z.layers - 1) + [self.velocity_dim]
        return linear_specs("dec.", sizes)

    def decode(self, p: Mapping[str, Array], x: Array, a: Array, ops: SimpleNamespace) -> Array:
        xk = x[..., None, :]
        if a.shape[-2] != 1:  # x for each of the K latent copies
            xk = ops.expand(xk, (*a.shape[:-1], x.shape[-1]))
        return mlp(p, "dec.", self.sizes.layers, ops.cat([xk, a], -1), ops)

    def single_kernel(self, p, velocity_scale):
        if self.sizes.layers != 3:  # the kernel is written for three layers
            return None
        from models.kernels import ae_single

        args = tuple(p[f"dec.{k}{i}"] for i in range(3) for k in ("W", "b"))
        return lambda x, a: ae_single(x, a, *args, velocity_scale)


register("ae", AutoencoderMap, display_name="AE")
register("ae_loss", AutoencoderMap, odd_loss=True, display_name="AE (Loss)")
