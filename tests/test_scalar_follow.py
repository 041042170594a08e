"""coilpath._scalar_follow: one lead position's placement, fronts and forward chains are numpy's, bit for bit."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coilpath import _scalar_follow, kinematics, ratios
from coilpath.errors import CoilpathError, PlacementError
from coilpath.formation import Body, Formation
from coilpath.kinematics import place_chain
from coilpath.paths import ArchimedeanSpiral, CircularArc, CompositePath, LineSegment, inward_spiral
from coilpath.turn import s_curve, traversal


def _same_rows(one, two) -> None:
    """Position 0 of a two-position placement (the array solver) against the one-position one."""
    for name in ("s", "xy", "tangent", "speed", "segment"):
        a, b = getattr(one, name), getattr(two, name)[:1]
        assert a.dtype == b.dtype and a.shape == b.shape, name
        np.testing.assert_array_equal(a, b, err_msg=name)


@pytest.fixture
def counted(monkeypatch):
    """How many handles the scalar step placed (not None) and how many it left to the array solver."""
    calls = {"scalar": 0, "array": 0}
    real = kinematics.follow_one

    def wrapped(*args):
        out = real(*args)
        calls["scalar" if out is not None else "array"] += 1
        return out

    monkeypatch.setattr(kinematics, "follow_one", wrapped)
    return calls


@settings(max_examples=60, deadline=None)
@given(
    pitch=st.floats(0.3, 2.0),
    links=st.lists(st.floats(0.5, 4.0), min_size=1, max_size=12),
    turns=st.floats(1.0, 14.0),
    s=st.floats(0.0, 60.0),
)
def test_one_position_is_the_array_solvers_bit_for_bit(pitch, links, turns, s):
    # From far out to near a tight spiral's centre (several chord roots: the special cases).
    f = Formation([Body(L + 0.4, 0.3, 0.2) for L in links])
    path = inward_spiral(pitch, 2 * np.pi * turns + 4 * max(links) / pitch, f.total_link_length)
    s = min(s, float(path.s_max))
    try:
        two = place_chain(path, f, [s, s], vectorised=True)
    except Exception as e:  # the chain does not fit there: the one-position placement refuses alike
        with pytest.raises(type(e)):
            place_chain(path, f, [s], vectorised=True)
        return
    _same_rows(place_chain(path, f, [s], vectorised=True), two)


def test_the_scalar_step_places_most_handles_and_leaves_the_special_cases(counted):
    f = Formation([Body(2.2, 0.3, 0.275)] * 6)
    path = inward_spiral(0.55, 12 * np.pi, f.total_link_length)  # tight near the centre
    for s in (0.0, 20.0, 40.0, 55.0):
        _same_rows(place_chain(path, f, [s], vectorised=True), place_chain(path, f, [s, s], vectorised=True))
    assert counted["scalar"] == 4 * 6 and counted["array"] == 0
    # A step back past the path's start: the array solver, and its error, word for word.
    short = inward_spiral(0.55, 3 * np.pi, f.total_link_length)
    with pytest.raises(PlacementError) as two:
        place_chain(short, f, [0.0, 0.0], vectorised=True)
    with pytest.raises(PlacementError) as one:
        place_chain(short, f, [0.0], vectorised=True)
    assert str(one.value) == str(two.value) and "handle 6 cannot be placed" in str(one.value)
    assert counted["array"] == 1
    # Several segments: the scalar steps too, across the joint (the line behind the semicircle).
    turn = [LineSegment((-10.0, 0.0), (0.0, 0.0)), CircularArc((0.0, 2.0), 2.0, -np.pi / 2, np.pi)]
    path = CompositePath(turn, s_start=-10.0)
    before = counted["scalar"]
    g = Formation([Body(1.4, 0.3, 0.2)] * 3)
    one = place_chain(path, g, [1.0], vectorised=True)  # the lead 1 m into the arc: its handles on the line
    _same_rows(one, place_chain(path, g, [1.0, 1.0], vectorised=True))
    assert counted["scalar"] == before + 3 and one.segment[0].tolist() == [1, 0, 0, 0]


def test_the_default_maximum_speed_is_unchanged(monkeypatch):
    from coilpath.studies import max_lead_speed

    steps = {"n": 0}
    real = _scalar_follow.scalar_step

    def counted_step(*args):
        steps["n"] += 1
        return real(*args)

    monkeypatch.setattr(_scalar_follow, "scalar_step", counted_step)
    r = max_lead_speed(n_profile=0)
    # The window's placements, the ends of the scan, the brackets: ~6,000 handle-steps in scalars.
    assert steps["n"] > 5000
    assert (round(r.speed_mps, 6), round(r.peak_ratio, 6), r.handle) == (1.246266, 1.604793, 3)
    # Every bit as with the numpy solvers alone (no scalar table: every step is numpy's).
    _arrays_only(monkeypatch)
    a = max_lead_speed(n_profile=0)
    assert (a.speed_mps, a.peak_ratio, a.at_lead_s_m, a.handle, a.window_m) == (
        r.speed_mps,
        r.peak_ratio,
        r.at_lead_s_m,
        r.handle,
        r.window_m,
    )


def _arrays_only(monkeypatch) -> None:
    """No scalar steps from here: every polar table is refused, as where numpy's trigonometry is not libm's."""
    monkeypatch.setattr(_scalar_follow, "_TABLES", [])
    monkeypatch.setattr(_scalar_follow, "exact_scalars", lambda: False)
    monkeypatch.setattr(ratios, "SCALAR_POSITIONS", -1)  # no position in scalars


def test_numpys_trigonometry_is_the_c_librarys_here():
    # The scalar steps are exact only then (else they stand aside and the array solvers run: slower,
    # the same numbers). A failure here is a numpy build with its own float64 cos/sin.
    assert _scalar_follow.exact_scalars()
    x = np.random.default_rng(5).uniform(-1e4, 1e4, 20_000)
    assert np.cos(x).tolist() == [math.cos(v) for v in x.tolist()]
    assert np.sin(x).tolist() == [math.sin(v) for v in x.tolist()]


S_PATHS = {}


def _turn(pitch: float, lead: float, link: float, n: int):
    f = Formation([Body(lead + 0.55, 0.3, 0.275)] + [Body(link + 0.55, 0.3, 0.275)] * n)
    key = (pitch, lead, link, n)
    if key not in S_PATHS:
        S_PATHS[key] = traversal(s_curve(pitch), f, 5.0, vectorised=True)
    return f, *S_PATHS[key]


@settings(max_examples=40, deadline=None)
@given(
    pitch=st.sampled_from([1.5, 1.7, 2.3]),
    lead=st.floats(1.0, 3.0),
    link=st.floats(0.8, 2.0),
    n=st.integers(1, 30),
    u=st.lists(st.floats(0.0, 1.0), min_size=1, max_size=12),
    counts=st.integers(0, 40),
)
def test_the_scalar_fronts_are_numpys_bit_for_bit(pitch, lead, link, n, u, counts):
    # Through the S-curve: leads on the in-spiral, the arcs and the out-spiral, handles across every joint.
    f, paths, s_a, s_b = _turn(pitch, round(lead, 3), round(link, 3), n)
    s = s_a + np.asarray(u) * (s_b - s_a)
    links = np.minimum(np.arange(s.size) + counts, f.n_bodies)
    with pytest.MonkeyPatch.context() as m:
        m.setattr(ratios, "SCALAR_POSITIONS", -1)
        want = ratios.front_ratios(paths.path, f, s, links)
    np.testing.assert_array_equal(ratios.front_ratios(paths.path, f, s, links), want)


def test_the_scalar_fronts_take_the_solvers_fallback_and_leave_its_errors_to_numpy(monkeypatch):
    f, paths, _, _ = _turn(1.7, 2.86, 1.65, 12)
    # Leads just past the turn's joints: some first links' roots lie outside the solver's first bracket.
    s = np.linspace(12.0, 14.5, 40)
    calls = {"step": 0, "bracketed": 0}
    step, bracketed = _scalar_follow.scalar_step, _scalar_follow._bracketed

    def counted(name, fn):
        def wrapped(*args):
            calls[name] += 1
            return fn(*args)

        return wrapped

    monkeypatch.setattr(_scalar_follow, "scalar_step", counted("step", step))
    monkeypatch.setattr(_scalar_follow, "_bracketed", counted("bracketed", bracketed))
    monkeypatch.setattr(ratios, "SCALAR_POSITIONS", 10**9)  # every position in scalars, however many
    n = np.full(s.size, f.n_bodies)
    got = ratios.front_ratios(paths.path, f, s, n)
    assert 0 < calls["bracketed"] and calls["step"] > 10 * calls["bracketed"]
    with monkeypatch.context() as m:
        m.setattr(ratios, "SCALAR_POSITIONS", -1)
        np.testing.assert_array_equal(got, ratios.front_ratios(paths.path, f, s, n))
    # The bounds of the fallback are the array solver's.
    assert _scalar_follow.MAX_BRACKET_STEPS == kinematics._kernel.MAX_BRACKET_STEPS
    assert _scalar_follow._SAFE_NEWTON_STEPS == kinematics._MAX_NEWTON
    assert _scalar_follow.STEP_FRACTION == kinematics._STEP_FRACTION
    # A chain longer than the path behind its lead: numpy's error, word for word.
    short = CompositePath(paths.path.segments[1:], s_start=0.0)
    with pytest.raises(PlacementError) as one:
        ratios.front_ratios(short, f, [3.0, 9.0], [f.n_bodies, 2])
    with monkeypatch.context() as m, pytest.raises(PlacementError) as two:
        m.setattr(ratios, "SCALAR_POSITIONS", -1)
        ratios.front_ratios(short, f, [3.0, 9.0], [f.n_bodies, 2])
    assert str(one.value) == str(two.value) and "lead s = 3 m" in str(one.value)


@settings(max_examples=25, deadline=None)
@given(
    pitch=st.floats(0.5, 3.0),
    link=st.floats(0.4, 3.0),
    lead_extra=st.floats(0.0, 2.0),
    starts=st.lists(st.floats(0.0, 1.0), min_size=1, max_size=8),
    n_steps=st.integers(1, 60),
    arc=st.booleans(),
)
def test_the_scalar_chains_ahead_are_numpys_bit_for_bit(pitch, link, lead_extra, starts, n_steps, arc):
    # Three turns out from the 2nd (some chains run off its end: NaN from there), or a circle's arc
    # (the polar formulas' general branch).
    seg = CircularArc((1.0, -2.0), 3.0 * pitch, 0.5, 5.0) if arc else None
    seg = seg or ArchimedeanSpiral(pitch, 4.0 * np.pi, 10.0 * np.pi, clockwise=False)
    out = CompositePath([seg])
    _, q = out.locate(out.s_min + np.asarray(starts) * (out.s_max - out.s_min))
    want = ratios._orbits(out, q, link, link + lead_extra, n_steps)
    got = _scalar_follow.orbits(out, q, link, link + lead_extra, n_steps, 1_000_000)
    for a, b in zip(got, want, strict=True):
        np.testing.assert_array_equal(a, b)


@settings(max_examples=30, deadline=None)
@given(pitch=st.sampled_from([1.5, 1.7]), n=st.integers(1, 40), u=st.floats(0.0, 1.0), whole=st.booleans())
def test_the_chains_tail_is_the_placements(pitch, n, u, whole):
    f, paths, s_a, s_b = _turn(pitch, 2.86, 1.65, n)
    path = paths.path if whole else paths.outward
    s = s_a + u * (s_b - s_a)
    try:
        st_ = place_chain(path, f, [s], vectorised=True)
    except CoilpathError:
        assert ratios.chain_tail(path, f, s) is None  # off the path or the chain off its start: place_chain's error
        return
    assert ratios.chain_tail(path, f, s) == (float(st_.s[0, -1]), float(st_.speed[0, -1]))
