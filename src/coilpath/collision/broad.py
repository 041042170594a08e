"""The numpy broad phase: the compiled grid's candidate pairs by sort and sweep, for small formations.

:mod:`coilpath.collision._grid` finds, per time, the body pairs ``j − i >= 2`` whose centres
lie within ``cell = 2·r_small + reach`` (within ``q_big = 2·r_max + reach`` when a *big*
body, much longer than the rest, is one of them) on a uniform grid, in compiled code.
:func:`sweep_candidates` finds the same pairs with whole-array numpy: the centres of every
time sorted by ``x``, then each body against the ``d``-th next one, ``d = 1, 2, …``, for
all times at once, until no pair of neighbours ``d`` apart is within ``q_big`` in ``x``.
The test is the grid's, written the same way (``dx·dx + dy·dy`` against the squared radius
times the same relative slack), so the two give the same pairs; numba is never imported.
Its work grows with the bodies within ``q_big`` of each other in ``x``, so it is the
solver of small formations (:func:`coilpath.kinematics.vectorised_formation`).

Examples
--------
A chain folded into a U, 1.6 m across: each body faces the one across the U.

>>> from coilpath.formation import Formation
>>> from coilpath.geometry import body_frames
>>> u_turn = np.array([[[0.0, 0.0], [1.6, 0.0], [3.2, 0.0], [3.2, 1.6], [1.6, 1.6], [0.0, 1.6]]])
>>> c, _, a, h = body_frames(u_turn, Formation.uniform(5, 2.0, 0.3, 0.2))
>>> t, i, j = sweep_candidates(c, a, h, 0.1)
>>> t.tolist(), sorted(zip(i.tolist(), j.tolist()))
([0, 0], [(0, 4), (1, 3)])
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["SLACK", "search_radii", "sweep_candidates"]

#: Relative slack of the candidate test: a pair a rounding error beyond its radius stays in (the grid's).
SLACK = 1.0 + 1e-9
_any = np.logical_or.reduce  # the ufunc reduction directly: ndarray.any() adds wrapper overhead


def search_radii(a: NDArray[np.float64], h: NDArray[np.float64], reach: float):
    """Half-diagonals ``r (N,)``, the big bodies ``(N,)``, the cell ``2·r_small + reach`` and ``2·r_max + reach``.

    A body is big when its half-diagonal (its largest over the times) exceeds 1.25 times the
    median one; ``r_small`` is the largest of the others.

    Examples
    --------
    >>> r, big, cell, q_big = search_radii(np.array([[3.0, 1.0, 1.0]]), np.zeros(3), 0.5)
    >>> r.tolist(), big.tolist(), cell, q_big
    ([3.0, 1.0, 1.0], [True, False, False], 2.5, 6.5)
    """
    r = np.sqrt(a * a + h * h).max(axis=0)
    big = r > 1.25 * _median(r)
    return r, big, 2.0 * float(r[~big].max()) + reach, 2.0 * float(r.max()) + reach


def _median(r: NDArray[np.float64]) -> float:
    """``np.median(r)`` of a 1-D array, the same float (np.median imports numpy.ma, ~10 ms of start-up)."""
    s = np.sort(r)
    m = s.size // 2
    return float(s[m]) if s.size % 2 else float((s[m - 1] + s[m]) / 2.0)


def sweep_candidates(c: NDArray[np.float64], a: NDArray[np.float64], h: NDArray[np.float64], reach: float):
    """The grid's candidate pairs of every time, by sort and sweep (numpy).

    Parameters
    ----------
    c : ndarray, shape (T, N, 2)
        Body centres (m).
    a : ndarray, shape (T, N)
        Half-lengths (m).
    h : ndarray, shape (N,)
        Half-widths (m).
    reach : float
        Extra centre distance (m), >= 0.

    Returns
    -------
    t_index, i, j : ndarray of int, shape (M,)
        ``i < j``, ``j − i >= 2``, centres within ``cell`` (``q_big`` with a big body), in time order
        (within a time in no particular order).
    """
    T, N = a.shape
    empty = np.empty(0, dtype=np.intp)
    if T == 0 or N < 3:
        return empty, empty.copy(), empty.copy()
    _, big, cell, q_big = search_radii(a, np.broadcast_to(h, (N,)), float(reach))
    found = [_sweep(c[:, ~big], np.flatnonzero(~big), cell * cell * SLACK, cell * SLACK)]
    big2 = q_big * q_big * SLACK
    others = np.arange(N)
    for b in np.flatnonzero(big):  # a big body against every other within q_big (each big pair once)
        dx, dy = c[:, :, 0] - c[:, b : b + 1, 0], c[:, :, 1] - c[:, b : b + 1, 1]
        mine = (np.abs(others - b) >= 2) & (~big | (others > b))
        k = np.flatnonzero((dx * dx + dy * dy <= big2) & mine)
        j = k % N
        found.append((k // N, np.minimum(j, b), np.maximum(j, b)))
    t, i, j = (np.concatenate(v).astype(np.intp, copy=False) for v in zip(*found, strict=True))
    # Each step's pairs are in time order already: the stable sort (timsort) merges those runs (~2.4 ms for
    # 300,000 pairs in 45 runs; a 16-bit radix sort of the times, which ignores them, takes ~3.7 ms).
    by_time = np.argsort(t, kind="stable")
    return np.take(t, by_time), np.take(i, by_time), np.take(j, by_time)  # take: ~25 % faster than x[index]


def _sweep(c, index, reach2, x_reach):
    """Pairs of the bodies ``index`` (centres ``c (T, n, 2)``) within ``reach2`` (squared): ``(t, i, j)``, ``i < j``.

    The sorted centres of every time as one flat row of ``T·n`` (``n`` padding slots after it), so each
    step ``d`` is two whole-row subtractions: ``k`` and ``k + d`` are ``d`` apart in one time's order
    unless ``k`` is among a time's last ``d`` (those entries are masked). Only the hits are indexed.
    """
    T, n = c.shape[:2]
    tn = T * n
    # Any order of equal x finds the same pairs (every pair within x_reach is d apart for some d the loop
    # reaches, whatever the ties), so the rows take numpy's default sort (~3x faster than a stable one).
    order = np.argsort(c[..., 0], axis=1)
    xs, ys = np.full(tn + n, np.inf), np.zeros(tn + n)
    xs[:tn] = np.take_along_axis(c[..., 0], order, axis=1).reshape(-1)
    ys[:tn] = np.take_along_axis(c[..., 1], order, axis=1).reshape(-1)
    ids = index[order].reshape(-1)
    r2, dy = np.empty(tn), np.empty(tn)
    square = r2.reshape(T, n)
    found, steps = [], []
    # Sorted in x: once no pair d apart is within x_reach in x, no pair further apart is.
    for d in range(1, n):
        dx = np.subtract(xs[d : d + tn], xs[:tn], out=r2)
        if not _any(square[:, : n - d] <= x_reach, axis=None):
            break
        np.subtract(ys[d : d + tn], ys[:tn], out=dy)
        # dx·dx + dy·dy, the grid's expression, in place.
        np.multiply(dx, dx, out=dx)
        np.multiply(dy, dy, out=dy)
        np.add(dx, dy, out=dx)
        square[:, n - d :] = np.inf  # k + d lies in the next time
        found.append(np.flatnonzero(r2 <= reach2))
        steps.append(d)
    if not found:
        empty = np.empty(0, dtype=np.intp)
        return empty, empty.copy(), empty.copy()
    k = np.concatenate(found)
    i, j = ids[k], ids[k + np.repeat(steps, [f.size for f in found])]
    far = np.abs(j - i) >= 2
    k, i, j = k[far], i[far], j[far]
    return k // n, np.minimum(i, j), np.maximum(i, j)
