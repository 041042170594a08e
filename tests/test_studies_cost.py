"""The studies' cost functions: same validation as the study, cheap, and required before any work."""

from __future__ import annotations

import math
import time
import tracemalloc

import pytest

from coilpath import studies as S
from coilpath.budget import DEFAULT_MAX_SECONDS, BudgetError, Cost, limit
from coilpath.errors import InputError
from coilpath.formation import Formation, bench_dragon
from coilpath.studies.min_pitch import time_to_radius
from coilpath.studies.turn_clearance import DEFAULT_ENTRY_RADII
from coilpath.turn.traversal import PeakSearch

# (study, its cost function, extra arguments a study needs beyond its defaults)
STATE = S.trajectory(t_end=10.0).state
PAIRS = [
    (S.trajectory, S.trajectory_cost, (), {}),
    (S.first_contact, S.first_contact_cost, (), {}),
    (S.min_pitch, S.min_pitch_cost, (), {}),
    (S.turn_motion, S.turn_motion_cost, (), {}),
    (S.max_lead_speed, S.max_lead_speed_cost, (), {}),
    (S.turn_clearance, S.turn_clearance_cost, (), {}),
    (S.entry_radius_study, S.entry_radius_study_cost, (), {}),
    (S.collision_probability_peak, S.collision_probability_peak_cost, (STATE, bench_dragon(), 0.01), {}),
]
IDS = [p[0].__name__ for p in PAIRS]


@pytest.mark.parametrize(("study", "cost_fn", "args", "kw"), PAIRS, ids=IDS)
def test_default_cost_is_fast_small_and_fits(study, cost_fn, args, kw):
    cost_fn(*args, **kw)  # imports and caches warm
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        c = cost_fn(*args, **kw)
        elapsed = time.perf_counter() - t0
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert isinstance(c, Cost)
    assert elapsed < 0.05, f"{elapsed * 1e3:.1f} ms"
    assert peak < 2 * 2**20, f"{peak / 2**20:.1f} MiB"  # the formation's arrays at most, no work
    assert 0 < c.bytes < 2**30 and 0 < c.seconds < DEFAULT_MAX_SECONDS  # the defaults fit the default budget
    assert c.field and c.what


@pytest.mark.parametrize(("study", "cost_fn", "args", "kw"), PAIRS, ids=IDS)
def test_every_study_requires_its_cost_first(study, cost_fn, args, kw):
    # With no time to spare, each study refuses before doing anything, with its own estimate.
    c = cost_fn(*args, **kw)
    with limit(max_seconds=c.seconds / 2):
        t0 = time.perf_counter()
        with pytest.raises(BudgetError) as e:
            study(*args, **kw)
        assert time.perf_counter() - t0 < 0.5
    assert e.value.cost == c
    assert e.value.field == c.field


BAD = [
    (S.trajectory, S.trajectory_cost, {"dt": -1.0}, "dt"),
    (S.trajectory, S.trajectory_cost, {"t_end": 1e4}, "t_end"),
    (S.trajectory, S.trajectory_cost, {"theta_lead": 1e12}, "theta_lead"),
    (S.trajectory, S.trajectory_cost, {"formation": 3}, "formation"),
    (S.first_contact, S.first_contact_cost, {"rate": 0.0}, "rate"),
    (S.first_contact, S.first_contact_cost, {"clockwise": 0}, "clockwise"),
    (S.min_pitch, S.min_pitch_cost, {"pitch_lo": 0.1}, "pitch_lo"),
    (S.min_pitch, S.min_pitch_cost, {"n_scan": 1}, "n_scan"),
    (S.turn_motion, S.turn_motion_cost, {"turn": S.turnaround_geometry(entry_radius=1.0)}, "entry_radius"),
    (S.turn_motion, S.turn_motion_cost, {"turn": 4.5}, "turn"),
    (S.max_lead_speed, S.max_lead_speed_cost, {"margin": 0.0}, "margin"),
    (S.turn_clearance, S.turn_clearance_cost, {"xtol": math.nan}, "xtol"),
    (S.entry_radius_study, S.entry_radius_study_cost, {"entry_radii": [4.5, 0.0]}, "entry_radius"),
]


