"""Exceptions of the simulated world."""


class SimError(Exception):
    """Base of every error raised by :mod:`app.sim`."""


class CommandError(SimError, ValueError):
    """A command the world refuses (NaN, inf, wrong length); the arm does not move."""


class RobotModelError(SimError, OSError):
    """The robot model cannot be found or loaded (set MENAGERIE_ROOT offline)."""


class PlanningError(SimError, RuntimeError):
    """A scripted pose the arm cannot reach."""
