"""Tests of coilpath.paths.spiral: the closed-form arc length and its inverse, arc-length
parametrisation of every spiral piece, the inward spiral, bad input."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from coilpath.errors import InputError
from coilpath.paths import (
    ArchimedeanSpiral,
    CircularArc,
    CompositePath,
    inward_spiral,
    spiral_arc_length,
    spiral_arc_length_inverse,
)


def test_spiral_arc_length_matches_quadrature():
    b = 0.55 / (2 * np.pi)
    for phi in (0.0, 0.3, 5.0, 100.5):
        ref, _ = quad(lambda p: b * np.sqrt(1 + p * p), 0.0, phi, epsabs=1e-13, epsrel=1e-13)
        assert spiral_arc_length(phi, b) == pytest.approx(ref, rel=1e-12, abs=1e-14)


@given(st.floats(0.0, 5000.0), st.floats(0.3, 2.0))
def test_spiral_arc_length_inverse_roundtrip(s, pitch):
    b = pitch / (2 * np.pi)
    phi = spiral_arc_length_inverse(s, b)
    assert spiral_arc_length(phi, b) == pytest.approx(s, abs=1e-10 * (1 + s))


def test_default_spiral_start_point():
    path = inward_spiral(0.55, 32 * np.pi, 10.0)
    np.testing.assert_allclose(path.point(0.0), [8.8, 0.0], atol=1e-12)
    # Clockwise inward: the tangent at (8.8, 0) points to -y, curvature is negative.
    t = path.tangent(0.0)
    assert t[1] < -0.99
    assert path.curvature(0.0) < 0


@settings(max_examples=40)
@given(
    pitch=st.floats(0.3, 2.0),
    t0=st.floats(2.0, 60.0),
    t1=st.floats(2.0, 60.0),
    clockwise=st.booleans(),
    rotation=st.floats(-3.0, 3.0),
    r0=st.floats(0.0, 1.0),
)
def test_spiral_is_arc_length_parametrised(pitch, t0, t1, clockwise, rotation, r0):
    if abs(t1 - t0) < 0.1:
        t1 = t0 + 1.0
    seg = ArchimedeanSpiral(pitch, t0, t1, r0=r0, clockwise=clockwise, rotation=rotation)
    path = CompositePath([seg])
    s = np.linspace(0.0, path.length, 50)
    h = 1e-6
    s_in = np.clip(s, h, path.length - h)
    # |dΓ/ds| = 1, the tangent is the derivative, and the radius follows r0 + bθ.
    d = (path.point(s_in + h) - path.point(s_in - h)) / (2 * h)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-7)
    np.testing.assert_allclose(d, path.tangent(s_in), atol=1e-7)
    r = np.linalg.norm(seg.point_q(np.array([seg.q_start, seg.q_end])), axis=1)
    b = pitch / (2 * np.pi)
    np.testing.assert_allclose(r, [r0 + b * t0, r0 + b * t1], atol=1e-10)
    # Rotation sense of travel: the polar angle turns the chosen way.
    p = path.point(s_in)
    cross = p[:, 0] * d[:, 1] - p[:, 1] * d[:, 0]
    assert np.all(np.sign(cross) == (-1 if clockwise else 1))
    # Curvature: sign of turning, matches the finite-difference turning rate.
    tt = path.tangent(s_in)
    tp, tm = path.tangent(s_in + h), path.tangent(s_in - h)
    turn = (tm[:, 0] * tp[:, 1] - tm[:, 1] * tp[:, 0]) / (2 * h)
    np.testing.assert_allclose(path.curvature(s_in), turn, rtol=1e-4, atol=1e-6)
    assert tt.shape == (50, 2)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"pitch": 0.0, "theta_start": 10.0, "theta_end": 0.0}, "pitch"),
        ({"pitch": -1.0, "theta_start": 10.0, "theta_end": 0.0}, "pitch"),
        ({"pitch": float("nan"), "theta_start": 10.0, "theta_end": 0.0}, "pitch"),
        ({"pitch": 1.0, "theta_start": float("inf"), "theta_end": 0.0}, "theta_start"),
        ({"pitch": 1.0, "theta_start": 10.0, "theta_end": -1.0}, "theta_end"),
        ({"pitch": 1.0, "theta_start": 1.0, "theta_end": 1.0}, "theta_end"),
    ],
)
def test_spiral_bad_input_names_the_field(kwargs, field):
    with pytest.raises(InputError) as e:
        ArchimedeanSpiral(**kwargs)
    assert e.value.field == field
    assert "allowed" in str(e.value)


def test_inward_spiral_bad_input():
    with pytest.raises(InputError, match="theta_lead"):
        inward_spiral(0.55, 0.0, 10.0)
    with pytest.raises(InputError, match="trail"):
        inward_spiral(0.55, 10.0, -1.0)
    with pytest.raises(InputError, match="radius"):
        CircularArc((0.0, 0.0), 0.0, 0.0, 1.0)
