"""Argument checks of the library: each returns the value, converted, or raises an ``InputError``.

Numbers are strict: a bool, a string or an array is not a number; NaN and infinities
are refused where a finite value is required. Every check names the argument (or the
scenario field) in its error, with the allowed range in words.

Examples
--------
>>> check_positive("pitch", 0.55, "m")
0.55
>>> check_positive("pitch", True, "m")
Traceback (most recent call last):
...
coilpath.errors.InputError: pitch = True is out of range: allowed a finite number
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from .errors import InputError

__all__ = ["check_array", "check_bool", "check_finite", "check_int", "check_positive", "check_range"]


def _real(field: str, value: object, allowed: str) -> float:
    """``value`` as a float if it is a real number; bools, strings and arrays are not numbers."""
    if isinstance(value, bool) or type(value).__name__ == "bool_":
        raise InputError(field, allowed, value)
    dtype = getattr(value, "dtype", None)
    if not isinstance(value, numbers.Real) and not (
        dtype is not None and getattr(value, "ndim", None) == 0 and dtype.kind in "iuf"
    ):
        raise InputError(field, allowed, value)
    try:
        return float(value)
    except (TypeError, ValueError, OverflowError):  # e.g. an int beyond the float range
        raise InputError(field, allowed, value) from None


def check_finite(field: str, value: float) -> float:
    """Return ``float(value)`` or raise :class:`InputError` if it is not a finite number.

    A number is an int or a float (numpy scalars included); ``True``, ``"0.55"`` and
    arrays are not numbers.
    """
    x = _real(field, value, "a finite number")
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


def check_int(field: str, value: object, lo: int | None = None, hi: int | None = None) -> int:
    """Return ``value`` as an int if it is an integer in ``[lo, hi]``, else raise :class:`InputError`.

    Floats with an integral value (``6.0``) are accepted; bools are not integers.
    """
    lo_s = "" if lo is None else f" >= {lo}"
    hi_s = "" if hi is None else f"{' and' if lo_s else ''} <= {hi}"
    allowed = f"an integer{lo_s}{hi_s}"
    if isinstance(value, numbers.Integral) and not (isinstance(value, bool) or type(value).__name__ == "bool_"):
        n = int(value)
    else:
        x = _real(field, value, allowed)
        if not (math.isfinite(x) and x.is_integer()):
            raise InputError(field, allowed, value)
        n = int(x)
    if (lo is not None and n < lo) or (hi is not None and n > hi):
        raise InputError(field, allowed, value)
    return n


def check_bool(field: str, value: object) -> bool:
    """Return ``value`` if it is a bool (numpy's included), else raise :class:`InputError`."""
    if isinstance(value, bool) or type(value).__name__ == "bool_":
        return bool(value)
    raise InputError(field, "true or false", value)


def check_array(
    field: str,
    value: object,
    *,
    ndim: int | tuple[int, ...] | None = None,
    last: int | None = None,
    min_size: int = 0,
    finite: bool = True,
):
    """``value`` as a float ndarray, checked; raise :class:`InputError` naming ``field`` otherwise.

    Parameters
    ----------
    field : str
    value : array_like
        Real numbers (ints or floats; bools, strings and objects are refused).
    ndim : int or tuple of int, optional
        Allowed numbers of dimensions.
    last : int, optional
        Required length of the last axis (e.g. 2 for points).
    min_size : int, default 0
        Smallest number of elements.
    finite : bool, default True
        Refuse NaN and infinities.

    Returns
    -------
    ndarray of float64
    """

    try:
        a = np.asarray(value)
    except (TypeError, ValueError):  # ragged nested sequences
        raise InputError(field, "an array of numbers", _short(value)) from None
    if a.dtype.kind not in "iuf":
        raise InputError(field, "an array of numbers (not bools, strings or objects)", _short(value))
    want = (ndim,) if isinstance(ndim, int) else ndim
    if want is not None and a.ndim not in want:
        dims = " or ".join(str(d) for d in want)
        raise InputError(field, f"an array of {dims} dimension(s)", f"an array of shape {a.shape}")
    if last is not None and (a.ndim == 0 or a.shape[-1] != last):
        raise InputError(field, f"an array whose last axis has length {last}", f"an array of shape {a.shape}")
    if a.size < min_size:
        raise InputError(field, f"at least {min_size} value(s)", f"an array of shape {a.shape}")
    a = a.astype(np.float64, copy=False)
    if finite and a.size and not np.isfinite(a).all():
        bad = a[~np.isfinite(a)].flat[0]
        raise InputError(field, "finite numbers only", float(bad))
    return a


def _short(value: object) -> object:
    """A value short enough for an error message (long sequences are summarised)."""
    text = repr(value)
    return value if len(text) <= 80 else f"{text[:60]}… ({type(value).__name__})"
