"""Compiled upper sums of the collision-probability bound (numba): one loop per corner term, no temporaries.

:func:`upper_sum` is the same sum as the numpy code of
:func:`coilpath.collision.bound.collision_probability_bound` (``_upper_sum``): for each
corner term the cells of ``|v|`` and ``s`` at their upper edges, ``Φ(z₁) + Φ(−z₂)`` (the
second only where it can exceed float's smallest value), 1 where the quadratic has no
real root, each weighted by the cell's probability, plus the mass beyond the grid. The
formulas are the numpy code's, term by term; ``Φ(x) = erfc(−x/√2)/2`` (the same function
as ``scipy.special.ndtr``, to rounding), and the sums run in one fixed order, so the
result does not depend on threads (it runs in parallel over the terms). The proof is in
docs/model.md ("Collision probability: the upper bound").
"""

from __future__ import annotations

import math

import numpy as np

try:
    from numba import njit, prange
except ImportError:  # pragma: no cover - exercised where numba is absent
    njit, prange = None, range

__all__ = ["AVAILABLE", "PARALLEL_CELLS", "cheap_bound", "upper_sum"]

AVAILABLE = njit is not None
#: Cells (terms × grid cells) from which the terms are spread over the cores: below, one thread
#: (waking the pool costs ~ms, more than the work of a small call, e.g. the designer's).
PARALLEL_CELLS = 1 << 18
_INV_SQRT2 = 1.0 / math.sqrt(2.0)


def _phi(x: float) -> float:
    return 0.5 * math.erfc(-x * _INV_SQRT2)


def _one(g0, gamma, c, sigma, eta, v_edges, s_edges, v_p, s_p, tail):
    """The upper sum of one corner term (see :func:`coilpath.collision.bound.collision_probability_bound`)."""
    b2 = 2.0 * gamma * gamma
    beta2 = 1.0 + b2
    beta = math.sqrt(beta2)
    k = 2.0 * sigma * c
    kap = k * (1.0 + eta) * b2 / beta2
    a = -g0 / sigma
    kv = k * (1.0 + 1.0 / eta) / beta2
    far = 2.0 * kap * 38.0 > beta
    total = 0.0
    for iv in range(v_p.size):
        ve = v_edges[iv + 1]
        row = 0.0
        for js in range(s_p.size):
            R = a + k * s_edges[js + 1] + kv * ve * ve
            disc = beta2 - 4.0 * kap * R
            if disc > 0.0:
                root = math.sqrt(disc)
                p = _phi(2.0 * R / (beta + root))
                if far:
                    p += _phi(-(beta + root) / (2.0 * kap))
                if p > 1.0:
                    p = 1.0
            else:
                p = 1.0
            row += p * s_p[js]
        total += row * v_p[iv]
    return total + tail


def _all(g0, gamma, c, sigma, eta, v_edges, s_edges, v_p, s_p, tail, out):
    for m in prange(g0.size):
        out[m] = _one(g0[m], gamma[m], c[m], sigma, eta, v_edges, s_edges, v_p, s_p, tail)


def _all_serial(g0, gamma, c, sigma, eta, v_edges, s_edges, v_p, s_p, tail, out):
    for m in range(g0.size):
        out[m] = _one(g0[m], gamma[m], c[m], sigma, eta, v_edges, s_edges, v_p, s_p, tail)


def _cheap_one(sep, beta, sigma, sqrt_edges, p, tail):
    total = 0.0
    for q in range(p.size):
        total += _phi(-(sep / sigma - beta * sqrt_edges[q])) * p[q]
    total += tail
    return total if total < 1.0 else 1.0


def _cheap_all(sep, beta, sigma, sqrt_edges, p, tail, out):
    for m in prange(sep.size):
        out[m] = _cheap_one(sep[m], beta[m], sigma, sqrt_edges, p, tail)


def _cheap_all_serial(sep, beta, sigma, sqrt_edges, p, tail, out):
    for m in range(sep.size):
        out[m] = _cheap_one(sep[m], beta[m], sigma, sqrt_edges, p, tail)


if AVAILABLE:  # pragma: no branch
    _phi = njit(cache=True, inline="always")(_phi)
    _one = njit(cache=True)(_one)
    _all = njit(cache=True, parallel=True)(_all)
    _all_serial = njit(cache=True)(_all_serial)
    _cheap_one = njit(cache=True, inline="always")(_cheap_one)
    _cheap_all = njit(cache=True, parallel=True)(_cheap_all)
    _cheap_all_serial = njit(cache=True)(_cheap_all_serial)


def cheap_bound(sep, beta, sigma: float, sqrt_edges, p, tail: float) -> np.ndarray:
    """``min(Σ_q Φ(−(sep/σ − β √e_q)) p_q + tail, 1)`` per pair: the cheap bound's χ²₄ upper sum.

    Examples
    --------
    >>> from scipy.special import chdtr, chdtrc
    >>> e = np.array([0.0, 4.0, 120.0])
    >>> p = cheap_bound(np.array([0.3]), np.array([1.4]), 0.05, np.sqrt(e[1:]), np.diff(chdtr(4, e)), chdtrc(4, 120.0))
    >>> round(float(p[0]), 6)
    0.406414
    """
    sep, beta = (np.ascontiguousarray(x, dtype=float) for x in (sep, beta))
    out = np.empty(sep.size)
    run = _cheap_all if sep.size * p.size >= PARALLEL_CELLS else _cheap_all_serial
    run(sep, beta, float(sigma), np.ascontiguousarray(sqrt_edges), np.ascontiguousarray(p), float(tail), out)
    return out


def upper_sum(g0, gamma, c, sigma: float, eta: float, grid) -> np.ndarray:
    """Upper sums of the corner terms ``(g0, gamma, c)`` (each shape (M,)) on ``grid`` (edges, cell masses, tail).

    Examples
    --------
    >>> from scipy.special import ndtr
    >>> from scipy.stats import chi2
    >>> v, s = np.array([0.0, 1.0, 10.0]), np.array([0.0, 3.0, 110.0])
    >>> grid = (v, s, 2.0 * np.diff(ndtr(v)), np.diff(chi2.cdf(s, 3)), 2.0 * ndtr(-10.0) + chi2.sf(110.0, 3))
    >>> p = upper_sum(np.array([0.2]), np.array([0.5]), np.array([0.3]), 0.05, 0.5, grid)
    >>> round(float(p[0]), 6)  # the numpy sums of coilpath.collision.bound give the same
    0.390664
    """
    v_edges, s_edges, v_p, s_p, tail = grid
    g0, gamma, c = (np.ascontiguousarray(x, dtype=float) for x in (g0, gamma, c))
    out = np.empty(g0.size)
    run = _all if g0.size * v_p.size * s_p.size >= PARALLEL_CELLS else _all_serial
    run(g0, gamma, c, float(sigma), float(eta), v_edges, s_edges, v_p, s_p, float(tail), out)
    return out
