"""Compiled clearance per time: a uniform-grid broad phase and the exact SAT in one loop (numba).

For each time the body centres are binned into square cells of side
``cell = 2·r_small + reach`` (``r_small`` the largest half-diagonal of the ordinary
bodies, ``reach = √2·horizon``), so every ordinary pair within ``r_i + r_j + reach``
lies in neighbouring cells. Each body ``i`` looks at the bodies ``j >= i + 2`` of its
3 × 3 cells; a *big* body (much longer than the rest, e.g. a long lead) looks as far
as its own radius needs, at every ``|j − i| >= 2``. A candidate within ``r_i + r_j +
reach`` (with a relative slack of 1e-9, so rounding never drops a pair) gets the exact
separation :func:`coilpath.geometry.sat_separation_scalar` with the lower index as
``A``, and only the per-time minimum below the horizon is kept (ties to the smallest
``(i, j)``): no pair array is ever built. This is the same clearance as the k-d tree
path of :mod:`coilpath.collision.exact` (every pair with ``sep < horizon`` is a
candidate of both), bit for bit (tested).

The cells are counted into a dense table when there are at most ``4N + 1024`` of them
(a compact formation), else found by binary search in the sorted cell keys (a
formation strung out over a long diagonal). The times run in parallel (numba
``prange``) when there is enough work; each time is independent, so the result does
not depend on the threads.
"""

from __future__ import annotations

import math

import numpy as np

try:
    from numba import njit, prange
except ImportError:  # pragma: no cover - exercised where numba is absent
    njit, prange = None, range

from ..geometry import sat_separation_scalar

__all__ = ["AVAILABLE", "PARALLEL_BODY_TIMES", "clearance_min"]

AVAILABLE = njit is not None
#: Bodies × times from which the times are spread over the cores (below, one thread:
#: starting the pool costs more than it saves).
PARALLEL_BODY_TIMES = 1 << 16
# Relative slack of the candidate test: a pair a rounding error beyond r_i + r_j + reach stays in.
_SLACK = 1.0 + 1e-9


def _pair(cx, cy, ux, uy, a, h, t, i, j, best, bi, bj, horizon):
    """The running minimum ``(best, bi, bj)`` updated with the pair ``i, j`` at time ``t``."""
    lo, hi = min(i, j), max(i, j)
    sep = sat_separation_scalar(
        cx[t, lo], cy[t, lo], ux[t, lo], uy[t, lo], a[t, lo], h[lo],
        cx[t, hi], cy[t, hi], ux[t, hi], uy[t, hi], a[t, hi], h[hi],
    )  # fmt: skip
    if sep < best or (sep == best and sep < horizon and (lo < bi or (lo == bi and hi < bj))):
        return sep, lo, hi
    return best, bi, bj


def _one_time(cx, cy, ux, uy, a, h, r, big, cell, reach, horizon, rmax, out_v, out_p, t):
    """Minimum separation below ``horizon`` of the bodies at time ``t``; into ``out_v[t]``, ``out_p[t]``."""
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
        sorted_keys = key[order]
    else:  # too many cells for a table: binary search in the sorted keys
        order = np.argsort(key, kind="mergesort")
        sorted_keys = key[order]
        start = np.zeros(1, dtype=np.int64)  # unused on this branch
    # The bodies in cell order, so the scans below read memory in sequence.
    xs, ys, rs, bs = cx[t][order], cy[t][order], r[order], big[order]
    best, bi, bj = horizon, -1, -1
    for p in range(N):
        i, k = order[p], sorted_keys[p]
        if bs[p]:
            continue
        gx, gy = k // ny, k % ny
        # Each ordinary pair once: the rest of this cell and the cell above it, then the
        # three cells of the next column (contiguous key ranges).
        stop_own = k + (1 if gy + 1 < ny else 0)
        ranges = 1
        if gx + 1 < nx:
            ranges = 2
        for which in range(ranges):
            if which == 0:
                k0, k1, q0 = k, stop_own, p + 1
            else:
                k0, k1 = (gx + 1) * ny + max(0, gy - 1), (gx + 1) * ny + min(ny - 1, gy + 1)
                q0 = -1
            if dense:
                q1 = start[k1 + 1]
                if q0 < 0:
                    q0 = start[k0]
            else:
                q1 = np.searchsorted(sorted_keys, k1, side="right")
                if q0 < 0:
                    q0 = np.searchsorted(sorted_keys, k0, side="left")
            xi, yi, ri = xs[p], ys[p], rs[p] + reach
            for q in range(q0, q1):
                j = order[q]
                if bs[q] or abs(j - i) < 2:
                    continue
                dx, dy, rr = xs[q] - xi, ys[q] - yi, ri + rs[q]
                if dx * dx + dy * dy <= rr * rr * _SLACK:
                    best, bi, bj = _pair(cx, cy, ux, uy, a, h, t, i, j, best, bi, bj, horizon)
    # A big body against every body within its own reach (each big-big pair once).
    for p in range(N):
        if not bs[p]:
            continue
        i, k = order[p], sorted_keys[p]
        gx, gy, m = k // ny, k % ny, math.ceil((rs[p] + rmax + reach) / cell)
        for cgx in range(max(0, gx - m), min(nx - 1, gx + m) + 1):
            k0, k1 = cgx * ny + max(0, gy - m), cgx * ny + min(ny - 1, gy + m)
            if dense:
                q0, q1 = start[k0], start[k1 + 1]
            else:
                q0 = np.searchsorted(sorted_keys, k0, side="left")
                q1 = np.searchsorted(sorted_keys, k1, side="right")
            for q in range(q0, q1):
                j = order[q]
                if abs(j - i) < 2 or (bs[q] and j < i):
                    continue
                dx, dy, rr = xs[q] - xs[p], ys[q] - ys[p], rs[p] + rs[q] + reach
                if dx * dx + dy * dy <= rr * rr * _SLACK:
                    best, bi, bj = _pair(cx, cy, ux, uy, a, h, t, i, j, best, bi, bj, horizon)
    out_v[t] = best
    out_p[t, 0] = bi
    out_p[t, 1] = bj


def _all_times_serial(cx, cy, ux, uy, a, h, r, big, cell, reach, horizon, rmax, out_v, out_p):
    for t in range(cx.shape[0]):
        _one_time(cx, cy, ux, uy, a, h, r, big, cell, reach, horizon, rmax, out_v, out_p, t)


def _all_times_parallel(cx, cy, ux, uy, a, h, r, big, cell, reach, horizon, rmax, out_v, out_p):
    for t in prange(cx.shape[0]):
        _one_time(cx, cy, ux, uy, a, h, r, big, cell, reach, horizon, rmax, out_v, out_p, t)


if AVAILABLE:
    _pair = njit(cache=True, inline="always")(_pair)
    _one_time = njit(cache=True)(_one_time)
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
    r = np.sqrt(a * a + h * h).max(axis=0)
    big = r > 1.25 * float(np.median(r))
    reach = math.sqrt(2.0) * float(horizon)
    cell = 2.0 * float(r[~big].max()) + reach
    cols = [np.ascontiguousarray(v) for v in (c[..., 0], c[..., 1], u[..., 0], u[..., 1], a)]
    kernel = _all_times_parallel if T * N >= PARALLEL_BODY_TIMES else _all_times_serial
    h = np.ascontiguousarray(np.broadcast_to(h, (N,)), dtype=np.float64)
    kernel(*cols, h, r, big, cell, reach, float(horizon), float(r.max()), value, pair)
    return value, pair.astype(np.intp, copy=False)
