"""Offline metrics of trained maps: teleoperation properties, linearity, simulated teleoperation.

Each works on any callable ``f(x, a) -> xdot`` over (batch, dim) arrays, such as a
:class:`models.DeployedMap`; errors are in normalised units (velocity divided by
the map's ``velocity_scale``, states by its ``state_scale``) so tasks compare.
"""
