"""Scalar root finding and minimisation without scipy.optimize, step for step as scipy's.

:func:`brentq` is ``scipy.optimize.brentq``; :func:`fminbound` is ``minimize_scalar(method="bounded")``.

Importing :mod:`scipy.optimize` costs a command ~0.3 s of start-up (it loads scipy.linalg,
scipy.sparse and more) for the one bracketed root a study refines. :func:`brentq` is the same
method — the root kept bracketed between the latest estimate and a "block" point, inverse
quadratic extrapolation (or secant interpolation once the bracket has reversed) while
``|f|`` keeps falling and the step stays short, bisection otherwise, and a step of at
least the tolerance — in the same floating-point operations as scipy's C routine, so given
the same function values it returns the same float (tested against it on random
functions). The loop is bounded by ``maxiter``.

Examples
--------
>>> root = brentq(lambda x: x * x - 2.0, 0.0, 2.0, xtol=1e-12)
>>> round(root, 12)
1.414213562373
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .checks import check_finite
from .errors import CoilpathError, InputError

__all__ = ["RTOL_MIN", "brentq", "fminbound"]

#: Smallest relative tolerance (four units in the last place), as scipy's.
RTOL_MIN = 4.0 * 2.220446049250313e-16


def _div(a: float, b: float) -> float:
    """``a / b`` as IEEE 754 (and C) divide: ±inf or NaN for a zero divisor, where Python raises."""
    try:
        return a / b
    except ZeroDivisionError:
        if a != a or a == 0.0:
            return math.nan
        return math.copysign(math.inf, a) * math.copysign(1.0, b)


def _negative(v: float) -> bool:
    """The sign bit of ``v`` (C ``signbit``: set for -0.0 and negative NaNs too)."""
    return math.copysign(1.0, v) < 0.0


def brentq(
    f: Callable[[float], float],
    a: float,
    b: float,
    *,
    xtol: float = 2e-12,
    rtol: float = RTOL_MIN,
    maxiter: int = 100,
) -> float:
    """A root of ``f`` in ``[a, b]``, where ``f(a)`` and ``f(b)`` differ in sign, to ``xtol + rtol·|x|``.

    Parameters
    ----------
    f : callable
        ``f(x) -> float``.
    a, b : float
        The bracket (either order).
    xtol : float, default 2e-12
        Absolute tolerance, > 0.
    rtol : float, default :data:`RTOL_MIN`
        Relative tolerance, >= :data:`RTOL_MIN`.
    maxiter : int, default 100
        Most iterations (function calls after the two at the ends).

    Returns
    -------
    float
        The estimate scipy's ``brentq(f, a, b, xtol=xtol, rtol=rtol, maxiter=maxiter)`` returns.

    Raises
    ------
    InputError
        ``xtol`` or ``rtol`` out of range, or ``f(a)`` and ``f(b)`` of the same sign.
    CoilpathError
        ``f`` returned NaN, or no convergence within ``maxiter`` iterations.

    Examples
    --------
    >>> brentq(lambda x: x - 0.25, 0.0, 1.0) == 0.25
    True
    >>> brentq(lambda x: x * x + 1.0, 0.0, 1.0)
    Traceback (most recent call last):
    ...
    coilpath.errors.InputError: [a, b] = [0.0, 1.0] is out of range: allowed f(a) and f(b) of opposite signs
    """
    if not xtol > 0:
        raise InputError("xtol", "> 0", xtol)
    if not rtol >= RTOL_MIN:
        raise InputError("rtol", f">= {RTOL_MIN:g}", rtol)

    def value(x: float) -> float:
        y = float(f(x))
        if math.isnan(y):
            raise CoilpathError(f"the function value at x = {x!r} is NaN: no root can be bracketed")
        return y

    # x_pre: the previous estimate; x_cur: the latest; x_blk: the other end of the bracket.
    x_pre, x_cur = float(a), float(b)
    f_pre, f_cur = value(x_pre), value(x_cur)
    if f_pre == 0:
        return x_pre
    if f_cur == 0:
        return x_cur
    if _negative(f_pre) == _negative(f_cur):  # by the sign bits: a product of tiny values underflows to 0
        raise InputError("[a, b]", "f(a) and f(b) of opposite signs", [x_pre, x_cur])
    x_blk = f_blk = s_pre = s_cur = 0.0
    for _ in range(int(maxiter)):
        if f_pre != 0 and f_cur != 0 and _negative(f_pre) != _negative(f_cur):
            x_blk, f_blk = x_pre, f_pre  # the bracket is [x_cur, x_pre]: x_pre becomes its far end
            s_pre = s_cur = x_cur - x_pre
        if abs(f_blk) < abs(f_cur):  # keep the smaller |f| as the estimate
            x_pre, x_cur, x_blk = x_cur, x_blk, x_cur
            f_pre, f_cur, f_blk = f_cur, f_blk, f_cur
        delta = (xtol + rtol * abs(x_cur)) / 2
        s_bis = (x_blk - x_cur) / 2
        if f_cur == 0 or abs(s_bis) < delta:
            return x_cur
        short = False  # bisection, unless an interpolation step is short and |f| falls
        if abs(s_pre) > delta and abs(f_cur) < abs(f_pre):
            # Degenerate steps divide by zero: inf or NaN, as in C, fail the test below and bisect.
            if x_pre == x_blk:  # secant
                s_try = _div(-f_cur * (x_cur - x_pre), f_cur - f_pre)
            else:  # inverse quadratic through the three points
                d_pre = _div(f_pre - f_cur, x_pre - x_cur)
                d_blk = _div(f_blk - f_cur, x_blk - x_cur)
                s_try = _div(-f_cur * (f_blk * d_blk - f_pre * d_pre), d_blk * d_pre * (f_blk - f_pre))
            short = 2 * abs(s_try) < min(abs(s_pre), 3 * abs(s_bis) - delta)
        s_pre, s_cur = (s_cur, s_try) if short else (s_bis, s_bis)
        x_pre, f_pre = x_cur, f_cur
        x_cur += s_cur if abs(s_cur) > delta else (delta if s_bis > 0 else -delta)
        f_cur = value(x_cur)
    raise CoilpathError(f"no root within {int(maxiter)} iterations of Brent's method (last estimate {x_cur!r})")


def fminbound(f, x1: float, x2: float, xatol: float = 1e-5, maxiter: int = 500) -> tuple[float, float, int]:
    """A minimum of ``f`` on ``[x1, x2]``: scipy's ``minimize_scalar(method="bounded")`` step for step.

    Brent's golden-section and parabolic steps in the same floating-point operations as
    scipy.optimize's ``_minimize_scalar_bounded`` (scipy 1.x), so the same calls of ``f`` and the
    same result, bit for bit, without importing scipy.optimize (~0.3 s of CPU; the minimum pitch's
    dip depths use it).

    Parameters
    ----------
    f : callable
        ``f(x) -> float``.
    x1, x2 : float
        The bounds, finite, ``x1 <= x2``.
    xatol : float, default 1e-5
        Absolute tolerance on the minimiser.
    maxiter : int, default 500
        Most calls of ``f``.

    Returns
    -------
    x, fun : float
        scipy's ``res.x`` and ``res.fun``.
    nfev : int
        Calls of ``f`` (``res.nfev``).

    Examples
    --------
    >>> x, fun, nfev = fminbound(lambda t: (t - 0.3) ** 2 + 1.0, 0.0, 2.0, 1e-9)
    >>> x, fun, nfev  # scipy's res.x, res.fun, res.nfev
    (0.29999999043389536, 1.0, 24)
    """
    x1, x2 = check_finite("x1", x1), check_finite("x2", x2)
    if x1 > x2:
        raise InputError("x2", f">= x1 = {x1!r}", x2)
    sqrt_eps = math.sqrt(2.2e-16)
    golden_mean = 0.5 * (3.0 - math.sqrt(5.0))
    a, b = x1, x2
    fulc = a + golden_mean * (b - a)
    nfc, xf = fulc, fulc
    rat = e = 0.0
    x = xf
    fx = f(x)
    num = 1
    ffulc = fnfc = fx
    xm = 0.5 * (a + b)
    tol1 = sqrt_eps * np.abs(xf) + xatol / 3.0
    tol2 = 2.0 * tol1
    while np.abs(xf - xm) > (tol2 - 0.5 * (b - a)):  # bounded: num reaches maxiter
        golden = True
        if np.abs(e) > tol1:  # a parabolic fit
            golden = False
            r = (xf - nfc) * (fx - ffulc)
            q = (xf - fulc) * (fx - fnfc)
            p = (xf - fulc) * q - (xf - nfc) * r
            q = 2.0 * (q - r)
            if q > 0.0:
                p = -p
            q = np.abs(q)
            r = e
            e = rat
            if (np.abs(p) < np.abs(0.5 * q * r)) and (p > q * (a - xf)) and (p < q * (b - xf)):
                rat = (p + 0.0) / q
                x = xf + rat
                if ((x - a) < tol2) or ((b - x) < tol2):
                    rat = tol1 * (np.sign(xm - xf) + ((xm - xf) == 0))
            else:
                golden = True
        if golden:  # a golden-section step
            e = a - xf if xf >= xm else b - xf
            rat = golden_mean * e
        x = xf + (np.sign(rat) + (rat == 0)) * np.maximum(np.abs(rat), tol1)
        fu = f(x)
        num += 1
        if fu <= fx:
            if x >= xf:
                a = xf
            else:
                b = xf
            fulc, ffulc = nfc, fnfc
            nfc, fnfc = xf, fx
            xf, fx = x, fu
        else:
            if x < xf:
                a = x
            else:
                b = x
            if (fu <= fnfc) or (nfc == xf):
                fulc, ffulc = nfc, fnfc
                nfc, fnfc = x, fu
            elif (fu <= ffulc) or (fulc == xf) or (fulc == nfc):
                fulc, ffulc = x, fu
        xm = 0.5 * (a + b)
        tol1 = sqrt_eps * np.abs(xf) + xatol / 3.0
        tol2 = 2.0 * tol1
        if num >= maxiter:
            break
    return float(xf), float(fx), num
