"""Tests for coilpath.studies.turn: the S-curve geometry and the motion through the turn."""

import numpy as np
import pytest

from coilpath.errors import InputError
from coilpath.kinematics import place_chain
from coilpath.studies.turn import turn_motion, turnaround_geometry


@pytest.fixture(scope="module")
def motion():
    return turn_motion()


def test_geometry_summary():
    g = turnaround_geometry().summary()
    assert {"length_m", "radii_m", "entry_m", "exit_m", "join_m", "centres_m", "sweeps_rad"} <= set(g)
    assert round(g["length_m"], 6) == 13.621245
    assert [round(r, 6) for r in g["radii_m"]] == [3.005418, 1.502709]
    assert [round(v, 6) for v in g["entry_m"]] == [-2.711856, -3.591078]
    assert [round(v, 6) for v in g["exit_m"]] == [2.711856, 3.591078]
    assert len(g["centres_m"]) == 2 and len(g["join_m"]) == 2


def test_motion_table_shape_and_times(motion):
    st = motion.state
    assert st.xy.shape == (201, 224, 2) and st.speed.shape == (201, 224)
    np.testing.assert_array_equal(st.t, np.arange(-100.0, 101.0))
    np.testing.assert_allclose(st.xy[100, 0], motion.turn.entry, atol=1e-12)  # t = 0 at the entry
    np.testing.assert_allclose(st.s[:, 0], st.t, atol=1e-12)
    assert np.all(st.speed[:, 0] == 1.0)


def test_motion_four_situations(motion):
    lead = motion.state.segment[:, 0]
    t = motion.state.t
    turn = motion.turn
    assert np.all(lead[t < 0] == 0)
    assert np.all(lead[(t >= 0) & (t < turn.s_join)] == 1)
    assert np.all(lead[(t >= turn.s_join) & (t < turn.s_exit)] == 2)
    assert np.all(lead[t >= turn.s_exit] == 3)


def test_motion_matches_plain_placement(motion):
    # The split placement (front on the whole path, rear on the in-spiral alone) is exact.
    ref = place_chain(motion.path, motion.formation, motion.state.t)
    np.testing.assert_allclose(motion.state.xy, ref.xy, rtol=0, atol=1e-12)
    np.testing.assert_allclose(motion.state.speed, ref.speed, rtol=0, atol=1e-12)
    np.testing.assert_allclose(motion.state.s, ref.s, rtol=0, atol=1e-11)


def test_motion_chain_invariants(motion):
    st, f = motion.state, motion.formation
    chords = np.linalg.norm(st.xy[:, :-1] - st.xy[:, 1:], axis=-1)
    np.testing.assert_allclose(chords, np.broadcast_to(f.links, chords.shape), rtol=0, atol=1e-10)
    np.testing.assert_allclose(st.xy, motion.path.point(st.s), rtol=0, atol=1e-10)
    t = np.array([0.5, 5.0, 9.3, 14.0, 30.0, 77.7])  # includes links across every joint
    h = 1e-6
    fwd = place_chain(motion.path, f, t + h).xy
    bwd = place_chain(motion.path, f, t - h).xy
    fd = np.linalg.norm((fwd - bwd) / (2 * h), axis=-1)
    np.testing.assert_allclose(place_chain(motion.path, f, t).speed, fd, rtol=0, atol=1e-6)


def test_motion_speed_scales(motion):
    fast = turn_motion(lead_speed=1.5, t_start=-10, t_end=10)
    # at 1.5 m/s, t = 2 s puts the lead where 1 m/s puts it at t = 3 s
    np.testing.assert_allclose(fast.state.xy[12], motion.state.xy[103], atol=1e-12)
    np.testing.assert_allclose(fast.state.speed[12], 1.5 * motion.state.speed[103], atol=1e-12)
    assert motion.summary()["handles"] == 224


@pytest.mark.parametrize(
    ("fn", "kwargs", "field"),
    [
        (turn_motion, {"turn": turnaround_geometry(turn_radius=3.0)}, "turn_radius"),  # the link does not fit
        (turn_motion, {"turn": turnaround_geometry(entry_radius=3.0)}, "entry_radius"),
        (turn_motion, {"turn": (1.7, 4.5, 2.0)}, "turn"),
        (turn_motion, {"lead_speed": 0.0}, "lead_speed"),
        (turnaround_geometry, {"entry_radius": 4.6}, "entry_radius"),
        (turnaround_geometry, {"entry_radius": 0.0}, "entry_radius"),
        (turnaround_geometry, {"ratio": -1.0}, "ratio"),
        (turnaround_geometry, {"pitch": 0.0}, "pitch"),
    ],
)
def test_bad_inputs(fn, kwargs, field):
    with pytest.raises(InputError) as err:
        fn(**kwargs)
    assert err.value.field == field
