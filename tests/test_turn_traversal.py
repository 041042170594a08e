"""Tests for coilpath.turn.traversal: placement on a turn path, the traversal window, peak and clearance scans."""

from types import SimpleNamespace

import numpy as np
import pytest

from coilpath.errors import InputError
from coilpath.formation import Formation, bench_dragon
from coilpath.kinematics import place_chain
from coilpath.turn.design import decode, s_curve_design
from coilpath.turn.geometry import s_curve, turnaround_path
from coilpath.turn.traversal import (
    TurnPaths,
    chain_extent,
    chain_extent_estimate,
    clearance_scan,
    peak_speed_ratio,
    place_on_turn,
    speed_profile,
    traversal,
    traversal_legs,
    traversal_window,
    turn_paths,
)

SHORT = Formation(bench_dragon().bodies[:12])


@pytest.fixture(scope="module")
def turn():
    return s_curve(1.7)


def test_place_on_turn_matches_place_chain(turn):
    f = bench_dragon()
    paths = turn_paths(turn, 450.0, 100.0)
    s = np.array([-30.0, 0.0, 4.0, 12.0, 60.0])
    a, b = place_on_turn(paths, f, s), place_chain(paths.path, f, s)
    np.testing.assert_allclose(a.xy, b.xy, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.speed, b.speed, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(a.segment, b.segment)
    np.testing.assert_array_equal(speed_profile(paths, f, s), a.speed)


def test_turn_paths_split_the_spirals(turn):
    paths = turn_paths(turn, 30.0, 40.0)
    assert paths.curve is turn and paths.s_exit == turn.s_exit
    assert paths.inward.segments == paths.path.segments[:1] and paths.outward.segments == paths.path.segments[-1:]
    assert paths.inward.s_min == paths.path.s_min and paths.inward.s_max == pytest.approx(0.0, abs=1e-12)
    assert paths.outward.s_min == pytest.approx(turn.s_exit, abs=1e-12)
    s = np.linspace(paths.outward.s_min, paths.outward.s_max, 50)
    np.testing.assert_allclose(paths.outward.point(s), paths.path.point(s), rtol=0, atol=1e-12)


def test_any_turn_path_a_six_arc_design():
    # TurnPaths.along takes any turn path: a GA design of six arcs between the spirals.
    d = decode([0.87, 0.3, -0.2, 2.9, 0.9, -0.2, -0.8, -1.2, 1.8, 0.5])
    paths = TurnPaths.along(d.path(40.0, 40.0), d.s_exit, d)
    assert len(paths.path.segments) == len(d.segments) + 2
    assert paths.outward.s_min == pytest.approx(d.length, abs=1e-9)
    s = np.linspace(-5.0, d.length + 5.0, 23)
    a, b = place_on_turn(paths, SHORT, s), place_chain(paths.path, SHORT, s)
    np.testing.assert_allclose(a.xy, b.xy, rtol=0, atol=1e-12)


def test_the_s_curve_design_traverses_like_the_s_curve(turn):
    # The decoded S-curve (six arcs on the two circles) and the two-arc S-curve: the same window.
    f = Formation(bench_dragon().bodies[:30])
    _, a0, b0 = traversal(turn, f, 5.0)
    _, a1, b1 = traversal(s_curve_design(), f, 5.0)
    assert a0 == a1 == -5.0
    assert b1 == pytest.approx(b0, abs=1e-8)


def test_traversal_window_puts_the_tail_at_the_margin(turn):
    for margin in (2.0, 5.0, 12.0):
        paths, s_a, s_b = traversal(turn, SHORT, margin)
        assert s_a == -margin
        st = place_on_turn(paths, SHORT, [s_b])
        assert float(st.s[0, -1]) == pytest.approx(turn.s_exit + margin, abs=1e-9)
        assert st.segment[0, -1] == 3  # every handle on the out-spiral
        assert traversal_window(paths, SHORT, margin) == (s_a, s_b)
        before, after = traversal_legs(SHORT, margin)
        assert paths.path.s_min == pytest.approx(-before, abs=1e-9)
        assert paths.path.s_max == pytest.approx(turn.s_exit + after, abs=1e-9)


def test_chain_extents_agree():
    for f in (SHORT, bench_dragon(), Formation.from_runs([(1, 3.41, 0.3, 0.275), (5000, 2.2, 0.3, 0.275)])):
        assert chain_extent_estimate(f) == pytest.approx(chain_extent(f), rel=1e-12)
        assert chain_extent(f) > f.total_link_length


def test_peak_speed_ratio_bounds_a_fine_scan(turn):
    paths, s_a, s_b = traversal(turn, SHORT, 5.0)
    peak, at, handle = peak_speed_ratio(paths, SHORT, s_a, s_b)
    s = np.linspace(s_a, s_b, 4001)
    r = speed_profile(paths, SHORT, s)
    assert r.max() <= peak * (1 + 1e-12)  # nothing on the fine grid beats the refined peak
    assert r.max() >= peak * (1 - 1e-3)
    at_peak = speed_profile(paths, SHORT, [at])[0]
    assert at_peak.max() == pytest.approx(peak, rel=1e-12) and at_peak[handle] == pytest.approx(peak, rel=1e-9)


def _v_clearance(state, formation):
    # A V-shaped clearance with its minimum, 1 m, when the lead is at s = 20.3 m (off the scan grid).
    v = 1.0 + 0.01 * np.abs(state.s[:, 0] - 20.3)
    return SimpleNamespace(value=v, pair=np.tile([0, 2], (v.size, 1)))


def test_clearance_scan_refines_the_minimum(turn):
    paths, s_a, s_b = traversal(turn, SHORT, 5.0)
    c = clearance_scan(paths, SHORT, s_a, s_b, step=2.0, clearance_fn=_v_clearance)
    assert c.min_clearance == pytest.approx(1.0, abs=1e-7)
    assert c.at_lead_s == pytest.approx(20.3, abs=1e-5)
    assert c.pair == (0, 2)
    assert 0.0 < c.min_speed_ratio <= 1.0


def test_clearance_scan_default_is_the_exact_clearance(turn):
    from coilpath.collision import clearance

    paths, s_a, s_b = traversal(turn, SHORT, 5.0)
    c = clearance_scan(paths, SHORT, s_a, s_b, step=0.5)
    st = place_on_turn(paths, SHORT, [c.at_lead_s])
    assert float(clearance(st, SHORT, horizon=2.0).value[0]) == pytest.approx(c.min_clearance, abs=1e-12)
    grid = place_on_turn(paths, SHORT, np.linspace(s_a, s_b, 200))
    assert float(clearance(grid, SHORT, horizon=2.0).value.min()) >= c.min_clearance - 1e-9


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda p: TurnPaths.along(turnaround_path(s_curve(1.7), 5.0, 5.0).segments, 1.0), "path"),
        (lambda p: TurnPaths.along(p.path, float("nan")), "s_exit"),
        (lambda p: turn_paths("turn", 5.0, 5.0), "turn"),
        (lambda p: clearance_scan(p, SHORT, 1.0, 0.0), "s_b"),
        (lambda p: clearance_scan(p, SHORT, 0.0, 1.0, step=0.0), "step"),
        (lambda p: clearance_scan(p, SHORT, 0.0, 1.0, n_refine=0), "n_refine"),
        (lambda p: clearance_scan(None, SHORT, 0.0, 1.0), "paths"),
        (lambda p: place_on_turn(p, "dragon", [0.0]), "formation"),
    ],
)
def test_bad_inputs(turn, call, field):
    with pytest.raises(InputError) as err:
        call(turn_paths(turn, 20.0, 20.0))
    assert err.value.field == field


