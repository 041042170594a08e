"""The space-clearance study (coilpath.studies.space) against shapely on a route that leaves its site.

The route: a line along y = 0, a U-turn of radius 5 m about (0, 5), a line back along
y = 10. The site is an L (non-convex) whose right edge x = 3 m the lead's corner crosses
on the U-turn, and an obstacle beside the way back. The first exit and the first
contact times are checked against an independent computation: a fine scan and
bisection on shapely's ``contains`` / ``intersects`` of the bodies' rectangles.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon

from coilpath.budget import BudgetError, limit
from coilpath.collision import make_space
from coilpath.errors import InputError
from coilpath.formation import Formation
from coilpath.geometry import body_corners
from coilpath.kinematics import simulate
from coilpath.paths import CircularArc, CompositePath, LineSegment
from coilpath.studies.space import space_clearance, space_clearance_cost, space_clearance_estimate

F = Formation.uniform(8, 1.0, 0.4, 0.1)
PATH = CompositePath(
    [
        LineSegment((-30.0, 0.0), (0.0, 0.0)),
        CircularArc((0.0, 5.0), 5.0, -math.pi / 2, math.pi),
        LineSegment((0.0, 10.0), (-40.0, 10.0)),
    ],
    s_start=-30.0,
)
SITE = [[-40, -3], [3, -3], [3, 4], [8, 4], [8, 13], [-40, 13]]
OBSTACLE = [[-10, 10.1], [-9, 10.1], [-9, 11], [-10, 11]]
T = np.arange(-20.0, 40.0 + 1e-9, 0.5)


def _rects(t: float) -> list[Polygon]:
    return [Polygon(r) for r in body_corners(simulate(PATH, F, [t]).xy[0], F)]


def _first_time(bad, lo: float, hi: float, step: float = 0.2) -> float:
    """Independent: a scan at ``step`` for the first bad time, then bisection to 1e-9 s."""
    ts = np.arange(lo, hi, step)
    k = next(i for i, t in enumerate(ts) if bad(t))
    a, b = ts[k - 1], ts[k]
    while b - a > 1e-9:
        m = 0.5 * (a + b)
        a, b = (a, m) if bad(m) else (m, b)
    return 0.5 * (a + b)


@pytest.fixture(scope="module")
def result():
    return space_clearance(F, make_space(boundary=SITE, obstacles=[OBSTACLE]), PATH, T, motion="route")


def test_first_exit_time_to_1e6_s_against_shapely(result):
    site = Polygon(SITE)
    want = _first_time(lambda t: not all(site.contains(r) for r in _rects(t)), -20.0, 40.0)
    assert result.exit_time_s == pytest.approx(want, abs=1e-6)
    assert result.exit_body == 0  # the lead's outer front corner
    assert not result.feasible


def test_first_obstacle_contact_time_to_1e6_s_against_shapely(result):
    obs = Polygon(OBSTACLE)
    want = _first_time(lambda t: any(r.intersects(obs) for r in _rects(t)), -20.0, 40.0)
    assert result.contact_time_s == pytest.approx(want, abs=1e-6)
    assert (result.contact_body, result.contact_obstacle) == (0, 0)
    assert result.at_time_s == result.exit_time_s  # the figure shows the earlier event


def test_per_time_minima_equal_shapely(result):
    site, obs = Polygon(SITE), Polygon(OBSTACLE)
    for i in range(0, T.size, 7):
        rects = _rects(float(T[i]))
        signed = [
            r.distance(site.exterior) if site.contains(r) else 0.0 if r.intersects(site) else -r.distance(site)
            for r in rects
        ]
        dist = [r.distance(obs) for r in rects]
        assert result.boundary[i] == pytest.approx(min(signed), abs=1e-9)
        assert result.boundary_body[i] == int(np.argmin(signed))
        assert result.obstacles[i, 0] == pytest.approx(min(dist), abs=1e-9)


def test_summary_and_rows(result):
    s = result.summary()
    assert s["motion"] == "route" and s["feasible"] is False
    assert s["first_exit"] == {"time_s": result.exit_time_s, "body": 0, "at_start": False}
    assert s["first_contact"] == {"time_s": result.contact_time_s, "body": 0, "obstacle": 0, "at_start": False}
    assert s["boundary"]["min_clearance_m"] == float(result.boundary.min())
    rows = result.rows()
    assert len(rows) == T.size and set(rows[0]) == {
        "t_s",
        "boundary_m",
        "boundary_body",
        "obstacle0_m",
        "obstacle0_body",
    }
    np.testing.assert_array_equal(result.min_clearance, np.minimum(result.boundary, result.obstacles[:, 0]))


def test_a_wide_site_is_feasible_and_a_given_state_is_used():
    space = make_space(boundary=[[-60, -20], [30, -20], [30, 30], [-60, 30]])
    st = simulate(PATH, F, T)
    r = space_clearance(F, space, PATH, T, state=st)
    assert r.feasible and r.exit_time_s is None and r.contact_time_s is None
    assert r.obstacles.shape == (T.size, 0)
    k = int(np.argmin(r.boundary))
    assert r.at_time_s == T[k]
    np.testing.assert_array_equal(r.at_xy, st.xy[k])


def test_circle_boundary_exit_at_the_start():
    r = space_clearance(F, make_space(circle=2.0), PATH, T)
    assert r.exit_time_s == T[0] and r.exit_at_start  # outside from the start: no bracket to refine
    assert not r.contact_at_start and r.contact_time_s is None


def test_errors_name_the_parameter():
    space = make_space(circle=50.0)
    cases = [
        ({"t": [1.0, 0.0]}, "t"),
        ({"t": []}, "t"),
        ({"space": "x"}, "space"),
        ({"path": None}, "path"),
        ({"state": simulate(PATH, F, [0.0])}, "state"),
        ({"lead_speed": -1.0}, "lead_speed"),
    ]
    for change, name in cases:
        kw = {"formation": F, "space": space, "path": PATH, "t": T, **change}
        with pytest.raises(InputError) as e:
            space_clearance(**kw)
        assert e.value.field == name


def test_the_cost_is_checked_first():
    big = space_clearance_estimate(1e7, F, make_space(circle=50.0))
    assert big.field == "t" and big.seconds > 60
    t = np.arange(0.0, 1000.0)
    need = space_clearance_estimate(t.size, F, make_space(circle=50.0)).seconds
    with limit(max_seconds=need / 2), pytest.raises(BudgetError):
        space_clearance(F, make_space(circle=50.0), PATH, t)


@settings(max_examples=15, deadline=None)
@given(
    st.floats(0.3, 3.0),  # lead speed (m/s)
    st.floats(5.0, 25.0),  # distance from the lead's start to the wall (m)
    st.floats(-math.pi, math.pi),  # heading of the line and the site
    st.floats(0.2, 1.5),  # time step (s)
)
def test_exit_time_on_a_straight_line_is_the_closed_form(v, wall, heading, dt):
    """A formation driving straight at a wall leaves when the lead's front edge reaches it: t = (X − e)/v."""
    f = Formation.uniform(4, 1.2, 0.4, 0.15)
    u = np.array([math.cos(heading), math.sin(heading)])
    n = np.array([-u[1], u[0]])
    path = CompositePath([LineSegment(tuple(-30.0 * u), tuple(150.0 * u))], s_start=-30.0)
    corners = [(-20.0, -3.0), (wall, -3.0), (wall, 3.0), (-20.0, 3.0)]  # along u, across n
    site = make_space(boundary=[list(a * u + b * n) for a, b in corners])
    t = np.arange(0.0, 40.0, dt)
    r = space_clearance(f, site, path, t, lead_speed=v)
    want = (wall - 0.15) / v  # the front corners are the hole's distance ahead of the lead handle
    if want >= t[-1]:
        assert r.exit_time_s is None and r.feasible
    else:
        assert r.exit_time_s == pytest.approx(want, abs=1e-6) and r.exit_body == 0


