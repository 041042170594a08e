"""Tests of coilpath.kinematics: the first root behind, chain invariants on spirals and composite paths,
speed scaling, time grids, placement errors, the compiled and vectorised solvers agree."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coilpath.errors import InputError, PlacementError
from coilpath.formation import Body, Formation
from coilpath.kinematics import place_chain, simulate, time_grid
from coilpath.paths import CompositePath, LineSegment, inward_spiral


def _first_root_brute_force(path, s_k, L, ds=1e-4):
    """Scan backwards from s_k on a fine grid for the first chord >= L, then polish by bisection."""
    p = path.point(s_k)
    s = np.arange(s_k, max(path.s_min, s_k - 3 * L - 5), -ds)
    d = np.linalg.norm(path.point(s) - p, axis=1)
    i = int(np.argmax(d >= L))
    assert d[i] >= L
    lo, hi = s[i], s[i - 1]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if np.linalg.norm(path.point(mid) - p) >= L:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


links_st = st.lists(st.floats(0.5, 4.0), min_size=1, max_size=12)


def test_follower_is_the_first_root_behind():
    # Near the centre of a tight spiral the chord equation has several roots.
    f = Formation([Body(2.2, 0.3, 0.275)] * 6)
    path = inward_spiral(0.55, 12 * np.pi, f.total_link_length)
    st_ = place_chain(path, f, np.array([0.0, 20.0, 40.0, 55.0]))
    for i in range(st_.n_times):
        for k in range(f.n_bodies):
            ref = _first_root_brute_force(path, st_.s[i, k], f.links[k])
            assert st_.s[i, k + 1] == pytest.approx(ref, abs=1e-9)


@settings(max_examples=60, deadline=None)
@given(
    pitch=st.floats(0.3, 2.0),
    links=links_st,
    r_head=st.floats(0.0, 1.0),
    times=st.lists(st.floats(0.0, 20.0), min_size=1, max_size=8),
    v=st.floats(0.2, 3.0),
)
def test_chain_invariants_on_spirals(pitch, links, r_head, times, v):
    f = Formation([Body(L + 0.4, 0.3, 0.2) for L in links])
    b = pitch / (2 * np.pi)
    # Start the lead between 2 and 12 link lengths out, so the whole window stays placeable.
    r0 = 2 * max(links) + 20 * v + r_head * 10 * max(links)
    path = inward_spiral(pitch, r0 / b, f.total_link_length)
    t = np.asarray(times)
    st_ = simulate(path, f, t, lead_speed=v)
    # Links keep their length.
    chord = np.linalg.norm(st_.xy[:, 1:] - st_.xy[:, :-1], axis=-1)
    np.testing.assert_allclose(chord, np.broadcast_to(f.links, chord.shape), rtol=0, atol=1e-10)
    # Handles lie on the path, behind each other.
    np.testing.assert_allclose(st_.xy, path.point(st_.s), rtol=0, atol=1e-10)
    assert np.all(np.diff(st_.s, axis=1) < 0)
    # s is a difference of closed-form arc lengths from the spiral centre: a few ulps of those.
    np.testing.assert_allclose(st_.s[:, 0], v * t, rtol=0, atol=8 * np.spacing(path.segments[0]._S_start))
    # Speeds equal a central finite difference of positions. The step balances the
    # difference's truncation error (~h²) against rounding in positions of spirals up
    # to ~100 m across (~1e-11 m, divided by 2h).
    h = 2e-4
    xp = simulate(path, f, t + h, lead_speed=v).xy
    xm = simulate(path, f, t - h, lead_speed=v).xy
    fd = np.linalg.norm(xp - xm, axis=-1) / (2 * h)
    np.testing.assert_allclose(st_.speed, fd, rtol=0, atol=1e-6)


@settings(max_examples=30, deadline=None)
@given(links=st.lists(st.floats(0.5, 4.0), min_size=1, max_size=6), s=st.floats(0.0, 30.0))
def test_chain_on_a_composite_path_straddles_joints(links, s):
    # Line – arc – line hairpin: links straddle both joints for many lead positions.
    from coilpath.paths import CircularArc

    path = CompositePath(
        [
            LineSegment((-40.0, -5.0), (0.0, -5.0)),
            CircularArc((0.0, 0.0), 5.0, -np.pi / 2, np.pi),
            LineSegment((0.0, 5.0), (-40.0, 5.0)),
        ],
        s_start=-40.0,
    )
    f = Formation([Body(L + 0.2, 0.2, 0.1) for L in links])
    st_ = place_chain(path, f, np.array([s, s + 1.3]))
    chord = np.linalg.norm(st_.xy[:, 1:] - st_.xy[:, :-1], axis=-1)
    np.testing.assert_allclose(chord, np.broadcast_to(f.links, chord.shape), atol=1e-10)
    np.testing.assert_allclose(st_.xy, path.point(st_.s), atol=1e-10)
    h = 1e-5
    fd = np.linalg.norm(place_chain(path, f, [s + h]).xy - place_chain(path, f, [s - h]).xy, axis=-1) / (2 * h)
    np.testing.assert_allclose(st_.speed[0], fd[0], atol=1e-6)


def test_speeds_scale_with_lead_speed():
    f = Formation([Body(2.0, 0.3, 0.2)] * 5)
    path = inward_spiral(0.7, 30.0, f.total_link_length)
    a = simulate(path, f, [0.0, 3.0], lead_speed=1.0)
    b = simulate(path, f, [0.0, 1.5], lead_speed=2.0)
    np.testing.assert_allclose(b.speed, 2.0 * a.speed, rtol=1e-13)
    np.testing.assert_allclose(b.xy, a.xy, atol=1e-12)


def test_time_grid():
    np.testing.assert_array_equal(time_grid(0, 300, 1), np.arange(301.0))
    np.testing.assert_allclose(time_grid(-100, 100, 0.5), np.arange(-200, 201) / 2)
    with pytest.raises(InputError, match="dt"):
        time_grid(0, 1, 0)
    with pytest.raises(InputError, match="dt"):
        time_grid(0, 1, -1)
    with pytest.raises(InputError, match="t_end"):
        time_grid(2, 1, 1)
    with pytest.raises(InputError, match="t_start"):
        time_grid(float("nan"), 1, 1)


def test_path_too_short_behind_names_time_and_handle():
    path = CompositePath([LineSegment((0.0, 0.0), (10.0, 0.0))])
    f = Formation([Body(3.0, 0.2, 0.5)] * 3)  # links of 2 m: the third hinge needs 6 m of path
    with pytest.raises(PlacementError, match=r"handle 2 .* t = 2 s"):
        simulate(path, f, [8.0, 2.0], s0=0.0)


@settings(max_examples=40, deadline=None)
@given(
    pitch=st.floats(0.3, 2.0),
    links=st.lists(st.floats(0.5, 4.0), min_size=1, max_size=10),
    r_head=st.floats(0.0, 1.0),
    s=st.lists(st.floats(0.0, 1.0), min_size=1, max_size=6),
)
def test_compiled_and_vectorised_solvers_agree(pitch, links, r_head, s):
    """The compiled per-time loop (numba) and the vectorised solver place every handle alike."""
    from coilpath import _chain_kernel, kinematics

    assert _chain_kernel.AVAILABLE  # numba is a dependency: the fast path is what users run
    f = Formation([Body(L + 0.4, 0.3, 0.2) for L in links])
    b = pitch / (2 * np.pi)
    path = inward_spiral(pitch, (2 * max(links) + r_head * 10 * max(links) + 3.0) / b, f.total_link_length * 2)
    # Lead positions anywhere from the start (s = 0) to the spiral centre (s_max), where the
    # path ends: a lead further in is off the path (the example pitch 2.0, one 0.5 m link,
    # s = 26 m once drawn here lies 0.27 m past the centre of a 4 m-radius start).
    s = np.asarray(s) * path.s_max
    a = place_chain(path, f, s)
    kinematics._FORCE_NUMPY = True
    try:
        v = place_chain(path, f, s)
    finally:
        kinematics._FORCE_NUMPY = False
    np.testing.assert_allclose(a.xy, v.xy, rtol=0, atol=1e-11)
    np.testing.assert_allclose(a.speed, v.speed, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(a.segment, v.segment)


def test_compiled_and_vectorised_solvers_agree_on_the_turnaround(monkeypatch):
    from coilpath import kinematics
    from coilpath.studies import turn_motion

    a = turn_motion(t_start=-30.0, t_end=60.0, dt=0.25).state
    monkeypatch.setattr(kinematics, "_FORCE_NUMPY", True)
    v = turn_motion(t_start=-30.0, t_end=60.0, dt=0.25).state
    np.testing.assert_allclose(a.xy, v.xy, rtol=0, atol=1e-11)
    np.testing.assert_allclose(a.speed, v.speed, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(a.segment, v.segment)
