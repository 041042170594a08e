"""The clothoid segment: positions against a 25-digit quadrature (mpmath), scipy's Fresnel integrals and Bertolazzi's
Clothoids (pyclothoids),
exact tangents and curvature, the vectorised family table against the segments' own evaluation."""

import math

import mpmath
import numpy as np
import pyclothoids
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy.special import fresnel

from coilpath.errors import InputError
from coilpath.paths import CircularArc, Clothoid, LineSegment, clothoid_family


def fresnel_clothoid(x0, y0, theta0, kappa0, rate, u):
    """Points of a clothoid of rate != 0 by the Fresnel-integral closed form (well conditioned for small κ0/c)."""
    sg = 1.0 if rate > 0 else -1.0
    a = math.sqrt(abs(rate) / math.pi)
    t0 = a * kappa0 / rate  # completing the square: θ = θ0 − κ0²/(2c) + σ(π/2)t², t = a(u + κ0/c)
    phi = theta0 - kappa0 * kappa0 / (2.0 * rate)
    s1, c1 = fresnel(a * (np.asarray(u) + kappa0 / rate))
    s0, c0 = fresnel(t0)
    dc, ds = c1 - c0, sg * (s1 - s0)
    x = x0 + (math.cos(phi) * dc - math.sin(phi) * ds) / a
    y = y0 + (math.sin(phi) * dc + math.cos(phi) * ds) / a
    return np.stack((x, y), axis=-1)


@given(
    heading=st.floats(-math.pi, math.pi),
    kappa0=st.floats(-0.2, 0.2),
    rate=st.floats(0.002, 0.2) | st.floats(-0.2, -0.002),
    length=st.floats(0.5, 40.0),
)
@settings(max_examples=60, deadline=None)
@example(heading=0.0, kappa0=-0.125, rate=0.125, length=2.0)  # one piece, where 5 nodes were 1.6e-12 m off
def test_positions_equal_the_fresnel_closed_form(heading, kappa0, rate, length):
    cl = Clothoid((3.0, -2.0), heading, kappa0, rate, length)
    u = np.linspace(0.0, length, 41)
    ref = fresnel_clothoid(3.0, -2.0, heading, kappa0, rate, u)
    # The closed form subtracts Fresnel values at |t| up to a(|κ0/c| + L): its own rounding is ~1e-15 of that.
    scale = 1.0 + math.sqrt(math.pi / abs(rate)) * (
        1.0 + math.sqrt(abs(rate) / math.pi) * (abs(kappa0 / rate) + length)
    )
    assert np.abs(cl.point(u) - ref).max() <= 2e-14 * scale


@given(
    heading=st.floats(-math.pi, math.pi),
    kappa0=st.floats(-1.0, 1.0),
    rate=st.floats(-0.05, 0.05),  # the small rates, where the Fresnel forms lose digits (larger ones: below)
    length=st.floats(0.1, 40.0),
)
@settings(max_examples=12, deadline=None)
@example(heading=0.0, kappa0=-1.0, rate=2e-9, length=36.0)  # nearly a circle: pyclothoids is 1e-10 m off here
def test_positions_equal_a_25_digit_quadrature(heading, kappa0, rate, length):
    cl = Clothoid((1.0, 2.0), heading, kappa0, rate, length)

    def phase(v):
        return heading + kappa0 * v + rate * v * v / 2

    with mpmath.workdps(25):
        # Intervals of at most ~1 rad of heading, each by mpmath's Gauss-Legendre at 25 digits.
        knots = mpmath.linspace(0, length, 2 + int(abs(kappa0) * length + abs(rate) * length * length))
        x = 1 + mpmath.quad(lambda v: mpmath.cos(phase(v)), knots, method="gauss-legendre")
        y = 2 + mpmath.quad(lambda v: mpmath.sin(phase(v)), knots, method="gauss-legendre")
    p = cl.end
    assert abs(p[0] - float(x)) <= 2e-15 * (1 + length) and abs(p[1] - float(y)) <= 2e-15 * (1 + length)


