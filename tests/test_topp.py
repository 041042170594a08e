"""Tests of coilpath.topp: the classic passes and toppra solve the same discrete problem, and its answer is the
largest feasible speed at every knot (checked by an independent LP per knot)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from coilpath.errors import InputError
from coilpath.topp import InfeasibleProfileError, time_optimal, traversal_time


def _problem(seed, n, m):
    """A random grid with a lead row |u| <= A and m agent rows |r u + r' x| <= A.

    Knots close enough that 2Δ|r'/r| < 1 (here <= 0.6): the grids where a larger speed at
    one knot never lowers the reachable speeds at the next (so the greedy pass is optimal).
    """
    rng = np.random.default_rng(seed)
    s = np.concatenate(([0.0], np.cumsum(rng.uniform(0.02, 0.1, n - 1))))
    A = rng.uniform(0.3, 2.0)
    r = rng.uniform(0.5, 1.7, (n, m))
    dr = rng.uniform(-1.5, 1.5, (n, m))
    a = np.hstack((np.ones((n, 1)), r)) / A
    b = np.hstack((np.zeros((n, 1)), dr)) / A
    xbound = rng.uniform(0.5, 4.0, n)
    return s, a, b, xbound


def _feasible(s, a, b, xbound, x, tol=1e-9):
    u = np.diff(x) / (2 * np.diff(s))
    rows = np.abs(a[:-1] * u[:, None] + b[:-1] * x[:-1, None])
    return rows.max() <= 1 + tol and np.all(x <= xbound * (1 + tol)) and np.all(x >= -tol)


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    n=st.integers(3, 40),
    m=st.integers(0, 6),
    ends=st.sampled_from(["free", "rest", "start"]),
)
def test_passes_and_toppra_agree_and_are_feasible(seed, n, m, ends):
    s, a, b, xbound = _problem(seed, n, m)
    kw = {"free": {}, "rest": {"start": 0.0, "end": 0.0}, "start": {"start": 0.0, "end": None}}[ends]
    x1 = time_optimal(s, a, b, xbound, method="passes", **kw)
    x2 = time_optimal(s, a, b, xbound, method="toppra", **kw)
    assert _feasible(s, a, b, xbound, x1)
    assert _feasible(s, a, b, xbound, x2, tol=1e-6)  # toppra's LP tolerances
    np.testing.assert_allclose(x1, x2, rtol=1e-5, atol=1e-8)
    assert traversal_time(s, x1) == pytest.approx(traversal_time(s, x2), rel=1e-5)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_profile_is_the_largest_feasible_speed_at_every_knot(seed):
    # Independently: for each knot j, an LP in x_0..x_{N-1} maximises x_j under the same rows
    # (u_j = (x_{j+1} − x_j)/(2Δ_j) makes every row linear in x). TOPP's x is that maximum everywhere.
    s, a, b, xbound = _problem(seed, 12, 3)
    x = time_optimal(s, a, b, xbound, method="passes", start=0.0, end=0.0)
    N, d = s.size, np.diff(s)
    A_ub, b_ub = [], []
    for j in range(N - 1):
        for am, bm in zip(a[j], b[j], strict=True):
            row = np.zeros(N)
            row[j + 1] += am / (2 * d[j])
            row[j] += -am / (2 * d[j]) + bm
            A_ub += [row, -row]
            b_ub += [1.0, 1.0]
    bounds = [(0.0, 0.0)] + [(0.0, xb) for xb in xbound[1:-1]] + [(0.0, 0.0)]
    for j in range(1, N - 1):
        c = np.zeros(N)
        c[j] = -1.0
        lp = linprog(c, A_ub=np.array(A_ub), b_ub=b_ub, bounds=bounds, method="highs")
        assert lp.status == 0
        assert x[j] == pytest.approx(-lp.fun, rel=1e-9, abs=1e-12)


def test_infeasible_ends_and_bad_input():
    s = np.linspace(0.0, 1.0, 11)
    a, b = np.ones((11, 1)), np.zeros((11, 1))  # |u| <= 1 m/s²
    for method in ("passes", "toppra"):
        # From 3 m/s no lead brakes to rest within 1 m at 1 m/s² (it needs 4.5 m).
        with pytest.raises(InfeasibleProfileError):
            time_optimal(s, a, b, np.full(11, 100.0), start=9.0, end=0.0, method=method)
    with pytest.raises(InputError, match="method"):
        time_optimal(s, a, b, np.full(11, 1.0), method="bobrow")
    with pytest.raises(InputError, match="s = "):
        time_optimal(s[::-1], a, b, np.full(11, 1.0))
    with pytest.raises(InputError, match="xbound"):
        time_optimal(s, a, b, np.full(10, 1.0))
    with pytest.raises(InputError, match="start"):
        time_optimal(s, a, b, np.full(11, 1.0), start=-1.0)
