"""The rectangle-to-polygon clearance kernel (coilpath.collision.space) against shapely, the oracle.

Random non-convex (star-shaped) polygons and random rectangles around them, so that
rectangles inside, crossing and outside all occur; the kernel must equal shapely's
distances to 1e-9 m in every case, for either polygon orientation.
"""

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon

from coilpath.collision.space import (
    MAX_POLYGON_VERTICES,
    Space,
    body_space_clearance,
    check_polygon,
    make_space,
    polygon_clearance_cost,
    rect_circle_clearance,
    rect_polygon_clearance,
)
from coilpath.errors import InputError
from coilpath.geometry import corners_from_frames

TOL = 1e-9


@st.composite
def star_polygon(draw):
    """A simple, usually non-convex polygon: vertices at sorted angles about a centre, random radii."""
    n = draw(st.integers(3, 14))
    gaps = np.array(draw(st.lists(st.floats(0.2, 1.0), min_size=n, max_size=n)))
    angles = np.cumsum(gaps) / gaps.sum() * 2 * math.pi
    radii = np.array(draw(st.lists(st.floats(0.5, 6.0), min_size=n, max_size=n)))
    cx, cy = draw(st.floats(-3, 3)), draw(st.floats(-3, 3))
    return np.stack((cx + radii * np.cos(angles), cy + radii * np.sin(angles)), axis=1)


@st.composite
def rectangles(draw, k=6):
    """``k`` rectangles (k, 4, 2) with centres in [-8, 8]², any heading, sides 0.05–4 m."""
    c = np.array(draw(st.lists(st.tuples(st.floats(-8, 8), st.floats(-8, 8)), min_size=k, max_size=k)))
    th = np.array(draw(st.lists(st.floats(-math.pi, math.pi), min_size=k, max_size=k)))
    a = np.array(draw(st.lists(st.floats(0.05, 2.0), min_size=k, max_size=k)))
    h = np.array(draw(st.lists(st.floats(0.025, 1.0), min_size=k, max_size=k)))
    return corners_from_frames(c, np.stack((np.cos(th), np.sin(th)), axis=1), a, h)


def _shapely_boundary(rect: Polygon, poly: Polygon) -> float:
    if poly.contains(rect):
        return rect.distance(poly.exterior)
    if rect.intersects(poly):
        return 0.0
    return -rect.distance(poly)


@settings(max_examples=80, deadline=None)
@given(star_polygon(), rectangles())
def test_equals_shapely_on_random_non_convex_cases(points, rects):
    poly = Polygon(points)
    if not poly.is_valid:  # a star polygon with a vertex on a neighbour's edge: not simple
        return
    q = check_polygon("p", points)
    obstacle = rect_polygon_clearance(rects, q)
    boundary = rect_polygon_clearance(rects, q, boundary=True)
    for k, r in enumerate(rects):
        rp = Polygon(r)
        assert obstacle[k] == pytest.approx(rp.distance(poly), abs=TOL)
        assert boundary[k] == pytest.approx(_shapely_boundary(rp, poly), abs=TOL)
    # The polygon's sense and start vertex do not matter.
    flipped = rect_polygon_clearance(rects, np.roll(points[::-1], 3, axis=0), boundary=True)
    np.testing.assert_allclose(flipped, boundary, atol=TOL, rtol=0)


@settings(max_examples=50, deadline=None)
@given(rectangles(), st.floats(0.5, 9.0))
def test_circle_equals_shapely_distances(rects, radius):
    values = rect_circle_clearance(rects, radius)
    o = Point(0.0, 0.0)
    for k, r in enumerate(rects):
        rp = Polygon(r)
        far, near = o.hausdorff_distance(rp), o.distance(rp)  # a convex polygon's farthest point is a vertex
        want = radius - far if far <= radius else radius - near if near > radius else 0.0
        assert values[k] == pytest.approx(want, abs=TOL)


def test_the_three_cases_of_the_boundary_and_continuity_through_them():
    site = check_polygon("b", [[0, 0], [10, 0], [10, 4], [6, 4], [6, 10], [0, 10]])  # an L: non-convex
    # A 1 × 1 square sliding right along y = 6.5 through the L's inner edge x = 6.
    xs = np.linspace(3.0, 9.0, 601)
    rect = np.stack([corners_from_frames([x, 6.5], [1.0, 0.0], 0.5, 0.5) for x in xs])
    b = rect_polygon_clearance(rect, site, boundary=True)
    # Inside: the nearest of the edges x = 6, x = 0 and y = 10; outside: x = 6 or the L's foot y = 4 (2 m below).
    inside = np.minimum(np.minimum(5.5 - xs, xs - 0.5), 3.0)
    want = np.where(xs + 0.5 <= 6, inside, np.where(xs - 0.5 >= 6, -np.minimum(xs - 6.5, 2.0), 0.0))
    np.testing.assert_allclose(b, want, atol=TOL)
    assert np.all(np.abs(np.diff(b)) <= 0.01 + TOL)  # continuous: never jumps more than the step


