"""Tests for coilpath.turn.design.verify: the exact evaluation of designs on the traversal engine."""

import numpy as np
import pytest

from coilpath.errors import InputError
from coilpath.formation import Formation, bench_dragon
from coilpath.kinematics import place_chain
from coilpath.studies import max_lead_speed, turn_clearance
from coilpath.turn.design.constraints import DesignConstraints
from coilpath.turn.design.genes import decode, s_curve_design, s_curve_genes
from coilpath.turn.design.verify import verify_design

R = 4.5
REF_LENGTH = 13.621245
REF_SPEED = 1.246266
REF_PEAK = 1.604793
REF_CLEARANCE = 0.279043


@pytest.fixture(scope="module")
def s_exact():
    return verify_design(s_curve_design())


def test_baseline_exact_equals_references(s_exact):
    assert s_exact.length == pytest.approx(REF_LENGTH, abs=1e-6)
    assert s_exact.admissible_speed == pytest.approx(REF_SPEED, abs=1e-6)
    assert s_exact.peak_ratio == pytest.approx(REF_PEAK, abs=1e-6)
    assert s_exact.peak_handle == 3
    assert s_exact.min_clearance == pytest.approx(REF_CLEARANCE, abs=1e-6)
    assert s_exact.clearance_pair == (0, 16)
    assert s_exact.feasible


def test_verification_is_what_the_studies_find():
    # One engine: the decoded S-curve (six arcs on the two circles) verified and the S-curve studied.
    f = Formation(bench_dragon().bodies[:40])
    e = verify_design(s_curve_design(), f, scan_step=0.5)
    ms, tc = max_lead_speed(f, n_profile=0), turn_clearance(f, scan_step=0.5)
    assert e.peak_ratio == pytest.approx(ms.peak_ratio, rel=1e-9)
    assert e.peak_handle == ms.handle
    assert e.min_clearance == pytest.approx(tc.min_clearance_m, abs=1e-9)
    assert e.clearance_pair == tc.pair
    assert e.window_m[1] == pytest.approx(tc.window_m[1], abs=1e-8)


def test_infeasible_designs_judged():
    """Each verdict for its own reason (the old test joined three conditions with "or")."""
    g = s_curve_genes().copy()
    g[1], g[3] = 1.0, 0.0  # leaves the circle
    ex = verify_design(decode(g), scan_step=0.5)
    assert not ex.inside and not ex.feasible
    assert ex.max_radius > R
    # The tight S (entry radius 0.6 R, k = 1): collision-free but the chain cannot follow it
    # (a speed ratio below zero) and the first link peaks ten times over the limit.
    ex2 = verify_design(decode(s_curve_genes(ratio=1.0, entry_radius=0.6 * R)), scan_step=0.5)
    assert ex2.inside and not ex2.feasible
    assert ex2.min_clearance > 0.0
    assert ex2.min_speed_ratio < 0.0
    assert ex2.peak_ratio * ex2.lead_speed > 5.0 * ex2.speed_limit and ex2.peak_handle == 1


def test_tightest_moment_is_the_formation_at_the_minimum_clearance(s_exact):
    f = bench_dragon()
    assert s_exact.tightest_xy.shape == (f.n_handles, 2) and s_exact.tightest_speed.shape == (f.n_handles,)
    assert s_exact.tightest_path_xy.shape == (1500, 2)
    st = place_chain(s_exact.design.path(400.0, 40.0), f, [s_exact.clearance_lead_s])
    np.testing.assert_allclose(s_exact.tightest_xy, st.xy[0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(s_exact.tightest_speed, st.speed[0], rtol=0, atol=1e-9)
    # The path drawn runs 80 m behind to 20 m ahead of the lead, through the lead's position.
    d = np.hypot(*(s_exact.tightest_path_xy - s_exact.tightest_xy[0]).T)
    assert d.min() < 0.1


def test_bad_inputs():
    with pytest.raises(InputError) as err:
        verify_design(s_curve_genes())
    assert err.value.field == "design"
    for kwargs, field in (({"scan_step": 0.0}, "scan_step"), ({"constraints": {"speed_limit": 1.0}}, "constraints")):
        with pytest.raises(InputError) as err:
            verify_design(s_curve_design(), **kwargs)
        assert err.value.field == field


def test_the_constraints_decide_feasibility(s_exact):
    # The same exact evaluation judged against other constraints: the clearance margin and the speed limit.
    d = s_curve_design()
    f = Formation(bench_dragon().bodies[:40])
    base = verify_design(d, f, scan_step=0.5)
    tight = verify_design(d, f, DesignConstraints(clearance_margin=base.min_clearance + 1e-3), scan_step=0.5)
    loose = verify_design(d, f, DesignConstraints(clearance_margin=base.min_clearance - 1e-3), scan_step=0.5)
    assert base.feasible and loose.feasible and not tight.feasible
    assert tight.min_clearance == base.min_clearance  # the geometry is the same; only the verdict changed
    slow = verify_design(d, f, DesignConstraints(speed_limit=1.0, lead_speed=1.0), scan_step=0.5)
    assert not slow.feasible  # the peak ratio 1.6 puts handle 3 over 1 m/s
    assert slow.admissible_speed == pytest.approx(1.0 / base.peak_ratio, rel=1e-12)
