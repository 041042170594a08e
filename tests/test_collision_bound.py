"""Tests of coilpath.collision.bound: the proven upper bound against Monte Carlo, σ → 0, the margin, the far reach."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.stats import chi2

from coilpath import collision as C
from coilpath.collision import _bound_kernel
from coilpath.collision.bound import FAR_PROBABILITY, collision_probability_bound, far_reach
from coilpath.collision.probability import mc_interval
from coilpath.errors import InputError
from coilpath.formation import Body, Formation, bench_dragon
from coilpath.kinematics import simulate
from coilpath.studies.trajectory import default_spiral_path
from conftest import u_turn

# The property tests compare with the Monte Carlo's 99.99 % interval: with a 95 % one, a valid bound
# equal to the truth would fail one example in 40 by chance (seen at 409.6 s, σ = 4 mm: bound
# 0.4025, Monte Carlo 0.4255 of 2000 samples, 0.4004 ± 0.0015 of 100 000).
_LEVEL = 0.9999


def _chain(angle, gap, shift):
    """Three 2.2 m bodies folded back: body 2 beside body 0 at ``gap`` (m), moved by ``shift``, turned by ``angle``."""
    f = Formation([Body(2.2, 0.3, 0.275)] * 3)
    L = 1.65
    h0, h1 = np.array([0.0, 0.0]), np.array([L, 0.0])
    h3 = np.array([shift, 0.3 + gap])
    d = np.array([math.cos(angle), -math.sin(angle)]) * L
    h2 = h3 + d
    # body 1 joins h1 and h2: keep the chain a chain by placing h2 exactly a link from h1
    v = h2 - h1
    h2 = h1 + v / np.linalg.norm(v) * L
    return f, np.array([[h0, h1, h2, h2 + (h3 - h2) / np.linalg.norm(h3 - h2) * L]])


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    sigma=st.floats(0.004, 0.06),
    gap=st.floats(0.01, 0.12),
    shift=st.floats(-0.6, 0.6),
    angle=st.floats(-0.05, 0.05),
)
def test_bound_is_above_monte_carlo_on_random_folds(sigma, gap, shift, angle):
    f, xy = _chain(angle, gap, shift)
    b = collision_probability_bound(xy, f, sigma)
    p, _ = C.collision_probability_mc(xy, f, sigma, n_samples=4000, seed=11)
    lo, _ = mc_interval(p, 4000, level=_LEVEL)
    assert b.bound[0] >= lo[0], (b.bound[0], p[0], lo[0])
    assert 0.0 <= b.bound[0] <= 1.0


_SPIRAL = {}


def _near_contact_state():
    """The paper's spiral every 0.1 s from 400 s to just before the first contact (412.47 s), computed once."""
    if not _SPIRAL:
        f = bench_dragon()
        _SPIRAL["f"], _SPIRAL["st"] = f, simulate(default_spiral_path(f), f, np.arange(400.0, 412.45, 0.1))
    return _SPIRAL["f"], _SPIRAL["st"]


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(sigma=st.floats(0.003, 0.04), k=st.integers(0, 124))
def test_bound_is_above_monte_carlo_near_first_contact(sigma, k):
    """Hypothesis over σ and times on the paper's spiral just before the first contact."""
    f, states = _near_contact_state()
    one = states.at(k)
    b = collision_probability_bound(one, f, sigma)
    p, _ = C.collision_probability_mc(one, f, sigma, n_samples=2000, seed=k)
    lo, _ = mc_interval(p, 2000, level=_LEVEL)
    assert b.bound[0] >= lo[0], (float(one.t[0]), b.bound[0], p[0])