def test_crossing_without_contained_vertices_is_contact():
    # A long thin rectangle across a long thin obstacle: no vertex of either inside the other.
    bar = corners_from_frames([0.0, 0.0], [1.0, 0.0], 5.0, 0.1)
    strip = np.array([[-0.1, -5.0], [0.1, -5.0], [0.1, 5.0], [-0.1, 5.0]])
    assert rect_polygon_clearance(bar, strip) == 0.0
    assert rect_polygon_clearance(bar, strip, boundary=True) == 0.0
    # A rectangle covering the whole site is not inside it.
    assert rect_polygon_clearance(corners_from_frames([0.0, 0.0], [1.0, 0.0], 9.0, 9.0), strip, boundary=True) == 0.0


def test_body_space_clearance_shapes_and_chunking_do_not_matter():
    rng = np.random.default_rng(3)
    c = rng.uniform(-5, 5, (7, 9, 2))
    th = rng.uniform(-3, 3, (7, 9))
    rects = corners_from_frames(c, np.stack((np.cos(th), np.sin(th)), -1), 0.8, 0.3)
    sp = make_space(
        boundary=[[-6, -6], [6, -6], [6, 6], [0, 2], [-6, 6]],
        obstacles=[[[1, 1], [2, 1], [2, 2]], [[-3, -3], [-2, -3], [-2, -1], [-3, -1]]],
    )
    b, o = body_space_clearance(rects, sp)
    assert b.shape == (7, 9) and o.shape == (7, 9, 2)
    np.testing.assert_array_equal(
        b.ravel(), rect_polygon_clearance(rects.reshape(-1, 4, 2), sp.boundary, boundary=True)
    )
    np.testing.assert_array_equal(o[..., 1], rect_polygon_clearance(rects, sp.obstacles[1]))
    # No boundary: None, and no obstacles: an empty last axis.
    b0, o0 = body_space_clearance(rects, make_space())
    assert b0 is None and o0.shape == (7, 9, 0)


def test_check_polygon_orders_and_opens():
    cw_closed = [[0, 0], [0, 2], [3, 2], [3, 0], [0, 0]]
    q = check_polygon("b", cw_closed)
    assert q.shape == (4, 2)
    assert Polygon(q).exterior.is_ccw
    assert Polygon(q).equals(Polygon(cw_closed))


@pytest.mark.parametrize(
    ("points", "field", "words"),
    [
        ([[0, 0], [1, 1], [1, 0], [0, 1]], "p[0]", "edges [0]-[1] and [2]-[3] cross"),
        ([[0, 0], [4, 0], [4, 4], [2, 0.0], [0, 4]], "p[0]", "cross"),  # a vertex on another edge
        ([[0, 0], [1, 0], [1, 0], [0, 1]], "p[2]", "different from the one before"),
        ([[0, 0], [1, 0]], "p", "3 to"),
        ([[0, 0], [1, 0], [2, 0]], "p[0]", "fold back"),
        ([[0, 0], [1, 0], [float("nan"), 1]], "p", "finite"),
        ([[0, 0], [2e7, 0], [0, 1]], "p[1]", "within"),
    ],
)
def test_check_polygon_names_the_vertex(points, field, words):
    with pytest.raises(InputError) as e:
        check_polygon("p", points)
    assert e.value.field == field
    assert words in e.value.allowed or words in str(e.value)


def test_check_polygon_limits_vertices():
    a = np.linspace(0, 2 * math.pi, MAX_POLYGON_VERTICES + 2)[:-1]
    with pytest.raises(InputError, match="vertices"):
        check_polygon("p", np.stack((np.cos(a), np.sin(a)), 1))


def test_make_space_errors_name_the_field():
    with pytest.raises(InputError) as e:
        make_space(boundary=[[0, 0], [1, 0], [0, 1]], circle=3.0)
    assert e.value.field == "circle"
    with pytest.raises(InputError) as e:
        make_space(obstacles=[[[0, 0], [1, 0], [0, 1]], [[0, 0], [1, 1], [1, 0], [0, 1]]])
    assert e.value.field == "obstacles[1][0]"
    with pytest.raises(InputError) as e:
        make_space(circle=-1.0)
    assert e.value.field == "circle"
    with pytest.raises(InputError) as e:
        body_space_clearance(np.zeros((3, 2)), make_space())
    assert e.value.field == "corners"


def test_space_outline_and_cost():
    sp = make_space(circle=2.0)
    ring = sp.outline()
    np.testing.assert_allclose(np.hypot(ring[:, 0], ring[:, 1]), 2.0)
    assert isinstance(sp, Space) and sp.n_edges == 1
    assert make_space().outline() is None
    # The kernel's work is rectangles × edges: the estimate is proportional to both.
    tri = make_space(boundary=[[0, 0], [1, 0], [0, 1]])
    hexagon = make_space(boundary=[[2, 0], [1, 2], [-1, 2], [-2, 0], [-1, -2], [1, -2]])
    assert polygon_clearance_cost(2e6, tri).seconds == pytest.approx(2 * polygon_clearance_cost(1e6, tri).seconds)
    assert polygon_clearance_cost(1e6, hexagon).seconds == pytest.approx(2 * polygon_clearance_cost(1e6, tri).seconds)


def test_shapely_agrees_on_a_touching_rectangle():
    # Exactly on the edge from inside: 0, as shapely's distance to the ring.
    site = check_polygon("b", [[0, 0], [4, 0], [4, 4], [0, 4]])
    r = corners_from_frames([3.5, 2.0], [1.0, 0.0], 0.5, 0.5)
    assert rect_polygon_clearance(r, site, boundary=True) == 0.0
    assert shapely.distance(Polygon(r), Polygon(site).exterior) == 0.0
