"""The running system: the study server, the live runtime, the simulated world, the CLI."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("teleop-study")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"
