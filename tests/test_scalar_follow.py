"""coilpath._scalar_follow: a placement at one lead position is the numpy solver's, bit for bit."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coilpath import kinematics
from coilpath.errors import PlacementError
from coilpath.formation import Body, Formation
from coilpath.kinematics import place_chain
from coilpath.paths import CircularArc, CompositePath, LineSegment, inward_spiral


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
    # Several segments: the array solver throughout (joints).
    turn = [LineSegment((-10.0, 0.0), (0.0, 0.0)), CircularArc((0.0, 2.0), 2.0, -np.pi / 2, np.pi)]
    path = CompositePath(turn, s_start=-10.0)
    before = counted["scalar"]
    g = Formation([Body(1.4, 0.3, 0.2)] * 3)
    _same_rows(place_chain(path, g, [np.pi], vectorised=True), place_chain(path, g, [np.pi, np.pi], vectorised=True))
    assert counted["scalar"] == before


def test_the_default_maximum_speed_is_unchanged(counted):
    from coilpath.studies import max_lead_speed

    r = max_lead_speed(n_profile=0)
    assert counted["scalar"] > 500  # the traversal window's placements at one lead position
    assert (round(r.speed_mps, 6), round(r.peak_ratio, 6), r.handle) == (1.246266, 1.604793, 3)
