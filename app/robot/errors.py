"""Exceptions of the robot backend."""


class RobotError(Exception):
    """Base of every error raised by :mod:`app.robot`."""


class RobotUnavailableError(RobotError, RuntimeError):
    """franky is not installed, or no robot answers at the host: hardware mode cannot start."""


class RobotFaultError(RobotError, RuntimeError):
    """The robot stopped with an error (a reflex, a lost connection); only the
    experimenter's recovery (:meth:`app.robot.franka.FrankaArm.recover`) clears it."""
