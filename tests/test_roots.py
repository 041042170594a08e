"""coilpath.roots: Brent's method returns scipy.optimize.brentq's float, call for call, on random functions."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq as scipy_brentq

from coilpath.errors import CoilpathError, InputError
from coilpath.roots import RTOL_MIN, brentq, fminbound


def _counted(f):
    calls = []

    def g(x):
        calls.append(x)
        return f(x)

    return g, calls


@settings(max_examples=300, deadline=None)
@given(
    coef=st.lists(st.floats(-5.0, 5.0, allow_subnormal=False), min_size=2, max_size=6),
    a=st.floats(-3.0, 3.0),
    width=st.floats(1e-6, 6.0),
    xtol=st.sampled_from([1e-3, 1e-6, 1e-10, 2e-12]),
    rtol=st.sampled_from([RTOL_MIN, 1e-9]),
    wiggle=st.floats(0.0, 3.0),
)
def test_the_same_float_and_the_same_calls_as_scipy(coef, a, width, xtol, rtol, wiggle):
    def f(x):  # a polynomial plus a sine: smooth, kinked ones and flat ones
        return float(np.polyval(coef, x) + wiggle * math.sin(3.0 * x))

    b = a + width
    g1, ours = _counted(f)
    g2, theirs = _counted(f)
    try:
        want = scipy_brentq(g2, a, b, xtol=xtol, rtol=rtol, maxiter=100)
    except RuntimeError:  # no convergence: so neither
        with pytest.raises(CoilpathError, match="no root"):
            brentq(g1, a, b, xtol=xtol, rtol=rtol, maxiter=100)
        return
    except ValueError:  # no bracket: the same refusal
        with pytest.raises(InputError, match="opposite signs"):
            brentq(g1, a, b, xtol=xtol, rtol=rtol)
        return
    got = brentq(g1, a, b, xtol=xtol, rtol=rtol, maxiter=100)
    assert got == want  # the same float, bit for bit
    assert ours == theirs  # the same points, in the same order
    assert abs(f(got)) <= abs(f(a)) + abs(f(b))


def test_the_contact_scans_refinement_gets_scipys_root_on_its_own_separation():
    # The contact scan's root: the pair (0, 8) of the default run between 412.47 and 412.48 s.
    from coilpath.collision import pair_separation
    from coilpath.formation import bench_dragon
    from coilpath.kinematics import place_chain
    from coilpath.studies.contact_scan import front
    from coilpath.studies.trajectory import default_spiral_path

    f = front(bench_dragon(), 9)
    path = default_spiral_path(bench_dragon(), 0.55)

    def g(t):
        s = place_chain(path, f, np.array([t]))
        return float(pair_separation(s, f, [0], [8])[0, 0])

    kw = {"xtol": 1e-10, "rtol": RTOL_MIN, "maxiter": 200}
    root = brentq(g, 412.47, 412.48, **kw)
    assert root == scipy_brentq(g, 412.47, 412.48, **kw)
    assert round(root, 6) == 412.473838  # the published first contact (docs/validation.md)


@pytest.mark.parametrize(("field", "kw"), [("xtol", {"xtol": 0.0}), ("rtol", {"rtol": 1e-17})])
def test_tolerances_are_checked(field, kw):
    with pytest.raises(InputError, match=field):
        brentq(lambda x: x, -1.0, 1.0, **kw)


def test_a_nan_is_an_error_not_a_root():
    with pytest.raises(CoilpathError, match="NaN"):
        brentq(lambda x: math.nan if x > 0.1 else x - 0.5, 0.0, 1.0)


def test_a_degenerate_step_divides_as_c_does():
    # f flat at 1e-202 magnitudes: the secant's f_cur - f_pre underflows to 0 (inf in C, bisection).
    def f(x):
        return 3.631253026418902e-202 * x + 3.631253026418902e-202 * math.sin(3.0 * x)

    assert brentq(f, -2.0, 3.0, xtol=1e-3) == scipy_brentq(f, -2.0, 3.0, xtol=1e-3)


def test_the_ends_and_an_exact_zero():
    assert brentq(lambda x: x, 0.0, 1.0) == 0.0 and brentq(lambda x: x - 1.0, 0.0, 1.0) == 1.0


@settings(max_examples=300, deadline=None)
@given(
    coef=st.lists(st.floats(-5.0, 5.0), min_size=1, max_size=5),
    a=st.floats(-3.0, 3.0),
    width=st.floats(1e-9, 6.0),
    at=st.floats(0.0, 1.0),
    xtol=st.sampled_from([1e-3, 1e-6, 1e-10, 2e-12]),
)
def test_a_bracketed_root_is_scipys_to_the_bit(coef, a, width, at, xtol):
    # A root r inside [a, b] by construction: (x - r) times a positive factor, plus a flat wiggle.
    b = a + width
    r = a + at * width

    def f(x):
        return float((x - r) * (1.0 + np.polyval(coef, x) ** 2) + 1e-3 * (x - r) ** 3)

    g1, ours = _counted(f)
    g2, theirs = _counted(f)
    got = brentq(g1, a, b, xtol=xtol, maxiter=200)
    assert got == scipy_brentq(g2, a, b, xtol=xtol, maxiter=200) and ours == theirs
    assert abs(got - r) <= 2 * xtol + 4 * RTOL_MIN * abs(r) + 1e-300 or f(got) == 0.0


@settings(max_examples=150, deadline=None)
@given(
    c=st.floats(-50.0, 50.0),
    k=st.floats(0.01, 40.0),
    w=st.floats(0.0, 30.0),
    lo=st.floats(-20.0, 20.0),
    width=st.floats(0.0, 30.0),
    xatol=st.sampled_from([1e-9, 1e-5, 1e-2]),
    maxiter=st.integers(1, 500),
)
def test_fminbound_is_scipys_bounded_minimize_scalar_bit_for_bit(c, k, w, lo, width, xatol, maxiter):
    from scipy.optimize import minimize_scalar

    def f(t):  # smooth with several local minima, some at the bounds: every kind of step
        return float(k * (t - c) ** 2 + 3.0 * math.sin(w * t) + math.cos(1.7 * t))

    calls = []
    x, fun, nfev = fminbound(lambda t: calls.append(float(t)) or f(t), lo, lo + width, xatol, maxiter)
    theirs = []
    want = minimize_scalar(
        lambda t: theirs.append(float(t)) or f(t),
        bounds=(lo, lo + width), method="bounded", options={"xatol": xatol, "maxiter": maxiter},
    )  # fmt: skip
    assert (x, fun, nfev) == (float(want.x), float(want.fun), int(want.nfev)) and calls == theirs


def test_fminbound_refuses_bad_bounds():
    with pytest.raises(InputError, match="x2"):
        fminbound(math.cos, 1.0, 0.0)
    with pytest.raises(InputError, match="x1"):
        fminbound(math.cos, math.nan, 0.0)
