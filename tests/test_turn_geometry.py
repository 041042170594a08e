"""Tests for coilpath.turn.geometry: the S-curve construction, the composite turn path and the shared pieces."""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from coilpath.errors import InputError
from coilpath.formation import Formation, bench_dragon
from coilpath.kinematics import place_chain
from coilpath.paths import ArchimedeanSpiral, CircularArc
from coilpath.turn.geometry import (
    arc_max_radius,
    entry_frame,
    minimum_turn_radius,
    s_curve,
    spiral_legs,
    turn_polylines,
    turnaround_path,
)

# The reference S-curve (pitch 1.7 m, R = 4.5 m, k = 2; docs/validation.md).
R1, R2, LENGTH, ENTRY = 3.005418, 1.502709, 13.621245, (-2.711856, -3.591078)
LEAD_LINK = 2.86

# A short chain with the bench dragon's links (the lead link is the long one).
SHORT = Formation(bench_dragon().bodies[:12])


@pytest.fixture(scope="module")
def turn():
    return s_curve(1.7, 4.5, 2.0)


@pytest.fixture(scope="module")
def path(turn):
    return turnaround_path(turn, 60.0, 60.0)


def test_reference_values(turn):
    assert abs(turn.radii[0] - R1) <= 1e-6
    assert abs(turn.radii[1] - R2) <= 1e-6
    assert abs(turn.length - LENGTH) <= 1e-6
    assert abs(turn.entry[0] - ENTRY[0]) <= 1e-6 and abs(turn.entry[1] - ENTRY[1]) <= 1e-6
    assert turn.exit == (-turn.entry[0], -turn.entry[1])
    assert turn.radii[0] == pytest.approx(2.0 * turn.radii[1], rel=1e-15)


def test_construction_relations(turn):
    P, T, N = (np.array(v) for v in (turn.entry, turn.tangent, turn.normal))
    (c1, c2), (r1, r2), J = (np.array(c) for c in turn.centres), turn.radii, np.array(turn.join)
    assert abs(np.hypot(*P) - 4.5) <= 1e-12  # the entry point is on the turning circle
    assert abs(T @ N) <= 1e-15 and P @ N < 0  # N is the centre-side normal
    assert np.hypot(*(c1 - c2)) == pytest.approx(r1 + r2, rel=1e-14)  # the arcs touch
    assert np.hypot(*(J - c1)) == pytest.approx(r1, rel=1e-14)
    assert np.hypot(*(J - c2)) == pytest.approx(r2, rel=1e-14)
    assert turn.sweeps[0] == -turn.sweeps[1] and turn.sweep > 0  # equal sweeps, clockwise then ccw
    assert turn.length == pytest.approx((r1 + r2) * turn.sweep, rel=1e-15)
    assert turn.inside and turn.max_radius <= 4.5 * (1 + 1e-12)


def test_path_layout(turn, path):
    assert [type(g) for g in path.segments] == [ArchimedeanSpiral, CircularArc, CircularArc, ArchimedeanSpiral]
    np.testing.assert_allclose(path.joints, turn.joints, atol=1e-12)
    assert path.joints[0] == 0.0  # s = 0 at the entry point
    np.testing.assert_allclose(path.point(0.0), turn.entry, atol=1e-12)
    np.testing.assert_allclose(path.point(path.joints[1]), turn.join, atol=1e-12)
    np.testing.assert_allclose(path.point(path.joints[2]), turn.exit, atol=1e-12)
    # turnaround_path promises s in [−before, length + after] to rounding: the ends are sums
    # and differences of closed-form arc lengths (~1e2 m), so they may miss by an ulp or two.
    assert path.s_min == pytest.approx(-60.0, rel=0, abs=1e-12)
    assert path.s_max == pytest.approx(turn.length + 60.0, rel=0, abs=1e-12)
    # Out-spiral = in-spiral rotated by π: the point 10 m past the exit mirrors the one 10 m before the entry.
    np.testing.assert_allclose(path.point(turn.length + 10.0), -path.point(-10.0), atol=1e-12)


