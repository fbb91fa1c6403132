"""The errors roomenv raises on bad input, so callers (and the ``roomenv`` CLI) can tell them from
bugs: every one is a :class:`RoomenvError` whose message names the file, line, field or option and
the offending value. Each also derives from the built-in type it refines (``ValueError``, ...),
so ``except ValueError`` keeps working.
"""


class RoomenvError(Exception):
    """Base class of every error roomenv raises on bad input or a bad environment."""


class ConfigError(RoomenvError, ValueError):
    """An option, argument or keyword value that is of the wrong type or out of range."""


class EnvStateError(RoomenvError, RuntimeError):
    """An environment used out of order (step before reset, step after the episode ended)."""


class MissingFileError(RoomenvError, FileNotFoundError):
    """A file or directory that the input names does not exist."""
