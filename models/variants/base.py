"""The abstract action-map variant: sizes, parameter specs and pure forward passes.

A variant is a conditional autoencoder: an encoder ``g(x, xdot) -> a`` and a
decoder ``f(x, a) -> xdot`` (the action map). Shapes, with leading axes L =
(M, B) in training (M ensemble members, B tuples) and L = (B,) in deployment,
and K latent copies per state (the odd regulariser decodes a, -a and g(x, 0) for
the same x, so state features are computed once):

- x: (*L, state_dim), xdot: (*L, velocity_dim), a: (*L, K, action_dim)
- decode(...) -> (*L, K, velocity_dim)
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from types import SimpleNamespace

from models.layers import Array, ParamSpec, count_params, linear_specs, mlp
from models.sizes import Sizes, SizesError


class Variant(ABC):
    """Base of every action-map architecture; subclasses define the decoder.

    Parameter names start with ``enc.`` (encoder) or ``dec.`` (decoder = action map).
    """

    #: registry id and the paper's name, set by :func:`models.registry.register`
    id: str = ""
    display_name: str = ""
    #: True for the ``_loss`` variants: train with the odd regulariser
    odd_loss: bool = False
    #: True when f(x, -a) = -f(x, a) and f(x, 0) = 0 hold by construction
    odd_by_construction: bool = False
    #: the sizes dataclass of this variant (the encoder's sizes and the decoder's)
    sizes_type: type[Sizes] = Sizes
    #: sizes of map files written before ``map.json`` recorded them (where they differ
    #: from today's defaults)
    legacy_sizes: dict[str, int] = {}

    def __init__(self, state_dim: int, action_dim: int, velocity_dim: int, sizes: Sizes | None = None) -> None:
        self.state_dim = int(state_dim)
        self.action_dim = int(action_dim)
        self.velocity_dim = int(velocity_dim)
        if sizes is None:
            sizes = self.sizes_type()
        if type(sizes) is not self.sizes_type:
            raise SizesError(f"{self.id or type(self).__name__} takes {self.sizes_type.__name__}, "
                             f"got {type(sizes).__name__}")
        self.sizes = sizes

    # --- parameters -------------------------------------------------------
    def param_specs(self) -> dict[str, ParamSpec]:
        """All parameters of one member: the encoder's and the decoder's."""
        z = self.sizes
        sizes = [self.state_dim + self.velocity_dim] + [z.encoder_hidden] * (z.encoder_layers - 1)
        return {**linear_specs("enc.", sizes + [self.action_dim]), **self.decoder_specs()}

    @abstractmethod
    def decoder_specs(self) -> dict[str, ParamSpec]:
        """Parameters of the decoder f, each name prefixed ``dec.``."""

    def decoder_param_count(self) -> int:
        """Scalar parameters of the action map f (what the paper counts)."""
        return count_params(self.param_specs(), "dec.")

    # --- forward passes -----------------------------------------------------
    def encode(self, p: Mapping[str, Array], x: Array, xdot: Array, ops: SimpleNamespace) -> Array:
        """g(x, xdot): (*L, state_dim), (*L, velocity_dim) -> (*L, action_dim)."""
        return mlp(p, "enc.", self.sizes.encoder_layers, ops.cat([x, xdot], -1), ops)

    @abstractmethod
    def decode(self, p: Mapping[str, Array], x: Array, a: Array, ops: SimpleNamespace) -> Array:
        """f(x, a) as trained: x (*L, nx), a (*L, K, na) -> (*L, K, d)."""

    #: (weight, bias) of every first layer that reads the state x, in its first
    #: state_dim input columns; deployment folds the state normalisation into them
    state_input_layers: tuple[tuple[str, str], ...] = (("enc.W0", "enc.b0"),)

    def deployment_params(self, p: dict[str, Array], x_mean: Array, x_std: Array) -> dict[str, Array]:
        """Parameters rearranged once at load time for fast single-tuple calls (NumPy,
        no member axis): the deployed layers take raw states, since
        W (x - mean) / std + b = (W / std) x + (b - W (mean / std))."""
        out = dict(p)
        n = self.state_dim
        for w_name, b_name in self.state_input_layers:
            w = p[w_name].copy()
            cols = w[:, :n]
            out[b_name] = p[b_name] - (cols @ (x_mean / x_std))[None, :]
            w[:, :n] = cols / x_std
            out[w_name] = w
        return out

    def decode_deployed(self, p: Mapping[str, Array], x: Array, a: Array, ops: SimpleNamespace,
                        velocity_scale: Array) -> Array:
        """f(x, a) as deployed, in data units: ``velocity_scale`` (d,) converts the
        decoder's normalised output. Default: the trained decoder, rescaled."""
        return self.decode(p, x, a, ops) * velocity_scale

    def single_kernel(self, p: Mapping[str, Array], velocity_scale: Array):
        """A compiled ``(x (nx,), a (na,)) -> xdot (d,)`` equal to :meth:`decode_deployed` for
        one tuple (:mod:`models.kernels`), or None: the NumPy path serves single tuples too."""
        return None

    def deployed_latent(self, p: Mapping[str, Array], x: Array, a: Array, ops: SimpleNamespace,
                        velocity_scale: Array) -> Array:
        """The deployed map's latent that reproduces what the trained decoder gives
        for encoder latent a: (*L, K, na) -> same. Used for stick calibration."""
        return a
