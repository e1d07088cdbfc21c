"""Action maps for data-driven teleoperation: the five variants, training, deployment.

    from models import load_map
    m = load_map("maps/noah")        # a folder written by `teleop-study train`
    xdot = m(x, a)                   # (batch, state_dim), (batch, action_dim) -> (batch, velocity_dim)
    a = m.encode(x, xdot)
"""

from models.deploy import DeployedMap, load_map
from models.errors import DataError, InputError, MapFileError, ModelsError, UnknownVariantError
from models.registry import known_variants, make_variant

__all__ = [
    "DeployedMap", "load_map", "known_variants", "make_variant",
    "ModelsError", "DataError", "InputError", "MapFileError", "UnknownVariantError",
]