def test_bound_face_to_face_and_slid_along():
    """Parallel bodies 5 cm apart, body 2 stretched alongside all of body 0, or overlapping it by 0.59 m: how loose."""
    f, xy = u_turn(0.35, shift=2.0)  # body 2's handles 3.65 m apart: it runs beside body 0's whole side
    p, _ = C.collision_probability_mc(xy, f, 0.02, n_samples=20000, seed=1)
    lo, _ = mc_interval(p, 20000)
    b = collision_probability_bound(xy, f, 0.02).bound[0]
    # 0.0967 against 0.0848 (docs/validation.md)
    assert lo[0] <= b and round(b, 4) == 0.0967
    f, xy = u_turn(0.35)
    p, _ = C.collision_probability_mc(xy, f, 0.02, n_samples=20000, seed=1)
    lo, _ = mc_interval(p, 20000)
    b = collision_probability_bound(xy, f, 0.02).bound[0]
    # 0.2467 against 0.0606: the union counts body 0's far corner crossing the line of body 2's face
    # 1.6 m past the face's end (docs/validation.md, "How loose the bound is")
    assert lo[0] <= b and round(b, 4) == 0.2467


def test_bound_on_the_old_estimates_defect():
    """Three bodies in a line, 0 and 2 end to end 5 cm apart: body 2's corners lie on the lines of body 0's
    sides just past its end. The old estimate says 0.9998 at σ = 0.02 m (Monte Carlo 0.047); the bound 0.112."""
    f = Formation([Body(2.0, 0.3, 0.2), Body(0.85, 0.3, 0.2), Body(2.0, 0.3, 0.2)])
    xy = np.array([[[0.0, 0.0], [-1.6, 0.0], [-2.05, 0.0], [-3.65, 0.0]]])
    assert C.pair_separation(xy, f, [0], [2])[0, 0] == pytest.approx(0.05, abs=1e-12)
    for sigma, value in ((0.01, 0.00076), (0.02, 0.1117), (0.04, 0.5327)):
        p, _ = C.collision_probability_mc(xy, f, sigma, n_samples=20000, seed=1)
        lo, _ = mc_interval(p, 20000)
        b = collision_probability_bound(xy, f, sigma).bound[0]
        assert lo[0] <= b and round(b, 5 if sigma == 0.01 else 4) == value
    assert C.collision_probability(xy, f, 0.02)[0][0] > 0.99  # the estimate's defect, kept for the record


@pytest.mark.parametrize("gap_y", [0.25, 0.30, 0.3001, 0.31, 0.5])
def test_bound_recovers_exact_contact_as_sigma_goes_to_zero(gap_y):
    f, xy = u_turn(gap_y)
    sep = C.pair_separation(xy, f, [0], [2])[0, 0]
    exact = 1.0 if sep <= 0 else 0.0
    assert collision_probability_bound(xy, f, 0.0).bound[0] == exact
    small = collision_probability_bound(xy, f, 1e-6).bound[0]
    if sep > 1e-4:
        assert small < 1e-9
    elif sep < 0:
        assert small == 1.0


@pytest.mark.parametrize("margin", [0.0, 0.03, 0.0499, 0.0501, 0.2])
def test_margin_at_sigma_zero_is_the_clearance_test(margin):
    """Face to face at 5 cm: the grown bodies' SAT separation is 0.05 − margin exactly (parallel faces)."""
    f, xy = u_turn(0.35)
    sep = C.pair_separation(xy, f, [0], [2])[0, 0]
    expected = 1.0 if sep <= margin else 0.0
    assert collision_probability_bound(xy, f, 0.0, margin=margin).bound[0] == expected
    pm, _ = C.collision_probability_mc(xy, f, 0.0, margin=margin, n_samples=20, pairs=[(0, 2)])
    assert pm[0] == expected


def test_margin_raises_the_bound_and_the_monte_carlo():
    f, xy = u_turn(0.40)
    b0, b1 = (collision_probability_bound(xy, f, 0.02, margin=m).bound[0] for m in (0.0, 0.05))
    p1, _ = C.collision_probability_mc(xy, f, 0.02, margin=0.05, n_samples=10000, seed=2)
    p0, _ = C.collision_probability_mc(xy, f, 0.02, n_samples=10000, seed=2)
    assert b1 > b0 and p1[0] > p0[0]
    assert b1 >= mc_interval(p1, 10000)[0][0]


