"""Exceptions raised by coilpath.

Every error a user can provoke with bad input is a :class:`CoilpathError`, so the
command line can turn it into one line and exit status 2 without a traceback.
"""

from __future__ import annotations

import math

__all__ = [
    "CoilpathError",
    "InputError",
    "PathDomainError",
    "PlacementError",
    "check_finite",
    "check_positive",
    "check_range",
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


def check_finite(field: str, value: float) -> float:
    """Return ``float(value)`` or raise :class:`InputError` if it is not a finite number."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(field, "a finite number", value) from None
    if not math.isfinite(x):
        raise InputError(field, "a finite number", value)
    return x


def check_positive(field: str, value: float, unit: str = "") -> float:
    """Return ``value`` as float if it is finite and > 0, else raise :class:`InputError`."""
    x = check_finite(field, value)
    if x <= 0:
        raise InputError(field, f"> 0{(' ' + unit) if unit else ''}", value)
    return x


def check_range(
    field: str,
    value: float,
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    unit: str = "",
) -> float:
    """Return ``value`` as float if it lies in the given interval, else raise :class:`InputError`."""
    x = check_finite(field, value)
    bad = (lo is not None and (x < lo or (lo_open and x == lo))) or (
        hi is not None and (x > hi or (hi_open and x == hi))
    )
    if bad:
        left = "(" if lo_open else "["
        right = ")" if hi_open else "]"
        lo_s = "-inf" if lo is None else f"{lo:g}"
        hi_s = "inf" if hi is None else f"{hi:g}"
        raise InputError(field, f"{left}{lo_s}, {hi_s}{right}{(' ' + unit) if unit else ''}", value)
    return x
