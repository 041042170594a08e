"""Compiled broad and narrow phase per time: a uniform grid and the exact SAT in one loop (numba).

For each time the body centres are binned into square cells of side
``cell = 2·r_small + reach`` (``r_small`` the largest half-diagonal of the ordinary
bodies, ``reach = √2·horizon``), so every ordinary pair within ``cell`` lies in
neighbouring cells: each body looks at the rest of its cell, the cell above it and the
three cells of the next column, so each pair is met once. A *big* body (much longer
than the rest, e.g. a long lead) looks as far as ``2·r_max + reach`` needs. These are
the candidates of the k-d tree of :func:`coilpath.collision.candidate_pairs` (up to a
relative slack of 1e-9 at the search radius, so rounding never drops one); each gets
the exact separation :func:`coilpath.geometry.sat_separation_scalar` with the lower
index as ``A``. :func:`clearance_min` keeps only the per-time minimum below the horizon
(ties to the smallest ``(i, j)``), so no pair array is ever built;
:func:`candidate_separations` returns the candidates (counted first, then written), for
:func:`coilpath.collision.pair_separations`. Both equal the k-d tree path bit for bit
on every pair closer than the horizon (tested).

The cells are counted into a dense table when there are at most ``4N + 1024`` of them
(a compact formation), else found by binary search in the sorted cell keys (a
formation strung out over a long diagonal). The times run in parallel (numba
``prange``) when there is enough work; each time is independent, so the result does
not depend on the threads.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange  # a dependency; the k-d tree path of collision.exact is its reference

from ..geometry import sat_separation_scalar
from .broad import SLACK, search_radii

__all__ = ["PARALLEL_BODY_TIMES", "candidate_separations", "clearance_min"]

#: Bodies × times from which the times are spread over the cores (below, one thread:
#: starting the pool costs more than it saves).
PARALLEL_BODY_TIMES = 1 << 16
# Relative slack of the candidate test: a pair a rounding error beyond r_i + r_j + reach stays in.
_SLACK = SLACK


def _sep(cx, cy, ux, uy, a, h, t, lo, hi):
    return sat_separation_scalar(
        cx[t, lo], cy[t, lo], ux[t, lo], uy[t, lo], a[t, lo], h[lo],
        cx[t, hi], cy[t, hi], ux[t, hi], uy[t, hi], a[t, hi], h[hi],
    )  # fmt: skip


def _cells(cx, cy, t, cell):
    """The bodies of time ``t`` by cell: ``(nx, ny, dense, start, order, sorted_keys)``."""
    N = cx.shape[1]
    x0, x1, y0, y1 = cx[t, 0], cx[t, 0], cy[t, 0], cy[t, 0]
    for i in range(1, N):
        x0, x1 = min(x0, cx[t, i]), max(x1, cx[t, i])
        y0, y1 = min(y0, cy[t, i]), max(y1, cy[t, i])
    nx = int((x1 - x0) / cell) + 1
    ny = int((y1 - y0) / cell) + 1
    key = np.empty(N, dtype=np.int64)
    for i in range(N):
        key[i] = min(nx - 1, int((cx[t, i] - x0) / cell)) * ny + min(ny - 1, int((cy[t, i] - y0) / cell))
    dense = nx * ny <= 4 * N + 1024
    if dense:  # counting sort into the cells: start[k] .. start[k + 1] are cell k's bodies
        start = np.zeros(nx * ny + 1, dtype=np.int64)
        for i in range(N):
            start[key[i] + 1] += 1
        for k in range(nx * ny):
            start[k + 1] += start[k]
        fill = start[:-1].copy()
        order = np.empty(N, dtype=np.int64)
        for i in range(N):
            order[fill[key[i]]] = i
            fill[key[i]] += 1
    else:  # too many cells for a table: binary search in the sorted keys
        order = np.argsort(key, kind="mergesort")
        start = np.zeros(1, dtype=np.int64)  # unused on this branch
    return nx, ny, dense, start, order, key[order]


def _span(dense, start, sorted_keys, k0, k1):
    """Positions (in cell order) of the bodies in cells ``k0 … k1``."""
    if dense:
        return start[k0], start[k1 + 1]
    return np.searchsorted(sorted_keys, k0, side="left"), np.searchsorted(sorted_keys, k1, side="right")


def _scan(cx, cy, ux, uy, a, h, big, cell, q_big, horizon, t, mode, out_t, out_i, out_j, out_s, at):
    """Every candidate pair of time ``t`` (centres within ``cell``, or ``q_big`` with a big body).

    ``mode`` 0: returns ``(min sep below horizon, i, j)`` (ties to the smallest pair);
    1: returns the number of candidates; 2: writes them with their separations from ``at``.
    """
    N = cx.shape[1]
    nx, ny, dense, start, order, sorted_keys = _cells(cx, cy, t, cell)
    # The bodies in cell order, so the scans below read memory in sequence.
    xs, ys, bs = cx[t][order], cy[t][order], big[order]
    best, bi, bj, n = horizon, -1, -1, 0
    m_big = math.ceil(q_big / cell)
    for p in range(N):
        i, k = order[p], sorted_keys[p]
        gx, gy = k // ny, k % ny
        if bs[p]:  # a big body against every body within q_big (each big-big pair once)
            reach2, lo_x, hi_x = q_big * q_big * _SLACK, max(0, gx - m_big), min(nx - 1, gx + m_big)
        else:  # each ordinary pair once: this cell's rest and the one above, then the next column's three
            reach2, lo_x, hi_x = cell * cell * _SLACK, gx, min(nx - 1, gx + 1)
        for cgx in range(lo_x, hi_x + 1):
            if bs[p]:
                q0, q1 = _span(
                    dense, start, sorted_keys, cgx * ny + max(0, gy - m_big), cgx * ny + min(ny - 1, gy + m_big)
                )
            elif cgx == gx:
                q0, q1 = p + 1, _span(dense, start, sorted_keys, k, k + (1 if gy + 1 < ny else 0))[1]
            else:
                q0, q1 = _span(dense, start, sorted_keys, cgx * ny + max(0, gy - 1), cgx * ny + min(ny - 1, gy + 1))
            for q in range(q0, q1):
                j = order[q]
                if abs(j - i) < 2 or (bs[q] and (not bs[p] or j < i)):
                    continue
                dx, dy = xs[q] - xs[p], ys[q] - ys[p]
                if dx * dx + dy * dy > reach2:
                    continue
                lo, hi = min(i, j), max(i, j)
                if mode == 1:
                    n += 1
                    continue
                sep = _sep(cx, cy, ux, uy, a, h, t, lo, hi)
                if mode == 2:
                    out_t[at + n], out_i[at + n], out_j[at + n], out_s[at + n] = t, lo, hi, sep
                    n += 1
                elif sep < best or (sep == best and sep < horizon and (lo < bi or (lo == bi and hi < bj))):
                    best, bi, bj = sep, lo, hi
    return best, bi, bj, n


def _one_time(cx, cy, ux, uy, a, h, big, cell, q_big, horizon, out_v, out_p, t):
    """Minimum separation below ``horizon`` of the bodies at time ``t``; into ``out_v[t]``, ``out_p[t]``."""
    e = np.empty(0, dtype=np.int64)
    best, bi, bj, _ = _scan(cx, cy, ux, uy, a, h, big, cell, q_big, horizon, t, 0, e, e, e, np.empty(0), 0)
    out_v[t] = best
    out_p[t, 0] = bi
    out_p[t, 1] = bj


def _candidates(cx, cy, ux, uy, a, h, big, cell, q_big):
    """Every candidate pair of every time with its separation: ``(t, i, j, sep)``, by time (threads over times)."""
    T = cx.shape[0]
    e = np.empty(0, dtype=np.int64)
    counts = np.zeros(T + 1, dtype=np.int64)
    for t in prange(T):
        counts[t + 1] = _scan(cx, cy, ux, uy, a, h, big, cell, q_big, 0.0, t, 1, e, e, e, np.empty(0), 0)[3]
    for t in range(T):
        counts[t + 1] += counts[t]
    out_t = np.empty(counts[T], dtype=np.int64)
    out_i = np.empty(counts[T], dtype=np.int64)
    out_j = np.empty(counts[T], dtype=np.int64)
    out_s = np.empty(counts[T])
    for t in prange(T):
        _scan(cx, cy, ux, uy, a, h, big, cell, q_big, 0.0, t, 2, out_t, out_i, out_j, out_s, counts[t])
    return out_t, out_i, out_j, out_s


def _all_times_serial(cx, cy, ux, uy, a, h, big, cell, q_big, horizon, out_v, out_p):
    for t in range(cx.shape[0]):
        _one_time(cx, cy, ux, uy, a, h, big, cell, q_big, horizon, out_v, out_p, t)


def _all_times_parallel(cx, cy, ux, uy, a, h, big, cell, q_big, horizon, out_v, out_p):
    for t in prange(cx.shape[0]):
        _one_time(cx, cy, ux, uy, a, h, big, cell, q_big, horizon, out_v, out_p, t)


_sep = njit(cache=True, inline="always")(_sep)
_cells = njit(cache=True)(_cells)
_span = njit(cache=True, inline="always")(_span)
_scan = njit(cache=True)(_scan)
_one_time = njit(cache=True)(_one_time)
_candidates = njit(cache=True, parallel=True)(_candidates)
_all_times_serial = njit(cache=True)(_all_times_serial)
_all_times_parallel = njit(cache=True, parallel=True)(_all_times_parallel)


def clearance_min(c, u, a, h, horizon):
    """Per-time minimum separation below ``horizon`` and its pair, from body frames.

    Parameters
    ----------
    c, u : ndarray, shape (T, N, 2)
        Body centres (m) and unit axes (:func:`coilpath.geometry.body_frames`).
    a : ndarray, shape (T, N)
        Half-lengths (m).
    h : ndarray, shape (N,)
        Half-widths (m).
    horizon : float
        Saturation level (m), finite and > 0.

    Returns
    -------
    value : ndarray, shape (T,)
        ``min(horizon, min over pairs j − i >= 2 of sep)`` (m).
    pair : ndarray of int, shape (T, 2)
        The pair attaining it (smallest ``(i, j)`` on ties), ``(-1, -1)`` at the horizon.

    Examples
    --------
    Four bodies folded on themselves (body 3 crosses body 0):

    >>> from coilpath.formation import Formation
    >>> from coilpath.geometry import body_frames
    >>> f = Formation.uniform(4, 2.0, 0.3, 0.2)
    >>> xy = np.array([[[0.0, 0.0], [1.6, 0.0], [1.6, 0.6], [0.0, 0.6], [0.0, -1.0]]])
    >>> value, pair = clearance_min(*body_frames(xy, f), 0.5)
    >>> value.round(12).tolist(), pair.tolist()
    ([-0.35], [[0, 3]])
    """
    T, N = a.shape
    value = np.full(T, float(horizon))
    pair = np.full((T, 2), -1, dtype=np.int64)
    if T == 0 or N < 3:
        return value, pair
    args, _ = _frames(c, u, a, h, math.sqrt(2.0) * float(horizon))
    kernel = _all_times_parallel if T * N >= PARALLEL_BODY_TIMES else _all_times_serial
    kernel(*args, float(horizon), value, pair)
    return value, pair.astype(np.intp, copy=False)


def _frames(c, u, a, h, reach):
    """The kernels' arguments: frame columns, half-widths, big bodies, the cell and the big bodies' reach."""
    N = a.shape[1]
    h = np.ascontiguousarray(np.broadcast_to(h, (N,)), dtype=np.float64)
    r, big, cell, q_big = search_radii(a, h, reach)  # the numpy broad phase's radii (collision.broad)
    cols = [np.ascontiguousarray(v) for v in (c[..., 0], c[..., 1], u[..., 0], u[..., 1], a)]
    return (*cols, h, big, cell, q_big), r


def candidate_separations(c, u, a, h, reach):
    """The broad phase's candidate pairs of every time and their exact separations (compiled).

    The pairs of :func:`coilpath.collision.candidate_pairs` (``j − i >= 2``, centres
    within ``2·r_small + reach``, or ``2·r_max + reach`` when a big body is one of them)
    with the SAT separation of each, ``i < j``, in time order.

    Parameters
    ----------
    c, u, a, h
        Body frames as in :func:`clearance_min`.
    reach : float
        Extra centre distance (m), >= 0.

    Returns
    -------
    t_index, i, j : ndarray of int, shape (M,)
    sep : ndarray, shape (M,)
        m.

    Examples
    --------
    >>> from coilpath.formation import Formation
    >>> from coilpath.geometry import body_frames
    >>> f = Formation.uniform(4, 2.0, 0.3, 0.2)
    >>> xy = np.array([[[0.0, 0.0], [1.6, 0.0], [1.6, 0.6], [0.0, 0.6], [0.0, -1.0]]])
    >>> t, i, j, sep = candidate_separations(*body_frames(xy, f), 0.7)
    >>> sorted(zip(i.tolist(), j.tolist(), sep.round(12).tolist()))
    [(0, 2, 0.3), (0, 3, -0.35), (1, 3, 1.3)]
    """
    T, N = a.shape
    if T == 0 or N < 3:
        e = np.empty(0, dtype=np.intp)
        return e, e.copy(), e.copy(), np.empty(0)
    args, _ = _frames(c, u, a, h, float(reach))
    t, i, j, sep = _candidates(*args)
    return t.astype(np.intp, copy=False), i.astype(np.intp, copy=False), j.astype(np.intp, copy=False), sep