def test_g1_at_every_joint(path):
    for j in path.joints:
        for e in (1e-6, 1e-8):
            p0, p1 = path.point(np.array([j - e, j + e]))
            assert np.hypot(*(p1 - p0)) <= 2 * e * (1 + 1e-6)  # no gap: points 2e apart on either side
            t0, t1 = path.tangent(np.array([j - e, j + e]))
            # tangent jump at most the turning over 2e of arc (|κ| < 1)
            assert math.atan2(t0[0] * t1[1] - t0[1] * t1[0], t0 @ t1) == pytest.approx(0.0, abs=2 * e)
    for a, b in zip(path.segments[:-1], path.segments[1:], strict=True):
        assert np.hypot(*(a.end - b.start)) <= 1e-12
        assert np.hypot(*(a.end_tangent() - b.start_tangent())) <= 1e-12


def test_curvature_on_arcs(turn, path):
    r1, r2 = turn.radii
    s1 = np.linspace(0.0, turn.s_join, 50)[1:-1]
    s2 = np.linspace(turn.s_join, turn.s_exit, 50)[1:-1]
    np.testing.assert_allclose(path.curvature(s1), -1.0 / r1, rtol=1e-13)  # clockwise (right turn)
    np.testing.assert_allclose(path.curvature(s2), 1.0 / r2, rtol=1e-13)  # counter-clockwise
    assert np.all(path.curvature(np.linspace(-50, -0.01, 20)) < 0)  # in-spiral turns clockwise
    assert np.all(path.curvature(turn.length + np.linspace(0.01, 50, 20)) > 0)  # out-spiral ccw


@settings(max_examples=60, deadline=None)
@given(
    k=st.floats(0.02, 50.0),
    pitch=st.floats(0.2, 4.0),
    radius=st.floats(0.5, 12.0),
    frac=st.floats(0.05, 1.0),
)
def test_length_does_not_depend_on_k(k, pitch, radius, frac):
    re = frac * radius
    ref = s_curve(pitch, radius, 2.0, re)
    t = s_curve(pitch, radius, k, re)
    assert t.length == pytest.approx(ref.length, rel=1e-12)
    assert t.sweep == pytest.approx(ref.sweep, rel=1e-12)
    b = pitch / (2 * math.pi)
    assert t.radii[0] + t.radii[1] == pytest.approx(math.hypot(re, b), rel=1e-13)  # r1 + r2 = √(R'² + b²)
    assert t.radii[0] == pytest.approx(k * t.radii[1], rel=1e-13)
    assert t.inside  # an S-curve from R' stays within radius R' <= R


def _check_invariants(path, formation, s_lead):
    state = place_chain(path, formation, s_lead)
    xy = state.xy
    chords = np.hypot(*(xy[:, :-1] - xy[:, 1:]).transpose(2, 0, 1))
    np.testing.assert_allclose(chords, np.broadcast_to(formation.links, chords.shape), rtol=0, atol=1e-10)
    np.testing.assert_allclose(xy, path.point(state.s), rtol=0, atol=1e-10)
    h = 1e-6
    fwd = place_chain(path, formation, s_lead + h).xy
    bwd = place_chain(path, formation, s_lead - h).xy
    fd = np.hypot(*((fwd - bwd) / (2 * h)).transpose(2, 0, 1))
    np.testing.assert_allclose(state.speed, fd, rtol=0, atol=1e-6)
    assert np.all(np.diff(state.s, axis=1) < 0)  # every follower is behind its leader
    return state


@settings(max_examples=25, deadline=None)
@given(offsets=st.lists(st.floats(1e-6, 1.0), min_size=1, max_size=8), joint=st.integers(0, 2))
def test_chain_invariants_across_joints(path, offsets, joint):
    # The lead is past the joint and, since an arc is never shorter than its chord,
    # the tail is before it: some link straddles the joint at every lead position.
    s_lead = path.joints[joint] + SHORT.total_link_length * np.array(offsets)
    state = _check_invariants(path, SHORT, s_lead)
    assert np.all(state.segment[:, -1] <= joint) and np.all(state.segment[:, 0] > joint)


