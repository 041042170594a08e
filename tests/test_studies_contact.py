"""Tests of the contact studies: first contact, minimum pitch, peak collision probability."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coilpath.collision import clearance
from coilpath.errors import CoilpathError, InputError
from coilpath.formation import bench_dragon
from coilpath.kinematics import simulate
from coilpath.studies.contact import (
    collision_probability_peak,
    first_contact,
    min_pitch,
    time_to_radius,
)
from coilpath.studies.trajectory import default_spiral_path

THETA0 = 32 * math.pi


@pytest.fixture(scope="module")
def fc():
    return first_contact()


@pytest.fixture(scope="module")
def mp():
    return min_pitch()


def test_first_contact_reference(fc):
    assert fc.found and fc.verified
    assert fc.time_s == pytest.approx(412.473838, abs=1e-6)
    assert fc.bodies == (0, 8)  # body 0 is the lead (the contest's 龙头 and its 8th 龙身 body)
    assert fc.lead_xy_m[0] == pytest.approx(1.209931, abs=5e-7)
    assert fc.lead_xy_m[1] == pytest.approx(1.942784, abs=5e-7)
    # The reported angle is the spiral angle θ: the lead sits at bθ(cos θ, sin θ).
    b = 0.55 / (2 * math.pi)
    th = fc.lead_polar_angle_rad
    assert b * th * math.cos(th) == pytest.approx(fc.lead_xy_m[0], abs=1e-9)
    assert b * th * math.sin(th) == pytest.approx(fc.lead_xy_m[1], abs=1e-9)
    assert fc.lead_polar_angle_wrapped_rad == pytest.approx(th % (2 * math.pi), abs=1e-12)
    assert fc.state.xy.shape == (1, 224, 2) and fc.state.speed.shape == (1, 224)
    assert fc.state.t[0] == fc.time_s
    s = fc.summary()
    assert set(s) == {"time_s", "bodies", "lead_polar_angle_rad", "lead_xy_m"}
    assert s["bodies"] == [0, 8]


def test_first_contact_is_a_crossing_of_the_whole_formation(fc):
    f = bench_dragon()
    path = default_spiral_path(f)
    t = fc.time_s + np.array([-1e-6, 1e-6])
    cl = clearance(simulate(path, f, t), f)
    assert cl.value[0] > 0 >= cl.value[1]
    assert tuple(cl.pair[1]) == (0, 8)
    # Clear everywhere before, on a fine independent grid near the end.
    tt = np.arange(380.0, fc.time_s - 1e-4, 0.01)
    assert clearance(simulate(path, f, tt), f, horizon=0.05).value.min() > 0


def test_no_contact_in_window_is_a_result():
    r = first_contact(t_max=100.0)
    assert not r.found and r.time_s is None and r.bodies is None and r.state is None
    assert r.summary() == {"time_s": None, "bodies": None, "lead_polar_angle_rad": None, "lead_xy_m": None}
    assert r.t_window_s == (0.0, 100.0)


def test_first_contact_bad_input():
    with pytest.raises(InputError, match="pitch"):
        first_contact(pitch=0.0)
    with pytest.raises(InputError, match="lead_speed"):
        first_contact(lead_speed=-1.0)
    with pytest.raises(InputError, match="t_max"):
        first_contact(t_max=0.0)


def test_min_pitch_reference(mp):
    assert mp.pitch_m == pytest.approx(0.450337, abs=2e-6)
    assert mp.turn_radius_m == 4.5
    assert 0 < mp.pitch_m - mp.infeasible_pitch_m <= 1e-6
    assert mp.summary() == {"pitch_m": mp.pitch_m, "turn_radius_m": 4.5}
    assert mp.scan_pitch_m.shape == mp.scan_margin_m.shape == mp.scan_feasible.shape
    assert not mp.scan_feasible[0] and mp.scan_feasible[-1]


def test_min_pitch_way_in_definition(mp):
    """ "On the way in" = from the start (θ = 32π) until the lead's radius is R, both ends included."""
    p_ok, p_bad = mp.pitch_m + 1e-6, mp.pitch_m - 1e-6
    t_ok = time_to_radius(p_ok, THETA0, 4.5)
    t_bad = time_to_radius(p_bad, THETA0, 4.5)
    # The lead is exactly on the circle at the end of the window.
    path = default_spiral_path(bench_dragon(), p_ok)
    assert np.hypot(*path.point(t_ok)) == pytest.approx(4.5, abs=1e-9)
    ok = first_contact(pitch=p_ok, t_max=t_ok)
    assert not ok.found
    bad = first_contact(pitch=p_bad, t_max=t_bad)
    assert bad.found and bad.time_s < t_bad
    # The binding contact is a short window well before the lead reaches the circle:
    # checking only the final position would give a smaller pitch.
    assert t_bad - bad.time_s > 1.0
    assert mp.contact_bodies == bad.bodies


def test_min_pitch_bad_inputs():
    with pytest.raises(InputError, match="turn_radius"):
        min_pitch(turn_radius=0.0)
    with pytest.raises(InputError, match="turn_radius"):
        min_pitch(turn_radius=-1.0)
    with pytest.raises(InputError, match="turn_radius"):
        min_pitch(turn_radius=9.0)  # beyond the start radius 16·0.55 = 8.8 m
    with pytest.raises(InputError, match="pitch_lo"):
        min_pitch(turn_radius=6.0)  # inside the start at pitch_hi but not at pitch_lo = 0.35
    with pytest.raises(InputError, match="pitch range is empty"):
        min_pitch(pitch_lo=0.5, pitch_hi=0.5)
    with pytest.raises(InputError, match="pitch_hi"):
        min_pitch(pitch_lo=0.5, pitch_hi=0.4)
    with pytest.raises(InputError, match="tol"):
        min_pitch(tol=0.0)


def test_min_pitch_never_feasible_range():
    with pytest.raises(CoilpathError, match="no pitch"):
        min_pitch(pitch_lo=0.30, pitch_hi=0.40, n_scan=3)


def test_collision_probability_peak_near_contact():
    f = bench_dragon()
    path = default_spiral_path(f)
    t = np.linspace(400.0, 412.4, 125)
    st = simulate(path, f, t)
    res = collision_probability_peak(st, f, 0.005, n_samples=4000, seed=3)
    assert res.probability.shape == (125,)
    k = int(np.argmax(res.probability))
    assert res.peak_index == k and res.peak_time_s == t[k]
    assert res.peak_pair[0] == 0  # the lead's corner
    assert 0.0 < res.peak_probability <= 1.0
    assert abs(res.mc_probability - res.peak_probability) <= 4 * res.mc_stderr + 0.05
    again = collision_probability_peak(st, f, 0.005, n_samples=4000, seed=3)
    assert again.mc_probability == res.mc_probability
    zero = collision_probability_peak(st, f, 0.0, n_samples=10)
    assert zero.peak_probability == 0.0 and zero.mc_probability == 0.0
    with pytest.raises(InputError, match="sigma"):
        collision_probability_peak(st, f, -0.1)