@pytest.mark.parametrize(("study", "cost_fn", "kw", "field"), BAD, ids=[f"{b[0].__name__}-{b[3]}" for b in BAD])
def test_cost_validates_exactly_as_the_study(study, cost_fn, kw, field):
    with pytest.raises(InputError) as a:
        cost_fn(**kw)
    with pytest.raises(InputError) as b:
        study(**kw)
    assert a.value.field == b.value.field == field
    assert str(a.value) == str(b.value)


def test_fields_name_what_to_change():
    assert S.trajectory_cost(dt=1e-3).field == "dt"
    assert S.trajectory_cost(t_start=-300.0, t_end=0.0, theta_lead=200.0).field == "t_start"
    big = Formation.from_runs([(1, 3.41, 0.30, 0.275), (99_999, 2.20, 0.30, 0.275)])
    for fn in (S.trajectory_cost, S.first_contact_cost, S.turn_motion_cost, S.max_lead_speed_cost):
        assert fn(big).field == "formation", fn.__name__
    assert S.first_contact_cost(dt_scan=1e-4).field == "dt_scan"
    assert S.first_contact_cost(pitch=1e6).field == "t_max"
    assert S.min_pitch_cost(n_scan=5000).field == "n_scan"
    assert S.min_pitch_cost(pitch_hi=100.0).field == "pitch_hi"
    assert S.turn_motion_cost(dt=1e-4).field == "dt"
    assert S.turn_motion_cost(t_start=-1e6).field == "t_start"
    assert S.max_lead_speed_cost(search=PeakSearch(step=1e-5)).field == "search.step"
    assert S.turn_clearance_cost(scan_step=1e-5).field == "scan_step"
    assert S.collision_probability_peak_cost(301, None, 0.01, n_samples=10**8).field == "n_samples"


def test_costs_grow_with_the_work():
    a, b = S.trajectory_cost(dt=1.0), S.trajectory_cost(dt=0.1)
    assert b.seconds == pytest.approx(10 * a.seconds, rel=0.01)  # 3001 vs 301 times
    assert S.first_contact_cost(dt_scan=0.5).seconds > 3 * S.first_contact_cost().seconds
    assert S.min_pitch_cost(tol=1e-9).seconds > S.min_pitch_cost().seconds
    assert S.entry_radius_study_cost(refine=False).seconds < S.entry_radius_study_cost().seconds
    # A state or only its number of times: the same estimate.
    assert S.collision_probability_peak_cost(STATE, bench_dragon(), 0.01) == S.collision_probability_peak_cost(
        STATE.n_times, bench_dragon(), 0.01
    )


def test_estimates_are_in_the_measured_range():
    """The default trajectory estimate is within a small factor of the real run (not a blind bound)."""
    c = S.trajectory_cost()
    S.trajectory()
    t0 = time.perf_counter()
    S.trajectory()
    real = time.perf_counter() - t0
    # Measured constants are rounded up; a loaded CI machine may be a few times slower.
    assert real / 10 < c.seconds < 50 * real


def test_cost_of_a_huge_formation_is_cheap():
    # 10¹¹ bodies: each cost function answers (a cost naming the formation) or refuses (an error
    # naming it) at once; nothing of the size of the formation is built.
    f = Formation.from_runs([(1, 3.41, 0.30, 0.275), (10**11, 2.20, 0.30, 0.275)])
    for fn in (S.trajectory_cost, S.first_contact_cost, S.min_pitch_cost, S.turn_motion_cost, S.max_lead_speed_cost):
        tracemalloc.start()
        t0 = time.perf_counter()
        try:
            try:
                field = fn(f).field
            except (BudgetError, InputError) as e:  # over the budget, or a path too long to resolve
                field = e.field
            elapsed = time.perf_counter() - t0
            _, peak = tracemalloc.get_traced_memory()
        finally:
            tracemalloc.stop()
        assert field == "formation", fn.__name__
        assert elapsed < 1.0 and peak < 2**20, (fn.__name__, elapsed, peak)
    assert time_to_radius(0.55, 100.0, 4.5) > 0
    assert DEFAULT_ENTRY_RADII[0] == 4.5
