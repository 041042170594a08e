"""Time-optimal path parametrisation (TOPP) on a grid: the fastest ``x = ṡ²`` under linear limits.

The lead moves along its path with arc position ``s``, speed ``ṡ`` and acceleration
``u = s̈``; with ``x = ṡ²``, ``dx/ds = 2u``. On a grid ``s_0 < … < s_{N−1}`` the lead's
acceleration is constant on each interval, so ``x_{j+1} = x_j + 2 Δ_j u_j`` exactly and
the interval takes ``2 Δ_j / (ṡ_j + ṡ_{j+1})``. The limits of interval ``j`` are
*two-sided rows* ``|a_jm u_j + b_jm x_j| <= 1`` (any linear acceleration limit,
normalised) and node bounds ``0 <= x_j <= x̄_j`` (speed limits). The traversal time is
smallest when every ``x_j`` is as large as the limits and the end speed allow.

Two solvers of the same discrete problem:

* ``"toppra"`` — TOPP-RA (Pham & Pham 2018, the ``toppra`` package): a backward pass of
  controllable sets and a greedy forward pass, each step a two-variable LP solved by
  Seidel's algorithm (compiled).
* ``"passes"`` — the classic forward/backward pass in numpy: for a given ``x`` the rows
  bound ``u`` to ``[u_min(x), u_max(x)]`` with ``u_min`` convex and ``u_max`` concave
  piecewise-linear in ``x``, so the largest admissible ``x`` (the maximum-velocity
  curve), the largest ``x_j`` from which ``x_{j+1}`` is reachable by braking, and the
  smallest from which it is reachable by accelerating are each the root of a convex
  piecewise-linear function, found exactly by Newton's method (monotone, a handful of
  steps); forward, ``x_{j+1} = min(x̄'_{j+1}, x_j + 2 Δ_j u_max(x_j))``.

Both are checked against each other in the tests. The greedy forward pass gives the
largest feasible ``x`` at every knot (so the least time) when a larger ``x_j`` never lowers
the speeds reachable at ``j + 1``: ``x + 2Δ u_max(x)`` nondecreasing, i.e.
``2 Δ_j |b/a| < 1`` on every row (knots close enough where ``x`` weighs in the limits);
the tests check that maximum against an independent LP per knot.

Examples
--------
A lead limited to 1 m/s² from rest to rest over 4 m (bang-bang: 2 m up, 2 m down):

>>> s = np.linspace(0.0, 4.0, 9)
>>> a = np.ones((9, 1))  # |u| <= 1
>>> x = time_optimal(s, a, np.zeros((9, 1)), np.full(9, 100.0), start=0.0, end=0.0)
>>> np.sqrt(x).round(6).tolist()
[0.0, 1.0, 1.414214, 1.732051, 2.0, 1.732051, 1.414214, 1.0, 0.0]
>>> round(traversal_time(s, x), 6)  # 2 · sqrt(2 · 2 m / 1 m/s²)
4.0
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .checks import check_array
from .errors import CoilpathError, InputError

__all__ = ["METHODS", "InfeasibleProfileError", "time_optimal", "traversal_time"]

FloatArray = NDArray[np.float64]

#: Solvers of :func:`time_optimal`.
METHODS = ("toppra", "passes")
# Newton steps on a convex piecewise-linear function: each lands on a new piece and the
# pieces are the rows, so this bounds the loop; in practice 2–4 steps.
_MAX_NEWTON = 200
# Relative slack in x accepted as "on the bound" by the Newton roots.
_XTOL = 1e-13


class InfeasibleProfileError(CoilpathError):
    """No lead motion meets the limits with the given start and end speeds."""


def traversal_time(s: ArrayLike, x: ArrayLike) -> float:
    """Time (s) to run the grid ``s`` (m) at squared speeds ``x`` (m²/s²), constant acceleration per interval.

    Examples
    --------
    >>> traversal_time([0.0, 1.0, 3.0], [1.0, 1.0, 1.0])
    3.0
    """
    s, v = np.asarray(s, dtype=float), np.sqrt(np.asarray(x, dtype=float))
    with np.errstate(divide="ignore"):
        return float(np.sum(2.0 * np.diff(s) / (v[:-1] + v[1:])))


def _check(s, a, b, xbound, start, end):
    s = check_array("s", s, ndim=1, min_size=2)
    if not np.diff(s).min() > 0:
        raise InputError("s", "increasing grid positions", s)
    N = s.shape[0]
    a = check_array("a", a, ndim=2)
    b = check_array("b", b, ndim=2)
    if a.shape[0] != N or b.shape != a.shape:
        raise InputError("a", f"rows of shape ({N}, M) for a and b", f"{a.shape} and {b.shape}")
    xbound = check_array("xbound", xbound, ndim=1)
    if xbound.shape != (N,) or not xbound.min() >= 0:
        raise InputError("xbound", f"one bound >= 0 per grid position, shape ({N},)", xbound)
    for name, v in (("start", start), ("end", end)):
        if v is not None and not (math.isfinite(v) and v >= 0):
            raise InputError(name, "a squared speed >= 0 (m²/s²) or None (free)", v)
    return s, a, b, xbound


def time_optimal(
    s: ArrayLike,
    a: ArrayLike,
    b: ArrayLike,
    xbound: ArrayLike,
    *,
    start: float | None = None,
    end: float | None = None,
    method: str = "toppra",
) -> FloatArray:
    """The largest squared speeds ``x_j`` (m²/s²) meeting the rows, the bounds and the end conditions.

    Parameters
    ----------
    s : array_like, shape (N,)
        Grid of arc positions (m), increasing.
    a, b : array_like, shape (N, M)
        Rows ``|a_jm u + b_jm x_j| <= 1`` on interval ``j`` (the last row is not used):
        ``a`` in s²/m, ``b`` in s²/m².
    xbound : array_like, shape (N,)
        Upper bounds of ``x_j`` (m²/s²).
    start, end : float, optional
        Squared speeds at the first and last grid position; None: free (as fast as the limits allow).
    method : {"toppra", "passes"}
        The solver (module notes).

    Returns
    -------
    ndarray, shape (N,)

    Raises
    ------
    InfeasibleProfileError
        The end conditions cannot be met (e.g. a start speed too high to brake from).

    Examples
    --------
    See the module notes.
    """
    s, a, b, xbound = _check(s, a, b, xbound, start, end)
    if method not in METHODS:
        raise InputError("method", " or ".join(METHODS), method)
    solve = _toppra if method == "toppra" else _passes
    return solve(s, a, b, xbound, start, end)


# ---------------------------------------------------------------------------
# The classic passes
# ---------------------------------------------------------------------------


def _u_bounds(p, q, x):
    """``u_min(x) = max(−p − q x)`` and ``u_max(x) = min(p − q x)`` with the slopes of the active rows."""
    lo = -p - q * x
    hi = p - q * x
    i, k = int(np.argmax(lo)), int(np.argmin(hi))
    return lo[i], -q[i], hi[k], -q[k]


def _largest_root(f, x_hi):
    """Largest ``x`` in ``[0, x_hi]`` with convex piecewise-linear ``f(x) <= 0`` (``f(0) < 0``), Newton from x_hi."""
    x = x_hi
    for _ in range(_MAX_NEWTON):
        val, slope = f(x)
        if val <= _XTOL * max(1.0, x) or not slope > 0:
            return x
        x = max(x - val / slope, 0.0)
    return x


def _passes(s, a, b, xbound, start, end):
    N = s.shape[0]
    delta = np.diff(s)
    with np.errstate(divide="ignore", invalid="ignore"):
        # |a u + b x| <= 1 gives u in [−p − q x, p − q x]; rows with a = 0 bound x alone.
        p = np.where(a != 0, 1.0 / np.abs(a), np.inf)
        q = np.where(a != 0, b / a, 0.0)
        xrow = np.where((a == 0) & (b != 0), 1.0 / np.abs(b), np.inf).min(axis=1)
    cap = np.minimum(xbound, xrow)
    # The maximum-velocity curve: largest x with u_min(x) <= u_max(x).
    mvc = np.empty(N)
    for j in range(N - 1):
        pj, qj = p[j], q[j]

        def gap(x, pj=pj, qj=qj):
            lo, dlo, hi, dhi = _u_bounds(pj, qj, x)
            return lo - hi, dlo - dhi

        mvc[j] = _largest_root(gap, cap[j])
    mvc[-1] = cap[-1]
    hi = np.empty(N)
    lo = np.zeros(N)
    if end is None:
        hi[-1], lo[-1] = mvc[-1], 0.0
    else:
        if end > mvc[-1] * (1.0 + 1e-12):
            raise InfeasibleProfileError(f"the end speed {math.sqrt(end):.6g} m/s is above the limits there")
        hi[-1] = lo[-1] = end
    for j in range(N - 2, -1, -1):
        pj, qj, d, h_next, l_next = p[j], q[j], delta[j], hi[j + 1], lo[j + 1]

        def brake(x, pj=pj, qj=qj, d=d, h_next=h_next):
            u, du, _, _ = _u_bounds(pj, qj, x)
            return x + 2.0 * d * u - h_next, 1.0 + 2.0 * d * du

        hi[j] = _largest_root(brake, mvc[j])
        if l_next > 0:
            # Smallest x from which accelerating reaches lo_{j+1}: x + 2Δ u_max(x) is concave, Newton from 0.
            x = 0.0
            for _ in range(_MAX_NEWTON):
                _, _, u, du = _u_bounds(pj, qj, x)
                val = x + 2.0 * d * u - l_next
                if val >= -_XTOL * max(1.0, l_next) or not 1.0 + 2.0 * d * du > 0:
                    break
                x -= val / (1.0 + 2.0 * d * du)
            lo[j] = x
        if lo[j] > hi[j] * (1.0 + 1e-9):
            raise InfeasibleProfileError(
                f"no lead motion from s = {s[j]:.6g} m reaches the end speed within the limits"
            )
    x = np.empty(N)
    x[0] = hi[0] if start is None else start
    if not lo[0] * (1.0 - 1e-9) - 1e-15 <= x[0] <= hi[0] * (1.0 + 1e-9) + 1e-15:
        raise InfeasibleProfileError(
            f"the start speed {math.sqrt(x[0]):.6g} m/s cannot be kept within the limits "
            f"(admissible {math.sqrt(lo[0]):.6g} to {math.sqrt(hi[0]):.6g} m/s)"
        )
    x[0] = min(x[0], hi[0])
    for j in range(N - 1):
        _, _, u, _ = _u_bounds(p[j], q[j], x[j])
        x[j + 1] = max(min(hi[j + 1], x[j] + 2.0 * delta[j] * u), 0.0)
    return x


# ---------------------------------------------------------------------------
# toppra
# ---------------------------------------------------------------------------


def _toppra(s, a, b, xbound, start, end):
    import toppra
    import toppra.algorithm
    import toppra.constraint

    toppra.setup_logging("ERROR")
    M = a.shape[1]

    class Rows(toppra.constraint.LinearConstraint):
        """The rows as given (collocation: they already hold both ends of each interval)."""

        def __init__(self):
            super().__init__()
            self.identical = True
            self.set_discretization_type(toppra.constraint.DiscretizationType.Collocation)

        def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
            F = np.vstack((np.eye(M), -np.eye(M)))
            xb = np.column_stack((np.zeros_like(xbound), xbound))
            return a, b, np.zeros_like(a), F, np.ones(2 * M), None, xb

    end_range = (0.0, float(xbound[-1])) if end is None else (end, end)

    class Optimal(toppra.algorithm.TOPPRA):
        def compute_controllable_sets(self, sdmin, sdmax):
            # The end as an interval of squared speeds (free end: anything admissible there).
            return super().compute_controllable_sets(math.sqrt(end_range[0]), math.sqrt(end_range[1]))

    path = toppra.SplineInterpolator([s[0], s[-1]], [[s[0]], [s[-1]]])
    inst = Optimal([Rows()], path, gridpoints=s, solver_wrapper="seidel")
    K = inst.compute_controllable_sets(0.0, 0.0)
    if np.isnan(K).any():
        raise InfeasibleProfileError("no lead motion reaches the end speed within the limits")
    x0 = float(K[0, 1]) if start is None else start
    if not K[0, 0] - 1e-9 <= x0 <= K[0, 1] + 1e-9:
        raise InfeasibleProfileError(
            f"the start speed {math.sqrt(x0):.6g} m/s cannot be kept within the limits "
            f"(admissible {math.sqrt(K[0, 0]):.6g} to {math.sqrt(K[0, 1]):.6g} m/s)"
        )
    _, sd, _ = inst.compute_parameterization(math.sqrt(min(max(x0, K[0, 0]), K[0, 1])), 0.0)
    if sd is None or np.isnan(sd).any():
        raise InfeasibleProfileError("toppra found no lead motion within the limits (badly conditioned grid)")
    return np.minimum(sd * sd, xbound)
