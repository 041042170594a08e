"""Tests of coilpath.collision.probability: the closed-form estimate against Monte Carlo, sigma = 0, the interval."""

from __future__ import annotations

import itertools

import pytest
from scipy.stats import binomtest

from coilpath import collision as C
from coilpath.collision.probability import mc_interval
from coilpath.errors import InputError
from conftest import u_turn


@pytest.mark.parametrize("gap_y", [0.25, 0.30, 0.31, 0.5])
def test_sigma_zero_recovers_exact_test(gap_y):
    f, xy = u_turn(gap_y)
    sep = C.pair_separation(xy, f, [0], [2])[0, 0]
    expected = 1.0 if sep <= 0 else 0.0
    p, _ = C.collision_probability(xy, f, 0.0, pairs=[(0, 2)])
    assert p[0] == expected
    pm, se = C.collision_probability_mc(xy, f, 0.0, pairs=[(0, 2)], n_samples=50)
    assert pm[0] == expected and se[0] == 0.0


@pytest.mark.parametrize("gap_y,sigma", [(0.32, 0.01), (0.33, 0.01), (0.35, 0.02), (0.305, 0.005)])
def test_closed_form_agrees_with_monte_carlo_face_to_face(gap_y, sigma):
    f, xy = u_turn(gap_y)
    p_cf, pair = C.collision_probability(xy, f, sigma)
    p_mc, se = C.collision_probability_mc(xy, f, sigma, n_samples=20000, seed=1)
    assert tuple(pair[0]) == (0, 2)
    assert 0.01 < p_mc[0] < 0.99
    assert abs(p_cf[0] - p_mc[0]) <= 4 * se[0] + 0.01


def test_monte_carlo_is_reproducible_and_seed_dependent():
    f, xy = u_turn(0.32)
    a = C.collision_probability_mc(xy, f, 0.01, n_samples=3000, seed=7)
    b = C.collision_probability_mc(xy, f, 0.01, n_samples=3000, seed=7)
    c = C.collision_probability_mc(xy, f, 0.01, n_samples=3000, seed=8)
    assert a[0][0] == b[0][0]
    assert a[0][0] != c[0][0]
    ps = C.collision_probability_mc(xy, f, 0.01, n_samples=300, seed=7, method="pointset", density=40.0)
    assert abs(ps[0][0] - a[0][0]) < 0.15


def test_probability_rejects_negative_sigma():
    f, xy = u_turn(0.32)
    with pytest.raises(InputError, match="sigma"):
        C.collision_probability(xy, f, -0.01)
    with pytest.raises(InputError, match="sigma"):
        C.collision_probability_mc(xy, f, -1e-9)
    with pytest.raises(InputError, match="n_samples"):
        C.collision_probability_mc(xy, f, 0.01, n_samples=0)


def test_probability_decreases_with_gap():
    ps = [C.collision_probability(u_turn(g)[1], u_turn(g)[0], 0.01)[0][0] for g in (0.30, 0.31, 0.32, 0.34, 0.4)]
    assert ps[0] >= 0.5
    assert all(b <= a for a, b in itertools.pairwise(ps))
    assert ps[-1] < 1e-9


# --- the proven upper bound (coilpath.collision.bound) ---------------------------------------


def test_mc_interval_is_clopper_pearson():
    for k, n in ((0, 100), (3, 100), (50, 100), (100, 100), (7, 10000)):
        lo, hi = mc_interval(k / n, n)
        ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="exact")
        assert float(lo) == pytest.approx(ci.low, abs=1e-12) and float(hi) == pytest.approx(ci.high, abs=1e-12)
    with pytest.raises(InputError, match="level"):
        mc_interval(0.5, 10, level=1.0)
