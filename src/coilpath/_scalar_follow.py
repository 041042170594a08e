"""One handle behind another at a single lead position, in scalars: the numpy solver without its array overhead.

A placement at one lead position (a traversal window's Newton steps place all 224 handles
of the default chain at one position, four times) spends most of the numpy solver's time
in numpy's per-call overhead on one-element arrays. :func:`follow_one` is
:func:`coilpath.kinematics.place_chain`'s vectorised step for that case on a path of one
polar segment, with the same operations in the same order on numpy float64 scalars (the
same ``np.cos``, ``np.sin`` and ``np.sqrt``, IEEE arithmetic), so its results are the
numpy solver's bit for bit; it answers ``None`` wherever that solver would take one of its
special cases (a step back past the segment's start, a root outside the first bracket, no
convergence), and the caller then runs the array solver.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .paths import CompositePath, polar_frame, polar_step_back

__all__ = ["follow_one"]


def follow_one(
    path: CompositePath,
    seg: NDArray[np.intp],
    q: NDArray[np.float64],
    px: NDArray[np.float64],
    py: NDArray[np.float64],
    L: float,
    step_fraction: float,
) -> tuple[NDArray[np.intp], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]] | None:
    """The handle at chord ``L`` behind the one at (``seg``, ``q``) = (``px``, ``py``), all of shape (1,).

    Parameters
    ----------
    path : CompositePath
        The path; only one of a single polar segment is solved here (else ``None``).
    seg, q, px, py : ndarray, shape (1,)
        The leading handle: segment index, native parameter, position (m).
    L : float
        Chord (m), > 0.
    step_fraction : float
        The bracket of a root behind a short first step, in links (the solver's ``L/4``).

    Returns
    -------
    (seg, q, x, y) : tuple of ndarray, shape (1,), or None
        As the numpy solver's step; ``None`` where it would take a special case.

    Examples
    --------
    Two metres of chord behind the point at 3 m on a straight line:

    >>> from coilpath.paths import LineSegment
    >>> line = CompositePath([LineSegment((0.0, 0.0), (10.0, 0.0))])
    >>> seg, q = line.locate(np.array([3.0]))
    >>> _, q1, x1, y1 = follow_one(line, seg, q, np.array([3.0]), np.array([0.0]), 2.0, 0.25)
    >>> float(x1[0]), float(y1[0])
    (1.0, 0.0)
    >>> follow_one(line, seg, q, np.array([3.0]), np.array([0.0]), 4.0, 0.25) is None  # past the start
    True
    """
    table = path.table
    if not table.polar or len(table.q_start) != 1:
        return None
    q_start = table.q_start[0]
    coef = path.coef_at(seg)
    q0, px0, py0 = q[0], px[0], py[0]
    # kinematics._follow: the circular-chord step back, no joint to stop at on one segment.
    lo = q0 - polar_step_back(coef, q0, L)
    if lo < q_start:
        return None
    # kinematics._solve, for one position.
    X, Y, DX, DY = polar_frame(coef, lo)
    ex, ey = X - px0, Y - py0
    d = np.sqrt(ex * ex + ey * ey)
    lo_b, hi_b = lo, q0
    if d < L:  # short at lo: Newton goes on backwards, accepted within the next step back
        lo_b, hi_b = np.maximum(lo - (step_fraction * L) / np.sqrt(DX * DX + DY * DY), q_start), lo
    x = lo - (d - L) * d / (ex * DX + ey * DY)
    tol = 1e-9 * path.q_scale
    for _ in range(12):
        X, Y, DX, DY = polar_frame(coef, x)
        ex, ey = X - px0, Y - py0
        d = np.sqrt(ex * ex + ey * ey)
        step = (d - L) * d / (ex * DX + ey * DY)
        x = x - step
        if abs(step) <= tol:
            break
    else:
        return None
    X, Y = X - step * DX, Y - step * DY
    if not (x - lo_b) * (hi_b - x) >= 0 or x < q_start:  # off the bracket or the segment (NaN too)
        return None
    return seg, np.array([x]), np.array([X]), np.array([Y])