@given(
    heading=st.floats(-math.pi, math.pi),
    kappa0=st.floats(-1.0, 1.0),
    rate=st.floats(0.01, 0.5) | st.floats(-0.5, -0.01),
    length=st.floats(0.1, 60.0),
)
@settings(max_examples=60, deadline=None)
def test_positions_equal_pyclothoids(heading, kappa0, rate, length):
    # Its Fresnel form loses digits as the rate goes to 0 (see the 25-digit test): rates of 0.01 1/m² and more.
    ref = pyclothoids.Clothoid.StandardParams(1.0, 2.0, heading, kappa0, rate, length)
    cl = Clothoid((1.0, 2.0), heading, kappa0, rate, length)
    u = np.linspace(0.0, length, 17)
    want = np.array([[ref.X(float(v)), ref.Y(float(v))] for v in u])
    assert np.abs(cl.point(u) - want).max() <= 1e-12 * (1.0 + length)
    assert abs(cl.end_heading - ref.ThetaEnd) <= 1e-12 * (1.0 + abs(ref.ThetaEnd))


def test_zero_rate_is_the_arc_and_the_line():
    arc = CircularArc((0.0, 5.0), 5.0, -np.pi / 2, 2.5)
    cl = Clothoid((0.0, 0.0), 0.0, 0.2, 0.0, arc.length)
    u = np.linspace(0.0, arc.length, 50)
    assert np.abs(cl.point(u) - arc.point(u)).max() <= 1e-13
    line = LineSegment((1.0, 1.0), (4.0, 5.0))
    cl = Clothoid((1.0, 1.0), math.atan2(4.0, 3.0), 0.0, 0.0, 5.0)
    assert np.abs(cl.point([0.0, 2.0, 5.0]) - line.point([0.0, 2.0, 5.0])).max() <= 1e-14


def test_tangent_and_curvature_are_the_derivatives_of_the_position():
    cl = Clothoid((0.0, 0.0), 0.4, -0.3, 0.05, 20.0)
    u = np.linspace(0.1, 19.9, 25)
    h = 1e-5
    fd = (cl.point(u + h) - cl.point(u - h)) / (2 * h)
    assert np.abs(fd - cl.tangent(u)).max() <= 1e-9
    t = cl.tangent(u)
    dt = (cl.tangent(u + h) - cl.tangent(u - h)) / (2 * h)
    kappa = t[:, 0] * dt[:, 1] - t[:, 1] * dt[:, 0]
    assert np.abs(kappa - cl.curvature(u)).max() <= 1e-8
    assert cl.curvature([20.0])[0] == pytest.approx(-0.3 + 0.05 * 20.0, abs=1e-15)
    end = cl.end_tangent()
    assert math.atan2(end[1], end[0]) == pytest.approx(0.4 - 0.3 * 20 + 0.025 * 400 - 2 * math.pi, abs=1e-12)


def test_the_family_table_evaluates_mixed_segments_as_each_segment_does():
    segs = [
        LineSegment((0.0, 0.0), (3.0, 0.0)),
        Clothoid((3.0, 0.0), 0.0, 0.0, 0.1, 4.0),
        CircularArc((2.0, 5.0), 3.0, 0.0, 1.5),
    ]
    table = clothoid_family(segs)
    rng = np.random.default_rng(0)
    seg = rng.integers(0, 3, 200)
    q = rng.uniform(0, 1, 200) * np.array([g.length for g in segs])[seg]
    x, y, dx, dy = table.frame(seg, q)
    for j, g in enumerate(segs):
        m = seg == j
        assert np.abs(np.stack((x[m], y[m]), -1) - g.point(q[m])).max() <= 1e-13
        assert np.abs(np.stack((dx[m], dy[m]), -1) - g.tangent(q[m])).max() <= 1e-14
        assert np.abs(table.curvature(seg[m], q[m]) - g.curvature(q[m])).max() <= 1e-15


def test_bad_clothoids_name_their_field():
    with pytest.raises(InputError, match="length"):
        Clothoid((0.0, 0.0), 0.0, 0.0, 0.1, 0.0)
    with pytest.raises(InputError, match="curvature_rate"):
        Clothoid((0.0, 0.0), 0.0, 0.0, float("nan"), 1.0)
    with pytest.raises(InputError, match="start_point"):
        Clothoid((0.0,), 0.0, 0.0, 0.1, 1.0)
    with pytest.raises(InputError, match=r"segments\[0\]"):
        clothoid_family([Clothoid((0.0, 0.0), 0.0, 0.0, 1e4, 1e3)])  # turns by 5e9 rad
