"""Registry of action-map variants, keyed by id (``scl``, ``ae``, ...)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from models.errors import UnknownVariantError

if TYPE_CHECKING:  # the variants package imports this module to register itself
    from models.sizes import Sizes
    from models.variants.base import Variant

_REGISTRY: dict[str, tuple[type[Variant], dict[str, Any]]] = {}


def register(variant_id: str, cls: type[Variant], **class_attrs: Any) -> None:
    """Register ``cls`` under ``variant_id``; ``class_attrs`` (such as ``odd_loss=True``)
    are set on a subclass made for this id, so one class serves several ids."""
    if variant_id in _REGISTRY:
        raise ValueError(f"variant id {variant_id!r} is already registered")
    _REGISTRY[variant_id] = (cls, class_attrs)


def known_variants() -> list[str]:
    """Registered variant ids, in registration order."""
    _load_builtin()
    return list(_REGISTRY)


def _class(variant_id: str) -> type[Variant]:
    _load_builtin()
    if variant_id not in _REGISTRY:
        raise UnknownVariantError(
            f"unknown action-map variant {variant_id!r}; known variants: {', '.join(_REGISTRY)}")
    return _REGISTRY[variant_id][0]


def make_variant(variant_id: str, state_dim: int, action_dim: int, velocity_dim: int,
                 sizes: Sizes | None = None) -> Variant:
    """Build the variant ``variant_id`` for the given dimensions and ``sizes`` (an instance
    of :func:`sizes_type`; None: its defaults).

    Raises UnknownVariantError listing the known ids."""
    cls = _class(variant_id)
    attrs = _REGISTRY[variant_id][1]
    sub = type(f"{cls.__name__}[{variant_id}]", (cls,), {"id": variant_id, **attrs})
    return sub(state_dim, action_dim, velocity_dim, sizes)


def sizes_type(variant_id: str) -> type[Sizes]:
    """The sizes dataclass of ``variant_id`` (:mod:`models.sizes`)."""
    return _class(variant_id).sizes_type


def recorded_sizes(variant_id: str, recorded: dict | None, where: str = "map.json") -> Sizes:
    """The sizes a map file records (``map.json`` ``sizes``), or for a file from before sizes
    were recorded (None) the variant's ``legacy_sizes``. Bad fields raise SizesError naming ``where``."""
    cls = _class(variant_id)
    if recorded is None:
        return cls.sizes_type.from_json(dict(cls.legacy_sizes), where=f"{where} (legacy sizes)")
    return cls.sizes_type.from_json(recorded, where=f"{where} sizes")


def _load_builtin() -> None:
    import models.variants  # noqa: F401  (registers the built-in variants)
