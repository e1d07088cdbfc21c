"""Network sizes of a variant, as a frozen dataclass per variant: recorded in ``map.json``
(``sizes``) and read back, so that a map loads with the sizes it was trained with.

Every variant's sizes class derives from :class:`Sizes` (the encoder's, which the paper
does not give) and adds its decoder's fields; the class is the variant's ``sizes_type``
(:func:`models.registry.sizes_type`). Map files from before sizes were recorded load
with the variant's ``legacy_sizes``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any, TypeVar

from models.errors import ModelsError

S = TypeVar("S", bound="Sizes")


class SizesError(ModelsError, ValueError):
    """Sizes that are unknown fields or not positive integers; the message names them and where."""


@dataclass(frozen=True)
class Sizes:
    """Encoder sizes (every variant): ``encoder_layers`` dense layers, ``encoder_hidden`` tanh units."""

    encoder_hidden: int = 128
    encoder_layers: int = 3

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise SizesError(f"{type(self).__name__}.{f.name} must be a positive integer, got {value!r}")

    def to_json(self) -> dict[str, int]:
        return asdict(self)

    @classmethod
    def from_json(cls: type[S], d: dict[str, Any], where: str = "sizes") -> S:
        """Sizes from ``{field: value}``; fields left out keep their defaults."""
        if not isinstance(d, dict):
            raise SizesError(f"{where}: expected an object of sizes, got {d!r}")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise SizesError(f"{where}: unknown sizes {unknown}; {cls.__name__} has {sorted(known)}")
        try:
            return cls(**d)
        except SizesError as exc:
            raise SizesError(f"{where}: {exc}") from exc

    @property
    def tag(self) -> str:
        """The fields that differ from the defaults, e.g. ``feature_layers2``; empty for the defaults."""
        default = type(self)().to_json()
        return "-".join(f"{k}{v}" for k, v in self.to_json().items() if default[k] != v)

    def replaced(self: S, **changes: int) -> S:
        """A copy with ``changes`` (checked as :meth:`from_json` checks)."""
        return type(self).from_json({**self.to_json(), **changes}, where=type(self).__name__)
