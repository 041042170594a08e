"""Exceptions raised by coilpath.

Every error a user can provoke with bad input is a :class:`CoilpathError`, so the
command line can turn it into one line and exit status 2 without a traceback.
"""

from __future__ import annotations

__all__ = [
    "CoilpathError",
    "InputError",
    "PathDomainError",
    "PlacementError",
]


class CoilpathError(ValueError):
    """Base class of all errors coilpath raises on bad input or impossible geometry."""


class InputError(CoilpathError):
    """A parameter is out of its allowed range.

    Parameters
    ----------
    field : str
        Name of the offending field, e.g. ``"pitch"`` or ``"formation.bodies[3].length"``.
    allowed : str
        The allowed range in words, e.g. ``"> 0 m"``.
    value : object
        The value that was given.
    """

    def __init__(self, field: str, allowed: str, value: object) -> None:
        self.field = field
        self.allowed = allowed
        self.value = value
        super().__init__(f"{field} = {value!r} is out of range: allowed {allowed}")


class PathDomainError(CoilpathError):
    """An arc-length coordinate lies outside the path's domain."""


class PlacementError(CoilpathError):
    """A formation cannot be placed on the path (a hinge has no point on it)."""
