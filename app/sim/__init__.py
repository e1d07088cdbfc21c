"""The simulated study world: the Franka cup task in MuJoCo, its controllers and
subtask detectors. It knows nothing of viser or the web server."""
