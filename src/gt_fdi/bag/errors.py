"""Exceptions raised by the bag I/O core."""

from __future__ import annotations


class BagError(Exception):
    """Base class of every bag I/O error."""


class BagWriteError(BagError, OSError):
    """A bag could not be created or written (unwritable path, disk full, closed writer...)."""


class BagReadError(BagError):
    """A bag could not be read: not MCAP, truncated, corrupt, or not a ROS 2 (cdr) bag."""


class DefinitionNotFoundError(BagError, LookupError):
    """A ``.msg`` file needed for a full message definition was not found."""