def test_chain_invariants_every_joint_straddled(path):
    s_lead = np.linspace(-1.0, 40.0, 400)
    state = _check_invariants(path, SHORT, s_lead)
    straddle = state.segment[:, :-1] != state.segment[:, 1:]
    for j in range(3):  # some link has its ends on segments j and j + 1
        assert np.any(straddle & (state.segment[:, 1:] == j) & (state.segment[:, :-1] == j + 1))
    assert set(np.unique(state.segment[:, 0])) == {0, 1, 2, 3}  # the paper's four situations


@settings(max_examples=20, deadline=None)
@given(
    pitch=st.floats(0.3, 3.0),
    radius=st.floats(2.0, 9.0),
    k=st.floats(0.5, 4.0),
    offsets=st.lists(st.floats(-0.1, 1.0), min_size=2, max_size=6),
)
def test_chain_invariants_random_turns(pitch, radius, k, offsets):
    assume(radius >= minimum_turn_radius(pitch, k, LEAD_LINK) * 1.02)
    turn = s_curve(pitch, radius, k, link=LEAD_LINK)
    path = turnaround_path(turn, 40.0, 40.0)
    s_lead = (turn.length + 1.1 * SHORT.total_link_length) * np.array(offsets)
    _check_invariants(path, SHORT, s_lead)


def test_minimum_turn_radius_formula():
    bound = minimum_turn_radius(1.7, 2.0, LEAD_LINK)
    b = 1.7 / (2 * math.pi)
    assert bound == pytest.approx(math.sqrt((1.5 * LEAD_LINK) ** 2 - b * b), rel=1e-15)
    t = s_curve(1.7, bound, 2.0)
    assert 2 * t.radii[1] == pytest.approx(LEAD_LINK, rel=1e-14)  # the link just fits the tighter arc
    # k < 1: the first arc is the tighter one, so k and 1/k give the same bound.
    assert minimum_turn_radius(1.7, 0.5, LEAD_LINK) == pytest.approx(bound, rel=1e-15)
    assert minimum_turn_radius(1.7, 1.0, LEAD_LINK) == pytest.approx(math.sqrt(LEAD_LINK**2 - b * b), rel=1e-15)
    assert minimum_turn_radius(100.0, 2.0, 0.1) == 0.0


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"pitch": 0.0}, "pitch"),
        ({"pitch": -1.7}, "pitch"),
        ({"pitch": float("nan")}, "pitch"),
        ({"turn_radius": 0.0}, "turn_radius"),
        ({"ratio": 0.0}, "ratio"),
        ({"ratio": -2.0}, "ratio"),
        ({"entry_radius": 0.0}, "entry_radius"),
        ({"entry_radius": -1.0}, "entry_radius"),
        ({"entry_radius": 4.5000001}, "entry_radius"),
        ({"turn_radius": 4.0, "link": LEAD_LINK}, "turn_radius"),
        ({"entry_radius": 4.2, "link": LEAD_LINK}, "entry_radius"),
    ],
)
def test_bad_inputs(kwargs, field):
    args = {"pitch": 1.7, "turn_radius": 4.5, "ratio": 2.0} | kwargs
    with pytest.raises(InputError) as err:
        s_curve(**args)
    assert err.value.field == field
    assert "allowed" in str(err.value)


def test_too_small_radius_names_the_bound():
    with pytest.raises(InputError, match=r">= 4\.281459 m") as err:
        s_curve(1.7, 4.0, 2.0, link=LEAD_LINK)
    assert "longest link" in err.value.allowed
    s_curve(1.7, 4.2815, 2.0, link=LEAD_LINK)  # just above the bound is fine


def test_path_extent_errors(turn):
    with pytest.raises(InputError):
        turnaround_path(turn, 0.0, 10.0)
    with pytest.raises(InputError):
        turnaround_path(turn, 10.0, -1.0)


def test_turn_path_method_is_turnaround_path(turn):
    a, b = turn.path(20.0, 30.0), turnaround_path(turn, 20.0, 30.0)
    s = np.linspace(a.s_min, a.s_max, 101)
    np.testing.assert_array_equal(a.point(s), b.point(s))
    assert turn.s_exit == turn.s_join + turn.arc_lengths[1]


