"""Grids of times and the counts in cost estimates: ``time_grid`` and its size and cost without building it.

Re-exported by :mod:`coilpath.kinematics`, whose studies sample their windows on these grids.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .budget import Cost, require
from .checks import check_finite, check_positive
from .errors import InputError

__all__ = ["check_count", "format_count", "time_grid", "time_grid_cost", "time_grid_size"]

# Per time of a time grid (s): filling t0 + i·dt.
_SECONDS_PER_TIME = 2e-9


def format_count(n: float) -> str:
    """A count in words for messages: ``"301"``, ``"1,000,001"``, ``"3e+302"``.

    Examples
    --------
    >>> format_count(301), format_count(1e6 + 1), format_count(3e302)
    ('301', '1,000,001', '3e+302')
    """
    n = float(n)
    return f"{int(n):,}" if math.isfinite(n) and abs(n) < 1e15 and n == int(n) else f"{n:.4g}"


def check_count(field: str, value: float) -> float:
    """A count for a cost estimate: a number >= 0 (inf allowed: the work is unbounded), else an InputError.

    Examples
    --------
    >>> check_count("n_times", 301), check_count("n_times", float("inf"))
    (301.0, inf)
    """
    x = check_finite(field, value) if not (isinstance(value, float) and value == math.inf) else math.inf
    if x < 0:
        raise InputError(field, ">= 0", value)
    return x


def time_grid_size(t_start: float, t_end: float, dt: float) -> tuple[float, float, float]:
    """Validated ``(t_start, dt, n)`` of :func:`time_grid` without building it; ``n`` may be huge or inf.

    Raises
    ------
    InputError
        A time that is not a finite number, ``dt <= 0`` or ``t_end < t_start``.

    Examples
    --------
    >>> time_grid_size(0.0, 300.0, 1.0), time_grid_size(0.0, 1e300, 1e-300)
    ((0.0, 1.0, 301.0), (0.0, 1e-300, inf))
    """
    t0 = check_finite("t_start", t_start)
    t1 = check_finite("t_end", t_end)
    step = check_positive("dt", dt, "s")
    if t1 < t0:
        raise InputError("t_end", f">= t_start = {t0:g} s", t1)
    with np.errstate(over="ignore"):
        n = float(np.floor((t1 - t0) / step + 1e-9)) + 1.0  # inf when t_end − t_start overflows
    return t0, step, n


def time_grid_cost(t_start: float, t_end: float, dt: float) -> Cost:
    """The :class:`~coilpath.budget.Cost` of :func:`time_grid` (8 bytes a time); ``field`` is ``dt``.

    Examples
    --------
    >>> time_grid_cost(0.0, 300.0, 1e-9).what
    'a grid of 300,000,000,001 times'
    """
    _, _, n = time_grid_size(t_start, t_end, dt)
    return Cost(bytes=8.0 * n, seconds=_SECONDS_PER_TIME * n, what=f"a grid of {format_count(n)} times", field="dt")


def time_grid(t_start: float, t_end: float, dt: float) -> NDArray[np.float64]:
    """Times ``t_start, t_start + dt, …`` up to ``t_end`` inclusive (s).

    Computed as ``t_start + i·dt`` so that whole-second grids are exact.

    Raises
    ------
    InputError
        See :func:`time_grid_size`.
    BudgetError
        A grid over the compute budget (e.g. ``dt = 1e-9`` over minutes), before it is built.

    Examples
    --------
    >>> time_grid(0.0, 1.0, 0.25).tolist()
    [0.0, 0.25, 0.5, 0.75, 1.0]
    """
    t0, step, n = time_grid_size(t_start, t_end, dt)
    require(time_grid_cost(t_start, t_end, dt))
    return t0 + step * np.arange(int(n))
