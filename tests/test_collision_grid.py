"""coilpath.collision._grid: the compiled grid clearance equals the k-d tree and all-pairs clearances, bit for bit.

tests/test_collision_exact_scale.py checks ``clearance`` (the compiled grid wherever numba
is installed) against all pairs on random folded chains; here: the branch for formations
strung out over more cells than a table holds, the threads, a long lead, the k-d tree path
on a spiral, and the chunks of ``clearance_chunked`` mapped by a map function.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coilpath import collision as C
from coilpath.collision import _grid, exact
from coilpath.formation import Body, Formation
from coilpath.kinematics import simulate
from coilpath.studies.trajectory import default_spiral_path


def _kdtree(xy, f, horizon, monkeypatch):
    with monkeypatch.context() as m:
        m.setattr(exact, "_FORCE_NUMPY", True)
        return C.clearance(xy, f, horizon=horizon)


def _same(a, b):
    np.testing.assert_array_equal(a.value, b.value)
    np.testing.assert_array_equal(a.pair, b.pair)


def _zigzag(seed: int, n: int, n_times: int):
    """A chain along a long diagonal, every link zigzagging, so its cells outnumber ``4N + 1024``."""
    rng = np.random.default_rng(seed)
    f = Formation.uniform(n, 2.0, 0.3, 0.2)
    ang = math.pi / 4 + rng.choice([-1.0, 1.0], (n_times, n)) * rng.uniform(0.0, 1.4, (n_times, n))
    xy = np.zeros((n_times, n + 1, 2))
    xy[:, 1:] = np.cumsum(f.links[None, :, None] * np.stack((np.cos(ang), np.sin(ang)), -1), axis=1)
    return f, xy


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(3, 400), horizon=st.floats(1e-3, 2.0))
def test_a_formation_over_more_cells_than_a_table_matches_all_pairs(seed, n, horizon):
    f, xy = _zigzag(seed, n, 3)
    got = C.clearance(xy, f, horizon=horizon)
    _same(got, C.clearance_all_pairs(xy, f, horizon=horizon))


def test_the_zigzag_really_takes_the_sorted_key_branch():
    f, xy = _zigzag(1, 400, 1)
    c = C.body_frames(xy, f)[0][0]
    cell = 2.0 * float(np.hypot(1.0, 0.15)) + math.sqrt(2.0) * 0.5
    cells = (np.ptp(c[:, 0]) / cell + 1) * (np.ptp(c[:, 1]) / cell + 1)
    assert cells > 4 * f.n_bodies + 1024


def _spiral(n_bodies: int, n_times: int):
    f = Formation([Body(3.41, 0.3, 0.275)] + [Body(2.2, 0.3, 0.275)] * (n_bodies - 1))  # a long lead: a big body
    return f, simulate(default_spiral_path(f, 0.55), f, np.linspace(380.0, 430.0, n_times))


@pytest.mark.parametrize("horizon", [0.05, 0.5, 2.0])
def test_threads_and_kd_tree_agree_on_a_coil(horizon, monkeypatch):
    f, state = _spiral(300, 240)  # 72,000 body-times: over PARALLEL_BODY_TIMES, so the times run on threads
    assert state.n_times * f.n_bodies >= _grid.PARALLEL_BODY_TIMES
    threads = C.clearance(state, f, horizon=horizon)
    assert threads.contact.any() and not threads.contact.all()  # the coil closes up in the window
    monkeypatch.setattr(_grid, "PARALLEL_BODY_TIMES", 1 << 62)
    _same(C.clearance(state, f, horizon=horizon), threads)
    _same(_kdtree(state, f, horizon, monkeypatch), threads)


def test_a_lead_many_times_longer_than_the_rest():
    f = Formation([Body(30.0, 0.4, 0.5)] + [Body(1.0, 0.2, 0.1)] * 60)
    rng = np.random.default_rng(3)
    ang = np.cumsum(rng.normal(0.0, 1.2, (4, f.n_bodies)), axis=1)
    xy = np.zeros((4, f.n_handles, 2))
    xy[:, 1:] = np.cumsum(f.links[None, :, None] * np.stack((np.cos(ang), np.sin(ang)), -1), axis=1)
    for horizon in (0.01, 0.3, 3.0):
        _same(C.clearance(xy, f, horizon=horizon), C.clearance_all_pairs(xy, f, horizon=horizon))


def test_clearance_chunked_through_a_map_function_is_the_same():
    f = Formation.uniform(120, 2.2, 0.3, 0.275)
    path = default_spiral_path(f, 0.55)
    t = np.linspace(0.0, 420.0, 57)
    calls = []

    def map_fn(fn, chunks):
        calls.append(len(chunks))
        return [fn(c) for c in reversed(chunks)][::-1]  # any order of evaluation, results in order

    mapped = C.clearance_chunked(path, f, t, chunk=10, map_fn=map_fn)
    assert calls == [6]
    _same(mapped, C.clearance_chunked(path, f, t, chunk=10))
    _same(mapped, C.clearance(simulate(path, f, t), f))


def _as_set(ps):
    return {(int(t), int(i), int(j)): float(s) for t, i, j, s in zip(ps.t_index, ps.i, ps.j, ps.sep, strict=True)}


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1), n=st.integers(3, 120), horizon=st.floats(1e-3, 2.0), lead=st.sampled_from([1, 6])
)
def test_the_compiled_candidates_are_the_kd_trees_with_the_same_separations(seed, n, horizon, lead):
    rng = np.random.default_rng(seed)
    f = Formation([Body(2.2 * lead, 0.3, 0.275)] + [Body(float(x), 0.3, 0.275) for x in rng.uniform(1.5, 2.5, n - 1)])
    ang = np.cumsum(rng.normal(0.0, 1.5, (3, f.n_bodies)), axis=1)
    xy = np.zeros((3, f.n_handles, 2))
    xy[:, 1:] = np.cumsum(f.links[None, :, None] * np.stack((np.cos(ang), np.sin(ang)), -1), axis=1)
    got = _as_set(C.pair_separations(xy, f, horizon))
    exact._FORCE_NUMPY = True
    try:
        want = _as_set(C.pair_separations(xy, f, horizon))
    finally:
        exact._FORCE_NUMPY = False
    # The same pairs but for ones within rounding of the search radius; every one has the same separation.
    assert set(got) ^ set(want) <= {
        k for k in set(got) | set(want) if min(got.get(k, 9.9), want.get(k, 9.9)) >= horizon
    }
    assert all(got[k] == want[k] for k in set(got) & set(want))


def test_clearance_chunked_estimates_a_100000_body_run_and_refuses_it_over_the_budget():
    from coilpath.budget import BudgetError, limit

    f = Formation.uniform(100_000, 2.2, 0.3, 0.275)
    path = default_spiral_path(f, 0.55)
    t = np.arange(1000.0)
    # One chunk of 41 times × 100,001 handles in memory (0.82 GiB measured, benchmarks/large.py); the time
    # is all of them (105 s of CPU measured): refused before anything is placed, naming the formation.
    with limit(max_bytes=0.5 * 2**30), pytest.raises(BudgetError) as memory:
        C.clearance_chunked(path, f, t)
    assert memory.value.field == "formation" and 0.6 * 2**30 < memory.value.cost.bytes < 1.2 * 2**30
    with limit(max_seconds=30.0), pytest.raises(BudgetError) as time_:
        C.clearance_chunked(path, f, t)
    assert 50.0 < time_.value.cost.seconds < 300.0
    longer = np.arange(200_000.0)  # more times than handles: the times are named
    with limit(max_seconds=30.0), pytest.raises(BudgetError) as times:
        C.clearance_chunked(path, f, longer)
    assert times.value.field == "t"
