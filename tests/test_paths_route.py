"""Routes: explicit segments, biarc and clothoid-fillet smoothing of waypoints, and the chain placed on them.

Property tests on random routes: links keep their lengths, every handle lies on the path, the exact
speeds equal finite differences of the positions, and the vectorised RoutePath places the chain as
the generic CompositePath of the same segments does."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coilpath.errors import InputError
from coilpath.formation import Body, Formation
from coilpath.kinematics import place_chain, simulate
from coilpath.paths import (
    Clothoid,
    CompositePath,
    RoutePath,
    biarc,
    check_g2,
    clothoid_corners,
    route_path,
    waypoint_headings,
)

LINE_ARC_CLOTHOID = {
    "start": {"x": 1.0, "y": 2.0, "heading": 30.0},
    "continuity": "G1",
    "segments": [
        {"kind": "line", "length": 20.0},
        {"kind": "arc", "radius": 10.0, "angle": 60.0},
        {"kind": "clothoid", "length": 15.0, "curvature_rate": -2.0 / (10.0 * 15.0)},  # 1/10 → −1/10
        {"kind": "arc", "radius": 10.0, "angle": -45.0},
        {"kind": "line", "length": 20.0},
    ],
}


def _heading(t):
    return math.atan2(t[1], t[0])


def test_explicit_segments_chain_with_their_lengths_and_turns():
    path = route_path(LINE_ARC_CLOTHOID)
    assert isinstance(path, RoutePath)
    assert path.length == pytest.approx(20 + 10 * math.pi / 3 + 15 + 10 * math.pi / 4 + 20, abs=1e-12)
    assert path.point([0.0])[0].tolist() == [1.0, 2.0]
    # Heading at the end: 30° + 60° + (turn of the clothoid: its mean curvature 0 → 0) − 45°.
    assert math.degrees(_heading(path.tangent([path.s_max])[0])) == pytest.approx(45.0, abs=1e-10)
    # The clothoid starts at the arc's curvature and ends at the next arc's: G2 at those joints.
    check_g2(path.segments[1:4])
    with pytest.raises(InputError, match=r"route\.segments\[1\]"):
        route_path({**LINE_ARC_CLOTHOID, "continuity": "G2"})  # line (κ 0) → arc (κ 1/10) is only G1


def test_segment_errors_name_the_route_field():
    bad = {**LINE_ARC_CLOTHOID, "segments": [*LINE_ARC_CLOTHOID["segments"][:3], {"kind": "arc", "radius": 0.0}]}
    with pytest.raises(InputError, match=r"^route\.segments\[3\]\.radius"):
        route_path(bad)
    with pytest.raises(InputError, match=r"^route\.segments\[1\] = 'radius 10 m'.*min_turn_radius = 12"):
        route_path({**LINE_ARC_CLOTHOID, "min_turn_radius": 12.0})
    with pytest.raises(InputError, match=r"route\.segments\[0\]\.kind"):
        route_path({"segments": [{"kind": "helix"}]})
    with pytest.raises(InputError, match=r"route\.segments\[0\]\.turns"):
        route_path({"segments": [{"kind": "spiral", "pitch": 1.0, "turns": 3.0, "start_radius": 2.0}]})
    # An arc's angle is refused in the degrees given: none, one too small to have a length, one past 1e6 rad.
    for angle in (0.0, 5e-324, -1e-301, 6e7):
        arc = {"segments": [{"kind": "line", "length": 1.0}, {"kind": "arc", "radius": 3.0, "angle": angle}]}
        with pytest.raises(InputError, match=r"^route\.segments\[1\]\.angle = .*<= 5\.72958e\+07 deg") as err:
            route_path(arc)
        assert err.value.value == angle and "1e-300 <= |angle|" in str(err.value)
    assert route_path({"segments": [{"kind": "arc", "radius": 3.0, "angle": 1e-300}]}).length > 0.0


def test_a_spiral_segment_continues_the_pose():
    r = {
        "start": {"x": 5.0, "y": 5.0, "heading": 90.0},
        "segments": [
            {"kind": "line", "length": 3.0},
            {"kind": "spiral", "pitch": 1.0, "turns": -2.0, "start_radius": 4.0},
            {"kind": "line", "length": 3.0},
        ],
    }
    path = route_path(r)
    assert type(path) is CompositePath and path.table.polar  # lines and a spiral: the compiled kernel's family
    sp = path.segments[1]
    assert np.abs(sp.start - [5.0, 8.0]).max() <= 1e-12
    assert _heading(sp.start_tangent()) == pytest.approx(math.pi / 2, abs=1e-12)
    # Two turns in at 1 m pitch: from 4 m to 2 m from the centre.
    c = np.array(sp.offset)
    assert np.hypot(*(sp.start - c)) == pytest.approx(4.0, abs=1e-12)
    assert np.hypot(*(sp.end - c)) == pytest.approx(2.0, abs=1e-12)


def test_biarcs_pass_every_waypoint_with_the_bisector_heading():
    w = [[0.0, 0.0], [30.0, 0.0], [40.0, 25.0], [10.0, 40.0], [-5.0, 20.0]]
    path = route_path({"waypoints": w, "method": "biarc"})
    heads = waypoint_headings(w)
    # The waypoints are on the path where a biarc pair ends, with the rule's heading there.
    ends = np.cumsum([g.length for g in path.segments])
    hit = [0.0] + [s for s in ends if np.min(np.linalg.norm(np.asarray(w) - path.point([s])[0], axis=1)) < 1e-9]
    assert len(hit) == len(w)
    for s, p, h in zip(hit, w, heads, strict=True):
        assert np.abs(path.point([s])[0] - p).max() <= 1e-9
        assert abs(math.remainder(_heading(path.tangent([s])[0]) - h, 2 * math.pi)) <= 1e-9
    with pytest.raises(InputError, match=r"^route\.waypoints\[1\] = 'radius 17.0188 m'.*min_turn_radius = 30"):
        route_path({"waypoints": w, "method": "biarc", "min_turn_radius": 30.0})
    with pytest.raises(InputError, match=r"^route\.waypoints\[1\] = \[10\.0, 0\.0\].*straight back"):
        route_path({"waypoints": [[0, 0], [10, 0], [0, 0]]})
    with pytest.raises(InputError, match=r"route\.waypoints\[1\]"):
        route_path({"waypoints": [[0, 0], [0, 0], [5, 0]]})


def test_a_biarc_between_aligned_poses_is_a_line_and_an_s_bend_has_opposite_turns():
    (line,) = biarc((0.0, 0.0), 0.0, (5.0, 0.0), 0.0)
    assert line.length == 5.0
    a, b = biarc((0.0, 0.0), 0.0, (10.0, 3.0), 0.0)
    assert a.radius == pytest.approx(b.radius, rel=1e-12) and a.sweep == pytest.approx(-b.sweep, rel=1e-12)
    assert np.abs(b.end - [10.0, 3.0]).max() <= 1e-12
    # Nearly aligned: radii of ~1e8 m, whose circles' centres would carry R·ε of rounding; still G1 to 1e-9.
    segs = biarc((0.0, 0.0), 0.0, (100.0, 1e-6), 0.0)
    path = CompositePath(segs)
    assert np.abs(path.point([path.s_max])[0] - [100.0, 1e-6]).max() <= 1e-12
    assert abs(_heading(path.tangent([path.s_max])[0])) <= 1e-12


def test_clothoid_fillets_are_g2_and_never_tighter_than_the_minimum_radius():
    w = [[0.0, 0.0], [50.0, 0.0], [50.0, 50.0], [10.0, 60.0], [0.0, 30.0]]
    segs = clothoid_corners(w, 6.0, 4.0)
    check_g2(segs)
    path = CompositePath(segs)
    s = np.linspace(0.0, path.s_max, 4001)
    assert np.abs(path.curvature(s)).max() <= 1 / 6.0 + 1e-12
    assert np.abs(path.point([path.s_max])[0] - w[-1]).max() <= 1e-9
    # Each corner is cut: the path passes inside it, nearest at the bisector.
    for c in w[1:-1]:
        assert 0.05 < np.linalg.norm(path.sample(4001) - c, axis=1).min() < 10.0
    # A small deflection needs no arc: clothoids only, peak curvature below 1/R.
    small = clothoid_corners([[0, 0], [30, 0], [60, 3]], 6.0, 4.0)
    assert [type(g).__name__ for g in small] == ["LineSegment", "Clothoid", "Clothoid", "LineSegment"]
    assert abs(small[1].end_curvature) < 1 / 6.0
    with pytest.raises(InputError, match=r"^route\.waypoints\[2\].*leg"):
        route_path({"waypoints": [[0, 0], [20, 0], [20, 8], [40, 8]], "method": "clothoid", "min_turn_radius": 6.0})
    with pytest.raises(InputError, match=r"^route\.min_turn_radius"):
        route_path({"waypoints": w, "method": "clothoid"})
    with pytest.raises(InputError, match=r"^route\.start\.heading"):
        route_path({"waypoints": w, "method": "clothoid", "min_turn_radius": 6.0, "start": {"heading": 10.0}})


def test_the_lead_in_puts_a_straight_line_behind_the_start():
    path = route_path(LINE_ARC_CLOTHOID, lead_in=12.5)
    assert path.s_min == -12.5 and path.length == pytest.approx(route_path(LINE_ARC_CLOTHOID).length + 12.5)
    t = math.radians(30.0)
    assert np.abs(path.point([-12.5])[0] - [1.0 - 12.5 * math.cos(t), 2.0 - 12.5 * math.sin(t)]).max() <= 1e-12
    with pytest.raises(InputError, match="lead_in"):
        route_path(LINE_ARC_CLOTHOID, lead_in=-1.0)


def _random_route(data):
    """A route of random lines, arcs and clothoids (or smoothed waypoints), short enough for quick tests."""
    kind = data.draw(st.sampled_from(["segments", "biarc", "clothoid"]))
    if kind == "segments":
        parts, kappa = [], 0.0
        for _ in range(data.draw(st.integers(2, 6))):
            k = data.draw(st.sampled_from(["line", "arc", "clothoid"]))
            if k == "line":
                parts.append({"kind": "line", "length": data.draw(st.floats(1.0, 15.0))})
                kappa = 0.0
            elif k == "arc":
                r = data.draw(st.floats(3.0, 30.0))
                angle = data.draw(st.floats(-120.0, 120.0).filter(lambda a: abs(a) >= 1e-3))  # an arc of some length
                parts.append({"kind": "arc", "radius": r, "angle": angle})
                kappa = math.copysign(1 / r, parts[-1]["angle"])
            else:
                L = data.draw(st.floats(2.0, 15.0))
                k1 = data.draw(st.floats(-0.3, 0.3))
                parts.append({"kind": "clothoid", "length": L, "curvature_rate": (k1 - kappa) / L})
                kappa = k1
        return {"segments": parts}
    n = data.draw(st.integers(3, 6))
    turns = np.array([data.draw(st.floats(-1.3, 1.3)) for _ in range(n - 1)])
    legs = np.array([data.draw(st.floats(25.0, 40.0)) for _ in range(n - 1)])
    ang = np.cumsum(turns)
    w = np.vstack([[0.0, 0.0], np.cumsum(legs[:, None] * np.stack([np.cos(ang), np.sin(ang)], 1), 0)])
    if kind == "biarc":
        return {"waypoints": w.tolist(), "method": "biarc"}
    return {"waypoints": w.tolist(), "method": "clothoid", "min_turn_radius": 5.0, "transition_length": 3.0}


@settings(max_examples=25, deadline=None)
@given(data=st.data())
def test_chain_invariants_on_random_routes(data):
    route = _random_route(data)
    links = data.draw(st.lists(st.floats(0.5, 3.0), min_size=1, max_size=5))
    f = Formation([Body(L + 0.4, 0.3, 0.2) for L in links])
    # One link of room beyond the formation: on the straight lead-in the chord is the arc.
    path = route_path(route, lead_in=f.total_link_length + f.links.max())
    if route.get("method") == "clothoid":  # G2 everywhere (the lead-in line included) and never tighter than R
        check_g2(path.segments)
        s = np.linspace(path.s_min, path.s_max, 2001)
        assert np.abs(path.curvature(s)).max() <= 1 / route["min_turn_radius"] + 1e-12
    t = np.array(data.draw(st.lists(st.floats(0.0, 0.999), min_size=1, max_size=6))) * path.s_max
    v = data.draw(st.floats(0.3, 3.0))
    state = simulate(path, f, t / v, lead_speed=v)
    chord = np.linalg.norm(state.xy[:, 1:] - state.xy[:, :-1], axis=-1)
    np.testing.assert_allclose(chord, np.broadcast_to(f.links, chord.shape), rtol=0, atol=1e-10)
    np.testing.assert_allclose(state.xy, path.point(state.s), rtol=0, atol=1e-10)
    assert np.all(np.diff(state.s, axis=1) < 0)
    # Exact speeds against a central difference of positions (truncation ~h², rounding ~1e-12/h).
    h = 1e-4
    lo, hi = np.maximum(t - h * v, 0.0), np.minimum(t + h * v, path.s_max)
    xp = place_chain(path, f, hi).xy
    xm = place_chain(path, f, lo).xy
    fd = v * np.linalg.norm(xp - xm, axis=-1) / (hi - lo)[:, None]
    np.testing.assert_allclose(state.speed, fd, rtol=0, atol=2e-6)
    # The vectorised route evaluation places the chain as the generic one of the same segments.
    if isinstance(path, RoutePath) and path.pieces is not None:
        plain = CompositePath(path.segments, path.s_min)
        np.testing.assert_allclose(place_chain(plain, f, t).xy, state.xy, rtol=0, atol=1e-10)


def test_a_route_path_evaluates_like_its_segments():
    path = route_path(LINE_ARC_CLOTHOID, lead_in=5.0)
    s = np.linspace(path.s_min, path.s_max, 777)
    plain = CompositePath(path.segments, path.s_min)
    assert np.abs(path.point(s) - plain.point(s)).max() <= 1e-12
    assert np.abs(path.tangent(s) - plain.tangent(s)).max() <= 1e-13
    assert np.abs(path.curvature(s) - plain.curvature(s)).max() <= 1e-15
    assert isinstance(path.segments[3], Clothoid)


def test_a_route_with_a_spiral_and_a_clothoid_places_the_chain_exactly():
    # Neither all polar (the kernel) nor all of arc-length parameter (RoutePath): the generic CompositePath.
    route = {"segments": [
        {"kind": "line", "length": 12.0},
        {"kind": "spiral", "pitch": 2.0, "turns": 1.5, "start_radius": 8.0},
        {"kind": "clothoid", "length": 6.0, "curvature_rate": 0.02},
        {"kind": "line", "length": 10.0},
    ]}  # fmt: skip
    f = Formation.uniform(8, 2.0, 0.3, 0.2)
    path = route_path(route, lead_in=f.total_link_length + 2.0)
    assert type(path) is CompositePath and not path.table.polar
    state = place_chain(path, f, np.linspace(0.0, path.s_max, 40))
    chord = np.linalg.norm(state.xy[:, 1:] - state.xy[:, :-1], axis=-1)
    np.testing.assert_allclose(chord, np.broadcast_to(f.links, chord.shape), rtol=0, atol=1e-10)
    np.testing.assert_allclose(state.xy, path.point(state.s), rtol=0, atol=1e-10)
    assert np.all(np.diff(state.s, axis=1) < 0)
