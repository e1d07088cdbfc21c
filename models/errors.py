"""One exception hierarchy for ``models``: every error names what is wrong and where."""


class ModelsError(Exception):
    """Base of every error raised by :mod:`models`."""


class UnknownVariantError(ModelsError, KeyError):
    """A variant id that is not registered; the message lists the known ids."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


class DataError(ModelsError, ValueError):
    """Demonstration data that cannot be loaded or has the wrong shape."""


class MapFileError(ModelsError, OSError):
    """A saved map folder that is missing, incomplete or corrupt."""


class InputError(ModelsError, ValueError):
    """Arrays passed to a map with the wrong shape or non-finite values."""
