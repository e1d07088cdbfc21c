"""Offline metrics of trained maps: teleoperation properties, linearity, simulated teleoperation.

Each works on any callable ``f(x, a) -> xdot`` over (batch, dim) arrays, such as a
:class:`models.DeployedMap`; errors are in the map's training units (velocity divided
by its ``velocity_scale``, states by its ``state_scale``: normalised units under the
``standard`` preprocessing, so tasks compare; data units, positions scaled, under ``none``).
"""
