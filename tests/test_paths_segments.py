"""Tests of coilpath.paths.segments: the closed forms of arcs and lines; the polar family's fast paths, bit for bit."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from coilpath.paths import (
    STEP_BACK_F_MAX,
    CircularArc,
    CompositePath,
    LineSegment,
    polar_frame,
    polar_step_back,
)


def test_arc_and_line_closed_forms():
    arc = CircularArc((1.0, 2.0), 3.0, 0.0, np.pi / 2)
    path = CompositePath([arc])
    np.testing.assert_allclose(path.point([0.0, 1.5 * np.pi]), [[4.0, 2.0], [1.0, 5.0]], atol=1e-14)
    np.testing.assert_allclose(path.curvature([0.1, 1.0]), 1 / 3)
    cw = CompositePath([CircularArc((0.0, 0.0), 2.0, 0.0, -np.pi)])
    np.testing.assert_allclose(cw.tangent(0.0), [0.0, -1.0], atol=1e-15)
    np.testing.assert_allclose(cw.curvature(1.0), -0.5)
    line = CompositePath([LineSegment((0.0, 0.0), (3.0, 4.0))])
    assert line.length == 5.0
    np.testing.assert_allclose(line.point(2.5), [1.5, 2.0])
    np.testing.assert_allclose(line.curvature([0.0, 5.0]), 0.0)


def _frame_general(coef, q):
    """polar_frame's general expression (ωq + a0, ρω·sin, ρω·cos): the reference of its ω = ±1 spirals."""
    _, _, _, beta, omega, a0 = coef
    a = omega * q + a0
    c, s = np.cos(a), np.sin(a)
    rho = beta * q
    x, y = rho * c, rho * s
    rw = rho * omega
    return x, y, beta * c - rw * s, beta * s + rw * c


@settings(max_examples=200, deadline=None)
@given(
    beta=st.floats(-10.0, 10.0, allow_subnormal=False),
    omega=st.sampled_from([-1.0, 1.0]),
    a0=st.floats(-10.0, 10.0),
    q=st.lists(st.floats(-1e4, 1e4), min_size=1, max_size=30),
)
def test_a_spiral_in_its_polar_angle_has_the_general_frames_floats(beta, omega, a0, q):
    coef = (0.0, 0.0, 0.0, beta, omega, a0)
    q = np.array([*q, 0.0, -0.0])  # signed zeros too
    for got, want in zip(polar_frame(coef, q), _frame_general(coef, q), strict=True):
        assert got.tobytes() == want.tobytes()
    one = polar_frame(coef, np.float64(q[0]))  # numpy scalars as well
    assert [float(v) for v in one] == [float(v[0]) for v in _frame_general(coef, q[:1])]


@settings(max_examples=200, deadline=None)
@given(
    rho0=st.sampled_from([0.0, 2.0]),
    beta=st.floats(-5.0, 5.0).filter(lambda b: abs(b) > 1e-6),
    omega=st.floats(-3.0, 3.0),
    L=st.floats(0.01, 10.0),
    q=st.lists(st.floats(-50.0, 50.0), min_size=1, max_size=30),
)
def test_the_step_back_is_the_where_expression(rho0, beta, omega, L, q):
    coef = (0.0, 0.0, rho0, beta, omega, 0.0)
    q = np.array(q)
    rw = (rho0 + beta * q) * omega if rho0 else (beta * omega) * q
    rw2, b2 = rw * rw, beta * beta
    v2, num = b2 + rw2, 2.0 * b2 + rw2
    f = (L * L / 24.0) * (omega * omega) * (num * num) / (v2 * v2 * v2)
    want = L * np.where(f <= STEP_BACK_F_MAX, 1.0 + f, 1.0) / np.sqrt(v2)
    assert polar_step_back(coef, q, L).tobytes() == want.tobytes()
    assert float(polar_step_back(coef, np.float64(q[0]), L)) == float(want[0])
