"""Registry of action-map variants, keyed by id (``scl``, ``ae``, ...)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from models.errors import UnknownVariantError

if TYPE_CHECKING:  # the variants package imports this module to register itself
    from models.variants.base import Variant

_REGISTRY: dict[str, tuple[type["Variant"], dict[str, Any]]] = {}


def register(variant_id: str, cls: type["Variant"], **class_attrs: Any) -> None:
    """Register ``cls`` under ``variant_id``; ``class_attrs`` (such as ``odd_loss=True``)
    are set on a subclass made for this id, so one class serves several ids."""
    if variant_id in _REGISTRY:
        raise ValueError(f"variant id {variant_id!r} is already registered")
    _REGISTRY[variant_id] = (cls, class_attrs)


def known_variants() -> list[str]:
    """Registered variant ids, in registration order."""
    _load_builtin()
    return list(_REGISTRY)


def make_variant(variant_id: str, state_dim: int, action_dim: int, velocity_dim: int) -> "Variant":
    """Build the variant ``variant_id`` for the given dimensions.

    Raises UnknownVariantError listing the known ids."""
    _load_builtin()
    if variant_id not in _REGISTRY:
        raise UnknownVariantError(
            f"unknown action-map variant {variant_id!r}; known variants: {', '.join(_REGISTRY)}")
    cls, attrs = _REGISTRY[variant_id]
    sub = type(f"{cls.__name__}[{variant_id}]", (cls,), {"id": variant_id, **attrs})
    return sub(state_dim, action_dim, velocity_dim)


def _load_builtin() -> None:
    import models.variants  # noqa: F401  (registers the built-in variants)