@settings(max_examples=60, deadline=None)
@given(
    cx=st.floats(-5.0, 5.0),
    cy=st.floats(-5.0, 5.0),
    r=st.floats(0.1, 4.0),
    a0=st.floats(-math.pi, math.pi),
    sweep=st.floats(-2 * math.pi, 2 * math.pi),
)
def test_arc_max_radius_is_the_largest_sampled_distance(cx, cy, r, a0, sweep):
    a = a0 + np.linspace(0.0, sweep, 20001)
    dense = float(np.hypot(cx + r * np.cos(a), cy + r * np.sin(a)).max())
    best = arc_max_radius((cx, cy), r, a0, sweep)
    # Never below a sampled point; above the densest sample by at most the chord sagitta r(Δa)²/8.
    assert best >= dense - 1e-12
    assert best <= dense + r * (abs(sweep) / 20000) ** 2 / 8 + 1e-12


def test_entry_frame_is_on_the_spiral_and_points_inward():
    for pitch, re in ((1.7, 4.5), (0.55, 2.0), (3.0, 9.0)):
        P, T, th = entry_frame(pitch, re)
        b = pitch / (2 * math.pi)
        assert th == pytest.approx(re / b, rel=1e-15)
        np.testing.assert_allclose(P, re * np.array([math.cos(th), math.sin(th)]), rtol=0, atol=1e-15 * re)
        assert np.hypot(*T) == pytest.approx(1.0, rel=1e-15)
        # Travel inward: a small step along T gets closer to the centre, and T is the spiral's tangent.
        step = 1e-6 * re
        assert np.hypot(*(P + step * T)) < re
        Q = b * (th - 1e-7) * np.array([math.cos(th - 1e-7), math.sin(th - 1e-7)])
        np.testing.assert_allclose((Q - P) / np.hypot(*(Q - P)), T, rtol=0, atol=1e-6)


def test_spiral_legs_meet_the_turn(turn):
    spiral_in, spiral_out = spiral_legs(turn.pitch, turn.theta_entry, 25.0, 35.0)
    assert spiral_in.length == pytest.approx(25.0, rel=1e-12)
    assert spiral_out.length == pytest.approx(35.0, rel=1e-12)
    np.testing.assert_allclose(spiral_in.end, turn.entry, atol=1e-12)
    np.testing.assert_allclose(spiral_out.start, turn.exit, atol=1e-12)
    np.testing.assert_allclose(spiral_in.end_tangent(), turn.tangent, atol=1e-12)
    np.testing.assert_allclose(spiral_out.start_tangent(), turn.tangent, atol=1e-12)
    with pytest.raises(InputError) as err:
        spiral_legs(turn.pitch, turn.theta_entry, 10.0, 1e308)
    assert err.value.field == "after"


def test_turn_polylines_sample_the_pieces(turn, path):
    g = turn_polylines(turn)
    assert g["turn_radius"] == turn.turn_radius and g["length"] == turn.length
    np.testing.assert_array_equal(g["centres"], np.asarray(turn.centres))
    sixty = path  # the fixture has 60 m of spiral on either side; the default draws 30 m
    for key, n, lo, hi in (
        ("arc1_xy", 200, 0.0, turn.s_join),
        ("arc2_xy", 200, turn.s_join, turn.s_exit),
        ("in_spiral_xy", 400, -30.0, 0.0),
        ("out_spiral_xy", 400, turn.s_exit, turn.s_exit + 30.0),
    ):
        assert g[key].shape == (n, 2), key
        np.testing.assert_allclose(g[key], sixty.point(np.linspace(lo, hi, n)), rtol=0, atol=1e-9, err_msg=key)
    np.testing.assert_allclose(g["arc1_xy"][0], turn.entry, atol=1e-12)
    np.testing.assert_allclose(g["arc2_xy"][0], turn.join, atol=1e-12)
    np.testing.assert_allclose(g["out_spiral_xy"][0], turn.exit, atol=1e-12)
    assert turn_polylines(turn, 5.0, 5.0)["in_spiral_xy"].shape == (400, 2)
