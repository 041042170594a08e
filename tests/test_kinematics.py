"""Tests of coilpath.kinematics: the first root behind, chain invariants on spirals and composite paths,
speed scaling, time grids, placement errors, the compiled and vectorised solvers agree."""

import functools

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


def test_the_compiled_placement_on_threads_is_the_one_thread_placement_bit_for_bit(monkeypatch):
    from coilpath import _chain_kernel
    from coilpath.studies.trajectory import default_spiral_path

    f = Formation([Body(3.41, 0.3, 0.275)] + [Body(2.2, 0.3, 0.275)] * 400)
    path = default_spiral_path(f, 0.55)
    t = np.linspace(0.0, 400.0, 203)  # 203 × 402 handle-times: over PARALLEL_HANDLE_TIMES, in blocks on threads
    assert t.size * f.n_handles >= _chain_kernel.PARALLEL_HANDLE_TIMES
    threads = simulate(path, f, t)
    monkeypatch.setattr(_chain_kernel, "PARALLEL_HANDLE_TIMES", 1 << 62)
    one = simulate(path, f, t)
    for name in ("s", "xy", "tangent", "speed", "segment"):
        np.testing.assert_array_equal(getattr(threads, name), getattr(one, name))
    # A failure found on a thread is reported as on one: the same time and handle.
    short = CompositePath(path.segments, s_start=path.s_min + 600.0)
    with pytest.raises(PlacementError) as on_one:
        simulate(short, f, t)
    monkeypatch.setattr(_chain_kernel, "PARALLEL_HANDLE_TIMES", 0)
    with pytest.raises(PlacementError) as on_threads:
        simulate(short, f, t)
    assert str(on_threads.value) == str(on_one.value)


# ---------------------------------------------------------------------------
# Exact accelerations (coilpath.motion) and lead schedules
# ---------------------------------------------------------------------------


@functools.lru_cache(maxsize=1)
def _turn_path():
    from coilpath.turn.geometry import s_curve
    from coilpath.turn.traversal import turn_paths

    return turn_paths(s_curve(1.7), 40.0, 20.0).path


def _away_from_joints(path, f, s_lead, gap):
    """Lead positions at which no handle is within ``gap`` of a joint (where r' jumps)."""
    st_ = place_chain(path, f, s_lead)
    d = np.abs(st_.s[:, :, None] - path.joints[None, None, :]).min(axis=(1, 2)) if path.joints.size else np.inf
    return np.asarray(s_lead)[d > gap]


def _fd_check(path, f, s_lead, h):
    """Exact dr/ds and dφ/ds against central differences of the exact ratios and of the bodies' headings."""
    from coilpath.kinematics import speed_ratios

    r = speed_ratios(path, place_chain(path, f, s_lead))
    rp = speed_ratios(path, place_chain(path, f, s_lead + h))
    rm = speed_ratios(path, place_chain(path, f, s_lead - h))
    fd = (rp.ratio - rm.ratio) / (2 * h)
    scale = np.abs(r.slope).max(axis=1, keepdims=True) + 1e-3
    assert np.all(np.abs(r.slope - fd) < 1e-5 * scale)

    def heading(s):
        xy = place_chain(path, f, s).xy
        d = xy[:, :-1] - xy[:, 1:]
        return np.arctan2(d[..., 1], d[..., 0])

    dphi = np.angle(np.exp(1j * (heading(s_lead + h) - heading(s_lead - h)))) / (2 * h)
    scale = np.abs(r.turn).max(axis=1, keepdims=True) + 1e-3
    assert np.all(np.abs(r.turn - dphi) < 1e-5 * scale)
    return r


@settings(max_examples=40, deadline=None)
@given(
    pitch=st.floats(0.3, 2.0),
    links=st.lists(st.floats(0.5, 3.0), min_size=1, max_size=8),
    r_head=st.floats(0.0, 1.0),
    s=st.lists(st.floats(0.0, 0.9), min_size=1, max_size=5),
)
def test_ratio_slopes_and_turn_rates_equal_finite_differences_on_spirals(pitch, links, r_head, s):
    f = Formation([Body(L + 0.4, 0.3, 0.2) for L in links])
    b = pitch / (2 * np.pi)
    path = inward_spiral(pitch, (2 * max(links) + r_head * 10 * max(links) + 3.0) / b, f.total_link_length * 2)
    _fd_check(path, f, np.asarray(s) * path.s_max, 1e-4)


