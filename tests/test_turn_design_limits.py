"""Tests for the probability- and limit-constrained designer: coilpath.turn.design.limits, .envelope, constraints.

The exact peaks are checked against finite differences of the handle positions (a
different computation from the speed-ratio derivatives of coilpath.motion), the
probability bound against a Monte Carlo with its own seed, and the GA's winner under
σ = 0.05 m, p_max = 1e-3 and a 1 m/s² lateral limit against both.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coilpath.collision.probability import collision_probability_mc, mc_interval
from coilpath.errors import InputError
from coilpath.formation import Formation, bench_dragon
from coilpath.turn.design import DesignConstraints, design_turnaround, fast_evaluate, make_context, verify_design
from coilpath.turn.design.genes import s_curve_design
from coilpath.turn.design.limits import limit_scan
from coilpath.turn.traversal import place_on_turn, traversal

HEAD = Formation(bench_dragon().bodies[:14])


def _fd_peaks(paths, formation, s_lead, v, h=1e-3):
    """Lateral, tangential accelerations (m/s², per handle) and yaw rates (rad/s, per body) from positions alone.

    Central differences in time of the handle positions at constant lead speed ``v``
    (lead at ``s ± h``, ``s ± 2h``): velocity and acceleration, then the acceleration's
    components along and across the velocity; the yaw rate from the bodies' axis angles.
    """
    s = np.asarray(s_lead, dtype=float)
    offsets = np.array([-2.0, -1.0, 0.0, 1.0, 2.0]) * h
    xy = np.stack([place_on_turn(paths, formation, s + o).xy for o in offsets])  # (5, T, H, 2)
    dt = h / v
    vel = (xy[3] - xy[1]) / (2 * dt)
    acc = (xy[3] - 2 * xy[2] + xy[1]) / dt**2
    speed = np.linalg.norm(vel, axis=-1)
    tangential = (acc * vel).sum(-1) / speed
    lateral = np.abs(acc[..., 0] * vel[..., 1] - acc[..., 1] * vel[..., 0]) / speed
    d = xy[:, :, :-1] - xy[:, :, 1:]
    phi = np.unwrap(np.arctan2(d[..., 1], d[..., 0]), axis=0)
    yaw = np.abs(phi[3] - phi[1]) / (2 * dt)
    return lateral, tangential, yaw


@pytest.fixture(scope="module")
def head_scan():
    paths, s_a, s_b = traversal(s_curve_design(), HEAD, 5.0)
    agility, _ = limit_scan(paths, HEAD, s_a, s_b, step=0.2)
    return paths, s_a, s_b, agility


def _fd_at_peak(paths, formation, s_peak, v, which, agent):
    """The finite-difference value of one agent next to a peak, the larger of its two sides.

    A peak may sit where a handle crosses a joint (the curvature jumps, and with it the
    tangential and lateral accelerations): differences across the jump would average its
    two sides, so each side is differenced on its own, 2e-4 m of lead travel away.
    """
    vals = [_fd_peaks(paths, formation, [s_peak + side * 2e-4], v, h=2e-5)[which][0, agent] for side in (-1, 1)]
    return max(abs(x) for x in vals)


def test_exact_peaks_equal_finite_differences_of_positions(head_scan):
    paths, s_a, s_b, a = head_scan
    v = 1.3
    # At each reported peak, the reported agent's value (relative 2e-3: 2e-4 m from the peak's lead position).
    assert _fd_at_peak(paths, HEAD, a.lateral_lead_s, v, 0, a.lateral_handle) == pytest.approx(
        a.lateral * v * v, rel=2e-3
    )
    assert _fd_at_peak(paths, HEAD, a.tangential_lead_s, v, 1, a.tangential_handle) == pytest.approx(
        a.tangential * v * v, rel=2e-3
    )
    assert _fd_at_peak(paths, HEAD, a.yaw_lead_s, v, 2, a.yaw_body) == pytest.approx(a.yaw * v, rel=2e-3)
    # And nowhere on a scan of the traversal is an agent above the reported peaks.
    grid = np.arange(s_a + 0.05, s_b, 0.3)
    lat, tan, yaw = _fd_peaks(paths, HEAD, grid, v)
    assert lat.max() <= a.lateral * v * v * (1 + 1e-4)
    assert np.abs(tan).max() <= a.tangential * v * v * (1 + 1e-4)
    assert yaw.max() <= a.yaw * v * (1 + 1e-4)


def test_min_path_radius_is_the_s_curves_small_arc(head_scan):
    # The S-curve's arcs are 3.005418 and 1.502709 m (the reference of docs/validation.md); the spirals at
    # its ends curve less (radius of curvature > 4.4 m at R' = 4.5 m).
    assert head_scan[3].min_path_radius == pytest.approx(1.502709, abs=1e-6)


def test_fast_model_agrees_with_the_exact_peaks_on_the_s_curve():
    c = DesignConstraints(max_lateral_accel=1.0, max_yaw_rate=2.0)
    f = Formation(bench_dragon().bodies[:40])
    fe = fast_evaluate(s_curve_design(), make_context(f, constraints=c))
    exact = verify_design(s_curve_design(), f, constraints=c, scan_step=0.5)
    assert fe.lateral == pytest.approx(exact.agility.lateral, rel=2e-3)
    assert fe.yaw == pytest.approx(exact.agility.yaw, rel=2e-3)
    assert fe.min_path_radius == pytest.approx(exact.agility.min_path_radius, rel=1e-12)
    # Limits set the admissible speed: √(1/λ) for the lateral one (0.787 m/s < 2/ρ = 1.246 m/s).
    assert exact.limiting == "max_lateral_accel"
    assert exact.admissible_speed == pytest.approx(math.sqrt(1.0 / exact.agility.lateral), rel=1e-12)
    assert not exact.feasible  # the S-curve cannot take the 1 m/s lead speed under a 1 m/s² lateral limit


def test_admissible_speed_is_the_smallest_cap():
    c = DesignConstraints(speed_limit=2.0, max_lateral_accel=1.0, max_accel=0.5, max_yaw_rate=0.3)
    v, lim = c.admissible_speed(1.6, lateral=0.5, tangential=2.0, yaw=0.2)
    assert (v, lim) == (pytest.approx(0.5), "max_accel")  # caps: 1.25, 1.414, 0.5, 1.5
    assert DesignConstraints().admissible_speed(math.inf) == (0.0, "speed_limit")


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"sigma": -0.1, "p_max": 0.1}, "sigma"),
        ({"sigma": 0.05}, "p_max"),
        ({"sigma": 0.05, "p_max": 1.0}, "p_max"),
        ({"max_lateral_accel": 0.0}, "max_lateral_accel"),
        ({"max_accel": -1.0}, "max_accel"),
        ({"max_yaw_rate": math.nan}, "max_yaw_rate"),
        ({"min_turn_radius": 0.0}, "min_turn_radius"),
        ({"sigma": 0.05, "p_max": 0.1, "clearance_margin": -0.1}, "clearance_margin"),
    ],
)
def test_bad_constraints_name_their_field(kwargs, field):
    with pytest.raises(InputError) as e:
        DesignConstraints(**kwargs)
    assert e.value.field == field


def test_limits_off_leave_the_fast_evaluation_unchanged():
    from coilpath.turn.design import evaluate_chunk
    from coilpath.turn.design.operators import initial_population

    X = initial_population(6, seed=2)
    a, b = evaluate_chunk(X, make_context()), evaluate_chunk(X, make_context(constraints=DesignConstraints()))
    assert np.array_equal(a.G, b.G) and np.array_equal(a.F, b.F)
    assert np.all(a.G[:, 4:] == 0.0)


@settings(max_examples=6, deadline=None)
@given(st.floats(0.02, 0.08), st.floats(0.0, 1.0))
def test_sampled_probability_bound_is_above_the_monte_carlo(sigma, where):
    # At any instant of the head's traversal, the bound the designer uses is >= the Monte Carlo within its CI.
    from coilpath.collision.bound import collision_probability_bound

    paths, s_a, s_b = traversal(s_curve_design(), HEAD, 5.0)
    state = place_on_turn(paths, HEAD, [s_a + where * (s_b - s_a)])
    bound = collision_probability_bound(state, HEAD, sigma).bound[0]
    p, _ = collision_probability_mc(state, HEAD, sigma, n_samples=2000, seed=3)
    lo, _ = mc_interval(p, 2000)
    assert lo[0] <= bound


@pytest.fixture(scope="module")
def constrained():
    # σ = 0.05 m, p_max = 1e-3, 1 m/s² lateral limit, on a 30-body head of the echelon at a small budget.
    f = Formation(bench_dragon().bodies[:30])
    c = DesignConstraints(sigma=0.05, p_max=1e-3, max_lateral_accel=1.0)
    r = design_turnaround(f, constraints=c, population=10, generations=2, n_verify=1, scan_step=0.2)
    return f, c, r


def test_constrained_winner_is_under_p_max_by_the_bound_and_the_monte_carlo(constrained):
    f, c, r = constrained
    best = r.best
    assert best.feasible
    p = best.probability
    assert p.peak_bound <= c.p_max
    # The peak instant again, by an independent Monte Carlo (another seed, more samples).
    paths, _, _ = traversal(best.design, f, 5.0)
    state = place_on_turn(paths, f, [p.at_lead_s])
    mc, _ = collision_probability_mc(state, f, c.sigma, n_samples=20_000, seed=11)
    lo, hi = mc_interval(mc, 20_000)
    assert lo[0] <= p.peak_bound  # the bound holds at the peak
    assert p.mc_ci95[0] <= hi[0] and lo[0] <= p.mc_ci95[1]  # the two Monte Carlo intervals overlap
    summary = r.summary()["best"]["collision_probability"]
    assert summary["peak_bound"] == p.peak_bound and summary["sigma_m"] == 0.05


def test_constrained_winner_is_within_the_lateral_limit_by_finite_differences(constrained):
    f, c, r = constrained
    best = r.best
    v = best.admissible_speed
    assert best.agility.lateral * v * v <= c.max_lateral_accel * (1 + 1e-12)
    assert v >= c.lead_speed
    paths, s_a, s_b = traversal(best.design, f, 5.0)
    grid = np.concatenate((np.arange(s_a + 0.05, s_b, 0.25), [best.agility.lateral_lead_s]))
    lat, _, _ = _fd_peaks(paths, f, grid, v)
    assert lat.max() <= c.max_lateral_accel * (1 + 1e-4)
    at_peak = _fd_at_peak(paths, f, best.agility.lateral_lead_s, v, 0, best.agility.lateral_handle)
    assert at_peak == pytest.approx(best.agility.lateral * v * v, rel=2e-3)
    agility = r.summary()["best"]["agility"]
    assert agility["peak_lateral_accel"] == pytest.approx(best.agility.lateral * v * v, rel=1e-12)
    assert r.summary()["baseline_s_curve"]["agility"]["limiting"] == "max_lateral_accel"