def _long_chain(n_bodies):
    from coilpath.formation import Body

    return Formation([Body(3.41, 0.3, 0.275)] + [Body(2.2, 0.3, 0.275)] * (n_bodies - 1))


@pytest.mark.parametrize("pitch", [1.7, 1.2])
def test_the_forward_chains_scan_is_the_envelope_and_finds_the_same_peak(pitch, monkeypatch):
    import importlib

    tv = importlib.import_module("coilpath.turn.traversal")
    f = _long_chain(400)
    paths, s_a, s_b = tv.traversal(s_curve(pitch), f, 5.0)
    assert tv._orbit_scan(paths, f, s_a, s_b, 0.25) is None  # below ORBIT_BODIES: the plain grid
    monkeypatch.setattr(tv, "ORBIT_BODIES", 100)
    grid, env = tv._orbit_scan(paths, f, s_a, s_b, 0.25)
    # Lead positions over the whole window, about a step apart; at each, the envelope of the placed chain.
    assert grid[0] == s_a and grid[-1] == s_b and np.all(np.diff(grid) > 0) and np.diff(grid).max() <= 0.25 + 1e-9
    pick = np.linspace(0, grid.size - 1, 300).astype(int)
    np.testing.assert_allclose(env[pick], tv._envelope(paths, f, grid[pick])[0], rtol=1e-11, atol=0)
    # The same peak as the plain scan (its position to the bracketing tolerance of a flat maximum).
    peak, at, handle = tv.peak_speed_ratio(paths, f, s_a, s_b)
    monkeypatch.setattr(tv, "ORBIT_BODIES", 10**9)
    ref_peak, ref_at, ref_handle = tv.peak_speed_ratio(paths, f, s_a, s_b)
    assert handle == ref_handle and abs(peak - ref_peak) <= 1e-13 * ref_peak and abs(at - ref_at) <= 1e-6


def test_the_forward_chains_scan_ends_on_the_placed_chain_past_the_tail(monkeypatch):
    # A chain whose tail ends the window just past the exit: its last positions come from the plain grid.
    import importlib

    tv = importlib.import_module("coilpath.turn.traversal")
    monkeypatch.setattr(tv, "ORBIT_BODIES", 100)
    f = _long_chain(150)
    paths, s_a, s_b = tv.traversal(s_curve(1.7), f, 12.0)
    grid, env = tv._orbit_scan(paths, f, s_a, s_b, 0.25)
    tail = grid > grid[-1] - 5.0
    np.testing.assert_allclose(env[tail], tv._envelope(paths, f, grid[tail])[0], rtol=1e-11, atol=0)
