"""Tests for coilpath.geometry: one SAT routine (vectorised and scalar) against each other and shapely."""

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from coilpath.errors import CoilpathError, InputError
from coilpath.formation import Body, Formation
from coilpath.geometry import (
    body_corners,
    body_frames,
    corners_from_frames,
    rectangle_frames,
    rectangle_params,
    sat_separation,
    sat_separation_scalar,
    separation,
)

coord = st.floats(-5.0, 5.0)
angle = st.floats(-math.pi, math.pi)
size = st.floats(0.05, 2.0)


def frame(cx, cy, phi, a, h):
    return np.array([cx, cy]), np.array([math.cos(phi), math.sin(phi)]), a, h


@settings(max_examples=300, deadline=None)
@given(ca=st.tuples(coord, coord, angle, size, size), cb=st.tuples(coord, coord, angle, size, size))
def test_sat_equals_scalar_and_bounds_the_shapely_distance(ca, cb):
    A, B = frame(*ca), frame(*cb)
    sep = float(sat_separation(*A, *B))
    scalar = sat_separation_scalar(*A[0], *A[1], A[2], A[3], *B[0], *B[1], B[2], B[3])
    assert scalar == pytest.approx(sep, rel=1e-12, abs=1e-12)
    pa = shapely.Polygon(corners_from_frames(*A))
    pb = shapely.Polygon(corners_from_frames(*B))
    dist = pa.distance(pb)
    if sep > 1e-9:
        # Disjoint: a lower bound on the distance, exact along the separating axis, >= δ/√2.
        assert dist > 0
        assert sep <= dist + 1e-9
        assert sep >= dist / math.sqrt(2) - 1e-9
    elif sep < -1e-9:
        # Overlapping: a common area; shapely's distance is zero to rounding (nested
        # rectangles give ~1e-17).
        assert pa.intersection(pb).area > 0 and dist < 1e-12


def test_corner_order_is_counter_clockwise_from_front_left():
    f = Formation([Body(2.0, 0.5, 0.25)])
    corners = body_corners(np.array([[1.5, 0.0], [0.0, 0.0]]), f)[0]
    assert shapely.Polygon(corners).exterior.is_ccw
    assert corners[0].tolist() == [1.75, 0.25]  # front-left
    c, u, a, h = rectangle_params(corners)
    np.testing.assert_allclose(corners_from_frames(c, -u, a, h), corners, atol=1e-15)


def test_frames_of_a_formation():
    f = Formation([Body(2.0, 0.5, 0.25), Body(3.0, 0.4, 0.5)])
    xy = np.array([[1.5, 0.0], [0.0, 0.0], [0.0, -2.0]])
    c, u, a, h = body_frames(xy, f)
    np.testing.assert_allclose(c, [[0.75, 0.0], [0.0, -1.0]])
    np.testing.assert_allclose(u, [[1.0, 0.0], [0.0, 1.0]])
    np.testing.assert_allclose(a, [1.0, 1.5])
    np.testing.assert_allclose(h, [0.25, 0.2])
    c2, u2, a2 = rectangle_frames(xy[:-1], xy[1:], f.holes)
    np.testing.assert_allclose(c2, c)
    np.testing.assert_allclose(u2, u)
    np.testing.assert_allclose(a2, a)


def test_bad_arguments_are_coilpath_errors():
    f = Formation([Body(2.0, 0.5, 0.25)])
    with pytest.raises(InputError, match="xy"):
        body_frames(np.zeros((3, 2)), f)
    with pytest.raises(InputError, match="xy"):
        body_frames([[np.nan, 0.0], [0.0, 0.0]], f)
    with pytest.raises(CoilpathError, match="coincident"):
        body_frames([[0.0, 0.0], [0.0, 0.0]], f)
    with pytest.raises(InputError, match="corners"):
        separation(np.zeros((3, 2)), np.zeros((4, 2)))
    with pytest.raises(InputError, match="B"):
        sq = [[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]]
        separation(np.array([sq, sq]), np.array([sq, sq, sq]))