def test_far_reach_neglects_at_most_its_share():
    L = bench_dragon().links
    e, h = bench_dragon().holes, 0.5 * bench_dragon().widths
    kappa = np.sqrt(e * e + h * h)
    for sigma in (0.01, 0.05, 0.1):
        r_b = min(0.5 * L.min(), 2.0 * sigma * math.sqrt(math.log(1e16)))
        reach, far = far_reach(L, kappa, sigma, r_b)
        c = 0.5 + np.arcsin(r_b / L) * kappa / r_b
        s2 = 0.5 + 2.0 * c * c
        independent = chi2.sf(reach**2 / (4 * sigma**2 * s2), 4).sum()  # scipy's χ²₄ tail
        assert far == pytest.approx(independent, rel=1e-9)
        assert far <= FAR_PROBABILITY
        # and the reach is the smallest that does so (to the bisection's resolution): 1 % less is not enough
        assert chi2.sf((0.99 * reach) ** 2 / (4 * sigma**2 * s2.max()), 4) * L.size > FAR_PROBABILITY


def test_bound_rejects_bad_input():
    f, xy = u_turn(0.32)
    with pytest.raises(InputError, match="sigma"):
        collision_probability_bound(xy, f, -0.01)
    with pytest.raises(InputError, match="margin"):
        collision_probability_bound(xy, f, 0.01, margin=-1e-3)
    with pytest.raises(InputError, match="margin"):
        C.collision_probability_mc(xy, f, 0.01, margin=float("nan"))
    with pytest.raises(InputError, match="margin"):
        C.collision_probability_mc(xy, f, 0.01, margin=0.1, method="pointset")


@pytest.mark.skipif(not _bound_kernel.AVAILABLE, reason="numba is not installed")
def test_compiled_upper_sums_equal_the_numpy_ones(monkeypatch):
    # Only the speed differs: the bound of the near-contact fold and of a stretch of the spiral, to rounding.
    import coilpath.collision.bound as B

    f, state = _chain(0.02, 0.04, 0.1)
    near_f, near = _near_contact_state()
    cases = [(state, f, 0.03), (near.at(slice(0, 125, 6)), near_f, 0.02), (near.at(slice(0, 125, 6)), near_f, 0.05)]
    compiled = [collision_probability_bound(s, ff, sg).bound for s, ff, sg in cases]
    monkeypatch.setattr(B, "_FORCE_NUMPY", True)
    refs = [collision_probability_bound(s, ff, sg).bound for s, ff, sg in cases]
    for got, ref in zip(compiled, refs, strict=True):
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=0.0)
    assert max(r.max() for r in refs) > 1e-3  # cases where the refined sums matter


@pytest.mark.skipif(not _bound_kernel.AVAILABLE, reason="numba is not installed")
def test_compiled_bound_equals_the_numpy_one_on_the_default_turn(monkeypatch):
    # The compiled features, per-pair sums and their early stop (a pair's sum stops once past its cheap bound)
    # change only the speed: the bound, its pair and that pair's term at the published peaks (σ = 0.05 m at
    # 99.7 s, 0.1 m at 21.3 s: docs/validation.md), with a margin, against the numpy code, to rounding.
    import coilpath.collision.bound as B
    from coilpath.studies import turn_motion

    late, early = (turn_motion(t_start=t, t_end=t + 0.3, dt=0.1) for t in (99.5, 21.1))
    cases = [(late, 0.05, 0.0), (late, 0.05, 0.02), (early, 0.1, 0.0), (early, 0.03, 0.01)]
    compiled = [collision_probability_bound(tm.state, tm.formation, sg, margin=mg) for tm, sg, mg in cases]
    monkeypatch.setattr(B, "_FORCE_NUMPY", True)
    refs = [collision_probability_bound(tm.state, tm.formation, sg, margin=mg) for tm, sg, mg in cases]
    for got, ref in zip(compiled, refs, strict=True):
        np.testing.assert_allclose(got.bound, ref.bound, rtol=1e-12, atol=0.0)
        np.testing.assert_allclose(got.pair_bound, ref.pair_bound, rtol=1e-12, atol=0.0)
        np.testing.assert_array_equal(got.pair, ref.pair)
    assert f"{compiled[0].bound.max():.2e}" == "2.88e-04"  # docs/validation.md's peak at 99.7 s
    assert compiled[2].bound.max() == 1.0  # and 1 at σ = 0.1 m


