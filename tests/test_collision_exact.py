"""Tests of coilpath.collision.exact (and the rectangle functions it re-exports): SAT separation against shapely and
constructed cases, the broad phase against all pairs, the clearance."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon

from coilpath import collision as C
from coilpath.errors import CoilpathError, InputError
from coilpath.formation import Body, Formation


def rect(cx, cy, ang, a, h):
    """Corners (4, 2) of a rectangle with centre, heading, half-length a and half-width h."""
    u = np.array([math.cos(ang), math.sin(ang)])
    n = np.array([-u[1], u[0]])
    c = np.array([cx, cy])
    return np.array([c + a * u + h * n, c - a * u + h * n, c - a * u - h * n, c + a * u - h * n])


rect_st = st.tuples(
    st.floats(-3, 3), st.floats(-3, 3), st.floats(-math.pi, math.pi), st.floats(0.05, 2.0), st.floats(0.05, 1.0)
)


def random_chain(rng, n_bodies, T):
    """A random formation and handles from a random walk with sharp turns (self-crossing chains)."""
    bodies = [
        Body(float(ln), float(w), float(e))
        for ln, w, e in zip(
            rng.uniform(0.8, 3.0, n_bodies),
            rng.uniform(0.1, 0.6, n_bodies),
            rng.uniform(0.0, 0.3, n_bodies),
            strict=True,
        )
    ]
    f = Formation(bodies)
    xy = np.zeros((T, n_bodies + 1, 2))
    ang = rng.uniform(-math.pi, math.pi, (T, 1)) + np.cumsum(rng.normal(0, 1.2, (T, n_bodies)), axis=1)
    steps = f.links[None, :, None] * np.stack((np.cos(ang), np.sin(ang)), -1)
    xy[:, 1:] = np.cumsum(steps, axis=1)
    return f, xy


def test_body_corners_single_body():
    f = Formation([Body(3.0, 0.4, 0.5)])
    xy = np.array([[[2.0, 0.0], [0.0, 0.0]]])  # front at (2, 0), rear at origin
    c = C.body_corners(xy, f)
    assert c.shape == (1, 1, 4, 2)
    np.testing.assert_allclose(c[0, 0], [[2.5, 0.2], [-0.5, 0.2], [-0.5, -0.2], [2.5, -0.2]], atol=1e-15)


def test_separation_axis_aligned_values():
    A = rect(0, 0, 0, 1, 0.5)
    assert C.separation(A, rect(3, 0, 0, 1, 0.5)) == pytest.approx(1.0)
    assert C.separation(A, rect(1.5, 0, 0, 1, 0.5)) == pytest.approx(-0.5)
    assert C.separation(A, rect(2, 0, 0, 1, 0.5)) == 0.0  # shared edge, exactly
    assert C.separation(A, rect(2, 1, 0, 1, 0.5)) == 0.0  # shared corner, exactly


@settings(max_examples=300, deadline=None)
@given(rect_st, rect_st)
def test_separation_agrees_with_shapely(ra, rb):
    A, B = rect(*ra), rect(*rb)
    sep = float(C.separation(A, B))
    pa, pb = Polygon(A), Polygon(B)
    dist = pa.distance(pb)
    if abs(sep) > 1e-9:
        assert (sep < 0) == pa.intersects(pb)
    if sep > 0:
        # A lower bound on the distance, and never below δ/√2.
        assert sep <= dist + 1e-9
        assert sep >= dist / math.sqrt(2) - 1e-9
    assert float(C.separation(B, A)) == pytest.approx(sep, abs=1e-12)


@settings(max_examples=100, deadline=None)
@given(rect_st, st.floats(0.0, 2.0), st.floats(-0.9, 0.9), st.floats(0.05, 1.0))
def test_face_to_face_separation_equals_distance(ra, gap, shift, hb):
    """B parallel to A beside its long side: separation = gap = shapely distance."""
    cx, cy, ang, a, h = ra
    u = np.array([math.cos(ang), math.sin(ang)])
    n = np.array([-u[1], u[0]])
    c = np.array([cx, cy]) + (h + gap + hb) * n + shift * a * u
    B = rect(c[0], c[1], ang, a, hb)
    A = rect(*ra)
    sep = float(C.separation(A, B))
    assert sep == pytest.approx(gap, abs=1e-9)
    assert sep == pytest.approx(Polygon(A).distance(Polygon(B)), abs=1e-9)


@settings(max_examples=100, deadline=None)
@given(
    st.integers(-5, 5), st.integers(-5, 5), st.integers(1, 4), st.integers(1, 4), st.integers(1, 4), st.integers(1, 4)
)
def test_touching_constructed_exactly(x, y, a, h, a2, h2):
    """Axis-aligned rectangles sharing an edge or a corner: sep == 0 and shapely intersects."""
    A = rect(x, y, 0.0, a, h)
    for dx, dy in ((a + a2, 0), (0, h + h2), (a + a2, h + h2), (-(a + a2), -(h + h2))):
        B = rect(x + dx, y + dy, 0.0, a2, h2)
        assert float(C.separation(A, B)) == 0.0
        assert Polygon(A).intersects(Polygon(B))
        assert Polygon(A).distance(Polygon(B)) == 0.0


@settings(max_examples=100, deadline=None)
@given(rect_st, st.floats(0.1, 0.9), st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(-math.pi, math.pi))
def test_nested_rectangles_overlap(ra, scale, fx, fy, ang2):
    cx, cy, ang, a, h = ra
    u = np.array([math.cos(ang), math.sin(ang)])
    n = np.array([-u[1], u[0]])
    r_in = 0.5 * scale * min(a, h)
    c = np.array([cx, cy]) + fx * (a - r_in) * u + fy * (h - r_in) * n
    B = rect(c[0], c[1], ang2, r_in / math.sqrt(2), r_in / math.sqrt(2))  # inside a circle inside A
    A = rect(*ra)
    assert Polygon(A).contains(Polygon(B))
    assert float(C.separation(A, B)) < 0


def test_separation_is_vectorised_and_broadcasts():
    A = np.stack([rect(0, 0, 0, 1, 0.5)] * 3)
    B = np.stack([rect(3, 0, 0, 1, 0.5), rect(0, 0, 1.0, 1, 0.5), rect(0, 4, 0.3, 1, 0.5)])
    s = C.separation(A, B)
    assert s.shape == (3,)
    np.testing.assert_allclose(s, [C.separation(A[k], B[k]) for k in range(3)])
    assert C.separation(A[0], B).shape == (3,)


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("horizon", [0.05, 0.5, 3.0])
def test_broad_phase_matches_all_pairs(seed, horizon):
    rng = np.random.default_rng(seed)
    f, xy = random_chain(rng, int(rng.integers(3, 25)), 40)
    fast = C.clearance(xy, f, horizon=horizon)
    ref = C.clearance_all_pairs(xy, f, horizon=horizon)
    np.testing.assert_array_equal(fast.value, ref.value)
    np.testing.assert_array_equal(fast.pair, ref.pair)
    # And against a brute-force loop with the generic corner-based separation.
    corners = C.body_corners(xy, f)
    n = f.n_bodies
    for t in range(0, 40, 7):
        best = min(
            (float(C.separation(corners[t, i], corners[t, j])), (i, j)) for i in range(n) for j in range(i + 2, n)
        )
        assert ref.value[t] == pytest.approx(min(best[0], horizon), abs=1e-12)
        if best[0] < horizon:
            assert tuple(ref.pair[t]) == best[1]


def test_clearance_without_pairs_is_inf_with_infinite_horizon():
    f = Formation([Body(2.0, 0.3, 0.2)] * 2)
    xy = np.array([[[0.0, 0.0], [1.6, 0.0], [3.2, 0.0]]])
    cl = C.clearance(xy, f, horizon=math.inf)
    assert cl.value[0] == math.inf and tuple(cl.pair[0]) == (-1, -1)
    assert C.clearance(xy, f).value[0] == C.DEFAULT_HORIZON


def test_clearance_rejects_bad_shapes_and_horizon():
    f = Formation([Body(2.0, 0.3, 0.2)] * 3)
    with pytest.raises(InputError, match="handles"):
        C.clearance(np.zeros((1, 3, 2)), f)
    with pytest.raises(InputError, match="horizon"):
        C.clearance(np.zeros((1, 4, 2)), f, horizon=0.0)
    with pytest.raises(CoilpathError):
        C.clearance(np.zeros((1, 4, 2)), f)  # coincident handles