@settings(max_examples=30, deadline=None)
@given(
    links=st.lists(st.floats(0.6, 1.6), min_size=1, max_size=8),
    s=st.lists(st.floats(-5.0, 30.0), min_size=1, max_size=6),
)
def test_ratio_slopes_equal_finite_differences_through_the_s_curve(links, s):
    # The S-curve's joints: curvature (so r') jumps there; compare away from them.
    path = _turn_path()
    f = Formation([Body(L + 0.4, 0.3, 0.2) for L in links])
    s = _away_from_joints(path, f, np.asarray(s), 1e-2)
    if s.size:
        r = _fd_check(path, f, s, 1e-5)
        assert np.all(np.isfinite(r.curvature))


@settings(max_examples=20, deadline=None)
@given(
    links=st.lists(st.floats(0.6, 1.6), min_size=1, max_size=6),
    v0=st.floats(0.2, 2.0),
    v1=st.floats(0.2, 2.0),
    frac=st.lists(st.floats(0.05, 0.95), min_size=1, max_size=4),
)
def test_accelerations_under_a_schedule_equal_finite_differences(links, v0, v1, frac):
    """Tangential acceleration = d(speed)/dt and lateral = speed × d(heading of travel)/dt, from the exact
    speeds and tangents at nearby times; speeds = d(arc position)/dt."""
    from coilpath.kinematics import LeadSchedule

    path = _turn_path()
    f = Formation([Body(L + 0.4, 0.3, 0.2) for L in links])
    sch = LeadSchedule.from_speeds([-2.0, 12.0], [v0, v1])  # one interval: smooth in time
    t = np.asarray(frac) * sch.duration
    t = t[np.isin(sch.at(t)[0], _away_from_joints(path, f, sch.at(t)[0], 5e-2))]
    if not t.size:
        return
    h = 1e-4
    st0, stp, stm = (simulate(path, f, t + d, schedule=sch) for d in (0.0, h, -h))
    np.testing.assert_allclose(st0.speed, (stp.s - stm.s) / (2 * h), rtol=0, atol=1e-6)
    fd_tan = (stp.speed - stm.speed) / (2 * h)
    scale = np.abs(st0.accel_tangential).max() + 1e-3
    assert np.all(np.abs(st0.accel_tangential - fd_tan) < 1e-5 * scale)
    turn = np.angle((stp.tangent[..., 0] + 1j * stp.tangent[..., 1]) / (stm.tangent[..., 0] + 1j * stm.tangent[..., 1]))
    fd_lat = st0.speed * turn / (2 * h)
    scale = np.abs(st0.accel_lateral).max() + 1e-3
    assert np.all(np.abs(st0.accel_lateral - fd_lat) < 1e-5 * scale)


def test_a_constant_schedule_is_the_constant_speed_motion():
    from coilpath.kinematics import LeadSchedule

    path = _turn_path()
    f = Formation.uniform(5, 2.0, 0.3, 0.275)
    sch = LeadSchedule.from_speeds(np.linspace(-5.0, 20.0, 11), np.full(11, 1.3))
    t = np.linspace(0.0, sch.duration, 7)
    a = simulate(path, f, t, schedule=sch)
    b = simulate(path, f, t, lead_speed=1.3, s0=-5.0)
    np.testing.assert_allclose(a.xy, b.xy, rtol=0, atol=1e-11)
    np.testing.assert_allclose(a.speed, b.speed, rtol=1e-12)
    # At constant lead speed the tangential acceleration is r' v² alone.
    from coilpath.kinematics import speed_ratios

    r = speed_ratios(path, b)
    np.testing.assert_allclose(a.accel_tangential, r.slope * 1.3**2, rtol=1e-12, atol=1e-14)
    assert a.at(2).accel_lateral.shape == (1, f.n_handles)


