"""Tests of coilpath.studies.probability: the collision-probability study over a window, its peak and its check."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from coilpath.budget import BudgetError, limit
from coilpath.collision.bound import collision_probability_bound
from coilpath.collision.exact import clearance
from coilpath.collision.probability import collision_probability_mc, mc_interval
from coilpath.errors import InputError
from coilpath.formation import Formation, bench_dragon
from coilpath.kinematics import simulate
from coilpath.runner import preflight, run_scenario
from coilpath.scenario import Scenario
from coilpath.studies import first_contact, min_pitch
from coilpath.studies.probability import collision_probability_peak, collision_probability_peak_cost, safety_envelope
from coilpath.studies.trajectory import default_spiral_path

SUMMARY_KEYS = {
    "sigma_m",
    "margin_m",
    "peak_bound",
    "peak_mc",
    "mc_ci95",
    "mc_samples",
    "at_time_s",
    "bodies",
    "window_s",
    "p_max",
    "within_p_max",
}


@pytest.fixture(scope="module")
def near_contact():
    f = bench_dragon()
    t = np.linspace(405.0, 412.0, 15)
    return f, simulate(default_spiral_path(f), f, t)


def test_peak_of_the_bound_and_its_monte_carlo(near_contact):
    f, st = near_contact
    res = collision_probability_peak(st, f, 0.01, n_samples=4000, seed=3, p_max=1e-3)
    independent = collision_probability_bound(st, f, 0.01)  # the bound on its own
    np.testing.assert_array_equal(res.bound, independent.bound)
    k = int(np.argmax(independent.bound))
    assert res.peak_index == k and res.at_time_s == st.t[k] and res.peak_bound == independent.bound[k]
    assert res.bodies == tuple(independent.pair[k]) and res.bodies[0] == 0  # the lead's corner
    p, _ = collision_probability_mc(st.at(k), f, 0.01, n_samples=4000, seed=3, z_max=4.0)  # pairs within 12σ
    lo, hi = mc_interval(p, 4000)
    assert res.mc_probability == p[0] and res.mc_ci95 == (lo[0], hi[0])
    assert res.peak_bound >= res.mc_ci95[0]
    assert res.within_limit is (res.peak_bound <= 1e-3)
    s = res.summary()
    assert set(s) == SUMMARY_KEYS
    assert s["window_s"] == [405.0, 412.0] and s["bodies"] == list(res.bodies) and s["mc_samples"] == 4000
    rows = res.rows()
    assert len(rows) == 15 and rows[k]["bound"] == res.peak_bound and rows[k]["t_s"] == res.at_time_s
    again = collision_probability_peak(st, f, 0.01, n_samples=4000, seed=3)
    assert again.mc_probability == res.mc_probability and again.p_max is None and again.within_limit is None


def test_sigma_zero_is_the_exact_contact_test():
    f = bench_dragon()
    t = np.array([412.0, 412.6])  # before and after the first contact (412.473838 s)
    st = simulate(default_spiral_path(f), f, t)
    res = collision_probability_peak(st, f, 0.0, n_samples=10)
    assert res.bound.tolist() == [0.0, 1.0] and res.mc_probability == 1.0 and res.bodies == (0, 8)


def test_margin_makes_contact_earlier():
    """With a 5 cm margin the bound at σ = 0 is 1 already before the contact: the clearance is then below 5 cm."""
    f = bench_dragon()
    st = simulate(default_spiral_path(f), f, np.array([412.3]))
    assert collision_probability_peak(st, f, 0.0, n_samples=10).peak_bound == 0.0
    assert collision_probability_peak(st, f, 0.0, margin=0.05, n_samples=10).peak_bound == 1.0


def test_bad_input_names_the_field(near_contact):
    f, st = near_contact
    for kw, field in (
        ({"sigma": -0.1}, "sigma"),
        ({"sigma": math.nan}, "sigma"),
        ({"sigma": 0.01, "margin": -0.01}, "margin"),
        ({"sigma": 0.01, "p_max": 1.5}, "p_max"),
        ({"sigma": 0.01, "n_samples": 0}, "n_samples"),
        ({"sigma": 0.01, "seed": -1}, "seed"),
    ):
        with pytest.raises(InputError, match=field):
            collision_probability_peak(st, f, **kw)
        with pytest.raises(InputError, match=field):
            collision_probability_peak_cost(st, f, **kw)
    with pytest.raises(InputError, match="state"):
        collision_probability_peak(st.xy, f, 0.01)
    with pytest.raises(InputError, match="state"):
        collision_probability_peak(st, Formation.uniform(3, 2.0, 0.3, 0.2), 0.01)


def test_cost_names_what_to_change():
    c = collision_probability_peak_cost(2001, None, 0.05)  # the default manoeuvre: every factor is 1
    assert c.field == "formation" and c.seconds > 0
    assert collision_probability_peak_cost(20001, None, 0.05).field == "state"
    assert collision_probability_peak_cost(2001, None, 0.2).field == "sigma"
    assert collision_probability_peak_cost(2001, None, 0.05, n_samples=10**8).field == "n_samples"
    assert collision_probability_peak_cost(2001, None, 0.1).seconds > c.seconds
    with limit(max_seconds=1.0), pytest.raises(BudgetError, match="n_samples"):
        collision_probability_peak(simulate(default_spiral_path(bench_dragon()), bench_dragon(), [0.0]),
                                   bench_dragon(), 0.05, n_samples=10**6)  # fmt: skip


def _scenario(**overrides):
    off = {
        f"studies.{s}.enabled": False for s in ("trajectory", "first_contact", "min_pitch", "turnaround", "max_speed")
    }
    return Scenario().with_overrides(
        {**off, "studies.collision_probability.enabled": True, "uncertainty.sigma": 0.05, **overrides}
    )


def test_runner_plans_the_study_over_its_own_window():
    plan = dict(preflight(_scenario()))
    assert set(plan) == {"collision_probability"}
    assert plan["collision_probability"].seconds > 0
    assert preflight(_scenario(**{"uncertainty.sigma": 0.0})) == []  # σ = 0: nothing to bound
    with limit(max_seconds=30.0), pytest.raises(BudgetError, match=r"studies\.collision_probability\.dt"):
        preflight(_scenario(**{"studies.collision_probability.dt": 1e-5}))


def test_run_writes_summary_csv_and_figure(tmp_path):
    sc = _scenario(
        **{
            "studies.collision_probability.t_start": 10.0,
            "studies.collision_probability.t_end": 14.0,
            "studies.collision_probability.dt": 2.0,
            "uncertainty.samples": 500,
            "outputs.figure_formats": ["png"],
        }
    )
    report = run_scenario(sc, tmp_path / "out")
    s = json.loads((tmp_path / "out" / "summary.json").read_text(encoding="utf-8"))["collision_probability"]
    assert set(s) == SUMMARY_KEYS and s["window_s"] == [10.0, 14.0] and s["p_max"] == 0.01
    assert s["peak_bound"] >= s["mc_ci95"][0] and s["mc_samples"] == 500
    lines = (tmp_path / "out" / "collision_probability.csv").read_text(encoding="utf-8").splitlines()
    assert lines[0] == "t_s,bound,pair_i,pair_j" and len(lines) == 4
    t, b = zip(*((float(x.split(",")[0]), float(x.split(",")[1])) for x in lines[1:]), strict=True)
    assert t == (10.0, 12.0, 14.0) and max(b) == pytest.approx(s["peak_bound"], rel=1e-5)
    assert "figures/collision_probability.png" in report.files


def test_safety_envelope_and_first_contact_with_a_margin():
    """First contact with a 5 cm margin: the envelopes touch when the SAT clearance is between m and (1 + √2)m/2."""
    f = bench_dragon()
    env = safety_envelope(f, 0.05)
    np.testing.assert_allclose(env.links, f.links, rtol=0, atol=1e-12)  # the hinges stay
    np.testing.assert_allclose(env.widths, f.widths + 0.05)
    np.testing.assert_allclose(env.holes, f.holes + 0.025)
    assert safety_envelope(f, 0.0) is f
    fc = first_contact(margin=0.05)
    assert fc.found and fc.time_s < 412.473838  # earlier than the bodies' own contact
    path = default_spiral_path(f)
    st = simulate(path, f, np.array([fc.time_s, fc.time_s - 1e-3]))
    sep = clearance(st, f).value
    assert 0.05 <= sep[0] <= (1 + math.sqrt(2)) / 2 * 0.05 + 1e-9
    assert clearance(st.at(1), env).value[0] > 0.0  # the envelopes apart just before
    with pytest.raises(InputError, match="margin"):
        first_contact(margin=-0.01)
    with pytest.raises(InputError, match="margin"):
        safety_envelope(f, math.inf)


def test_minimum_pitch_grows_with_the_margin():
    """The front of the echelon (the lead and 40 bodies decide the default answer, 0.450337 m): a 5 cm margin."""
    front = Formation.from_runs([(1, 3.41, 0.30, 0.275), (40, 2.20, 0.30, 0.275)])
    mp = min_pitch(front, pitch_lo=0.44, pitch_hi=0.60, n_scan=5, tol=1e-3, margin=0.05)
    same = min_pitch(safety_envelope(front, 0.05), pitch_lo=0.44, pitch_hi=0.60, n_scan=5, tol=1e-3)
    assert mp.pitch_m == same.pitch_m and mp.pitch_m > 0.450337