def _test_grids():
    """Three tiers of upper-sum grids made here from scipy.stats (independent of the module's own)."""

    def grid(v, s):
        v, s = np.asarray(v, dtype=float), np.asarray(s, dtype=float)
        # P(|v| in a cell) of a standard normal v, through |v|² ~ χ²₁; the mass beyond both grids.
        tail = chi2.sf(v[-1] ** 2, 1) + chi2.sf(s[-1], 3)
        return v, s, np.diff(chi2.cdf(v * v, 1)), np.diff(chi2.cdf(s, 3)), tail

    return (
        grid([0, 0.5, 1, 2, 3, 5, 10], [0, 1, 2, 4, 8, 16, 40, 110]),
        grid([0, 2, 5, 10], [0, 5, 20, 110]),
        grid([0, 10], [0, 110]),
    )


@settings(max_examples=30, deadline=None)
@given(
    g0=st.lists(st.floats(-0.05, 1.0), min_size=4, max_size=4),
    gamma=st.lists(st.floats(0.0, 2.0), min_size=4, max_size=4),
    c=st.lists(st.floats(0.0, 3.0), min_size=4, max_size=4),
    sigma=st.floats(0.005, 0.2),
    cheap=st.floats(0.0, 1.0),
)
@pytest.mark.skipif(not _bound_kernel.AVAILABLE, reason="numba is not installed")
def test_pair_sums_stop_early_only_above_the_cheap_bound(g0, gamma, c, sigma, cheap):
    # min(cheap, pair sum) is what the bound keeps: equal with and without the early stop, and a stopped
    # sum is above the cheap bound (it only ever skips cells that add >= 0).
    grids = _test_grids()
    g0, gamma, c = (np.array([x]) for x in (g0, gamma, c))
    z = g0 / (sigma * np.sqrt(1.0 + 2.0 * gamma * gamma))
    tier = (z >= 6.0).astype(int) + (z >= 10.0)
    full = sum(
        _bound_kernel.upper_sum(g0[:, k], gamma[:, k], c[:, k], sigma, 0.5, grids[tier[0, k]])[0] for k in range(4)
    )
    packed = _bound_kernel.pack_grids(grids)
    got = _bound_kernel.pair_sums(g0, gamma, c, z, np.array([cheap]), sigma, 0.5, 6.0, 10.0, packed)[0]
    unstopped = _bound_kernel.pair_sums(g0, gamma, c, z, np.array([np.inf]), sigma, 0.5, 6.0, 10.0, packed)[0]
    assert unstopped == pytest.approx(full, rel=1e-14, abs=0.0)
    assert min(cheap, got) == pytest.approx(min(cheap, full), rel=1e-14, abs=0.0)
    if got != unstopped:
        assert got > cheap


@settings(max_examples=300, deadline=None)
@given(z1=st.floats(-40.0, 12.0), gap=st.floats(0.0, 60.0))
def test_skipped_far_root_terms_change_no_bit(z1, gap):
    # The upper sums skip Φ(−z₂) where it is certainly below half an ulp of Φ(z₁) (z₂ >= z₁ there):
    # wherever that is claimed, adding it (scipy's ndtr, independent of the kernel's erfc) changes nothing.
    from scipy.special import ndtr

    z2 = max(z1, 0.0) + gap
    if _bound_kernel._below_half_ulp(z1, z2):
        p = ndtr(z1)
        assert p + ndtr(-z2) == p
        assert ndtr(-z2) < p * 2.0**-54