@settings(max_examples=50, deadline=None)
@given(
    ds=st.lists(st.floats(0.01, 5.0), min_size=1, max_size=10),
    v=st.lists(st.one_of(st.just(0.0), st.floats(0.01, 3.0)), min_size=11, max_size=11),
    v0=st.floats(0.05, 3.0),
)
def test_lead_schedule_is_continuous_and_round_trips(ds, v, v0):
    from coilpath.kinematics import LeadSchedule

    s = np.concatenate(([0.0], np.cumsum(ds)))
    v = np.asarray([v0, *v[: len(ds)]])
    if np.any(v[:-1] + v[1:] <= 0):
        return
    sch = LeadSchedule.from_speeds(s, v)
    pos, vel, _ = sch.at(sch.t)
    np.testing.assert_allclose(pos, s, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(vel, v, rtol=1e-12, atol=1e-12)
    # Speeds are the time derivative of positions inside every interval (positions are quadratic
    # in time there, so the central difference within the interval is exact to rounding).
    mid = 0.5 * (sch.t[:-1] + sch.t[1:])
    h = 0.25 * np.diff(sch.t)
    fd = (sch.at(mid + h)[0] - sch.at(mid - h)[0]) / (2 * h)
    np.testing.assert_allclose(sch.at(mid)[1], fd, rtol=1e-9, atol=1e-9)
    back = LeadSchedule.from_positions(sch.t, sch.s, v0)
    np.testing.assert_allclose(back.v, v, rtol=1e-9, atol=1e-9)


def test_lead_schedule_bad_input():
    from coilpath.kinematics import LeadSchedule

    with pytest.raises(InputError, match="s = "):
        LeadSchedule.from_speeds([0.0, 0.0], [1.0, 1.0])
    with pytest.raises(InputError, match="v = "):
        LeadSchedule.from_speeds([0.0, 1.0], [-1.0, 1.0])
    with pytest.raises(InputError, match="never get on"):
        LeadSchedule.from_speeds([0.0, 1.0, 2.0], [1.0, 0.0, 0.0])
    sch = LeadSchedule.from_speeds([0.0, 1.0], [1.0, 1.0])
    with pytest.raises(InputError, match="within the schedule"):
        sch.at([2.0])
    with pytest.raises(InputError, match="reversing"):
        LeadSchedule.from_positions([0.0, 1.0, 2.0], [0.0, 2.0, 2.1], 0.0)
    path = CompositePath([LineSegment((0.0, 0.0), (10.0, 0.0))])
    with pytest.raises(InputError, match="schedule"):
        simulate(path, Formation.uniform(1, 2.0, 0.3, 0.2), [0.0], schedule="fast")


@pytest.mark.parametrize("n_times", [1, 200])  # the vectorised and (for larger work) the compiled placement
def test_a_lead_speed_whose_follower_speeds_overflow_is_refused_naming_it(n_times):
    from coilpath.paths import CircularArc

    hairpin = [LineSegment((-40.0, -5.0), (0.0, -5.0)), CircularArc((0.0, 0.0), 5.0, -np.pi / 2, np.pi)]
    path = CompositePath([*hairpin, LineSegment((0.0, 5.0), (-40.0, 5.0))], s_start=-40.0)
    f = Formation.uniform(3, 3.0, 0.3, 0.1)
    s = np.linspace(5.0, 20.0, n_times)  # the chain through the arc: some followers faster than the lead
    fast = place_chain(path, f, s, lead_speed=1.0).speed.max()
    assert fast > 1.0
    assert np.isfinite(place_chain(path, f, s, lead_speed=1e300).speed).all()
    with pytest.raises(InputError) as e:
        place_chain(path, f, s, lead_speed=np.finfo(float).max * (0.5 + 0.5 / fast))  # × fast: past the range
    assert e.value.field == "lead_speed"


def test_both_placement_solvers_on_request_agree_and_the_default_follows_the_size_rule():
    from coilpath.kinematics import vectorised_placement
    from coilpath.studies import default_spiral_path

    f = Formation.uniform(140, 2.0, 0.3, 0.2)  # >= NUMPY_MIN handles
    path = default_spiral_path(f, 0.55)
    s = np.linspace(0.0, 60.0, 130)
    assert vectorised_placement(s.size, f.n_handles)
    auto, vec, comp = (place_chain(path, f, s, vectorised=v) for v in (None, True, False))
    np.testing.assert_array_equal(auto.xy, vec.xy)
    np.testing.assert_allclose(comp.xy, vec.xy, rtol=0, atol=1e-10)
    np.testing.assert_allclose(comp.speed, vec.speed, rtol=1e-10)
    assert not vectorised_placement(3, f.n_handles)
    np.testing.assert_array_equal(place_chain(path, f, s[:3]).xy, place_chain(path, f, s[:3], vectorised=False).xy)
