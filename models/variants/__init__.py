"""Built-in variants. Each module registers its own ids; adding a variant means
one new module and its name on the import line below."""

from models.variants import ae, noah, scl  # noqa: F401
