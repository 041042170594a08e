"""Tests of coilpath.studies.probability: the peak collision probability near the first contact."""

from __future__ import annotations

import numpy as np
import pytest

from coilpath.errors import InputError
from coilpath.formation import bench_dragon
from coilpath.kinematics import simulate
from coilpath.studies.probability import collision_probability_peak
from coilpath.studies.trajectory import default_spiral_path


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
