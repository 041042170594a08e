"""Tests of coilpath.studies.first_contact: the reference contact, its verification, no contact, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coilpath.collision import clearance
from coilpath.errors import InputError
from coilpath.formation import bench_dragon
from coilpath.kinematics import simulate
from coilpath.studies.first_contact import first_contact
from coilpath.studies.trajectory import default_spiral_path


@pytest.fixture(scope="module")
def fc():
    return first_contact()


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