def test_a_touch_between_two_samples_is_found_by_the_speed_bound():
    """One 1.2 m body at 1 m/s passes under a spike of the wall in 1.2 s, between samples 3 s apart."""
    f = Formation.uniform(1, 1.2, 0.4, 0.1)
    path = CompositePath([LineSegment((-20.0, 0.0), (40.0, 0.0))], s_start=-20.0)
    # The wall y = 0.6 with a spike down to (10, 0.15): its left flank meets the body's top edge
    # y = 0.2 at x = 9.9 + 0.1 · 0.4 / 0.45, which the front corner (0.1 m ahead of the handle) reaches at:
    want = 9.9 + 0.1 * 0.4 / 0.45 - 0.1
    site = make_space(boundary=[[-10, -2], [30, -2], [30, 0.6], [10.1, 0.6], [10, 0.15], [9.9, 0.6], [-10, 0.6]])
    t = np.arange(0.0, 20.0, 3.0)  # 9 and 12 s: the body is clear at both
    r = space_clearance(f, site, path, t)
    assert r.boundary[3] > 0 and r.boundary[4] > 0
    assert r.exit_time_s == pytest.approx(want, abs=1e-6)
    # An earlier touch could only be missed if it went less than ~1e-5 m deep (the zoom's last level).
    assert 0 < r.missed_depth_m < 2.0 * 3.0 / 8**6
    # A long clear motion at a coarse step is proven clear, not just sampled clear.
    wide = space_clearance(f, make_space(circle=100.0), path, np.arange(0.0, 20.0, 3.0))
    assert wide.feasible and wide.missed_depth_m == 0.0
    assert wide.speed_bound_mps == pytest.approx(1.25 * (1 + (0.2 + 0.4) / 1.0))


def test_the_cost_twin_takes_the_studys_arguments_and_counts_the_placement_only_without_states():
    path = CompositePath([LineSegment((-30.0, 0.0), (60.0, 0.0))], s_start=-30.0)
    t = np.linspace(0.0, 10.0, 11)
    site = make_space(circle=50.0)
    assert space_clearance_cost(F, site, path, t) == space_clearance_estimate(t.size, F, site)
    state = simulate(path, F, t)
    given = space_clearance_cost(F, site, path, t, state=state)
    assert given == space_clearance_estimate(t.size, F, site, simulated=False)
    assert given.seconds < space_clearance_cost(F, site, path, t).seconds
    with pytest.raises(InputError) as e:
        space_clearance_cost(F, site, path, [])
    assert e.value.field == "t"
