"""The viser view of the simulated world: mesh conversion, the pose stream, the local
viewer's page controls and loop, and the replay player. The world knows nothing of this package."""
