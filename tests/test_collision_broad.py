"""coilpath.collision.broad: the numpy broad phase finds the compiled grid's pairs, and their separations bit for bit.

The contact scan of a small formation runs on it (no numba); here it is checked against the
compiled grid (:mod:`coilpath.collision._grid`) on random folded chains, a long lead (a big
body) and the default run's spiral, through :func:`coilpath.collision.pair_separations`.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from coilpath import collision as C
from coilpath.collision import _grid
from coilpath.collision.broad import search_radii, sweep_candidates
from coilpath.formation import Body, Formation, bench_dragon
from coilpath.geometry import body_frames
from coilpath.kinematics import simulate
from coilpath.studies.trajectory import default_spiral_path


def _chain(seed: int, n: int, n_times: int, lead: float):
    """A chain folding back on itself at random angles (many near pairs), its lead ``lead`` m long."""
    rng = np.random.default_rng(seed)
    f = Formation([Body(lead, 0.3, 0.2)] + [Body(2.0, 0.3, 0.2)] * (n - 1))
    ang = np.cumsum(rng.uniform(-2.2, 2.2, (n_times, n)), axis=1)
    xy = np.zeros((n_times, n + 1, 2))
    xy[:, 1:] = np.cumsum(f.links[None, :, None] * np.stack((np.cos(ang), np.sin(ang)), -1), axis=1)
    return f, xy


def _sorted(t, i, j, *rest):
    k = np.lexsort((j, i, t))
    return (t[k], i[k], j[k], *(r[k] for r in rest))


def _check(f, xy, horizon):
    c, u, a, h = body_frames(xy, f)
    reach = math.sqrt(2.0) * horizon
    got = _sorted(*sweep_candidates(c, a, h, reach))
    want = _sorted(*_grid.candidate_separations(c, u, a, h, reach))
    for g, w in zip(got, want[:3], strict=True):
        np.testing.assert_array_equal(g, w)
    assert np.all(np.diff(sweep_candidates(c, a, h, reach)[0]) >= 0)  # in time order, as the grid's
    ps = C.pair_separations(xy, f, horizon, vectorised=True)
    mine = _sorted(ps.t_index, ps.i, ps.j, ps.sep)
    for g, w in zip(mine, want, strict=True):
        np.testing.assert_array_equal(g, w)  # the same pairs and the same floats
    return want[0].size


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(3, 120),
    n_times=st.integers(1, 6),
    horizon=st.floats(1e-3, 2.0),
    lead=st.sampled_from([2.0, 2.3, 4.5]),  # 4.5 m: a big body, searched further
)
def test_the_sweep_finds_the_grids_pairs_and_separations(seed, n, n_times, horizon, lead):
    f, xy = _chain(seed, n, n_times, lead)
    _check(f, xy, horizon)


def test_the_default_spiral_run_bit_for_bit():
    f = bench_dragon()
    st_ = simulate(default_spiral_path(f, 0.55), f, np.linspace(380.0, 420.0, 21))
    assert search_radii(*body_frames(st_.xy, f)[2:], 0.1)[1].sum() == 1  # the long lead is the one big body
    assert _check(f, st_.xy, 0.1) > 10_000  # a dense coil: many candidates


def test_too_few_bodies_or_times_give_no_pairs():
    f, xy = _chain(0, 2, 2, 2.0)
    c, _, a, h = body_frames(xy, f)
    assert all(v.size == 0 for v in sweep_candidates(c, a, h, 0.5))
    f, xy = _chain(0, 5, 1, 2.0)
    c, _, a, h = body_frames(xy[:0], f)
    assert all(v.size == 0 for v in sweep_candidates(c, a, h, 0.5))


@settings(max_examples=200, deadline=None)
@given(r=st.lists(st.floats(0.0, 1e6), min_size=1, max_size=40))
def test_the_median_is_numpys(r):
    from coilpath.collision.broad import _median

    assert _median(np.array(r)) == float(np.median(np.array(r)))


def test_bodies_with_equal_x_give_the_grids_pairs():
    # A serpentine on a lattice: each column's bodies share their centres' x exactly (ties in the sort).
    f = Formation.uniform(59, 2.0, 0.3, 0.2)
    k = np.arange(f.n_handles)
    col, row = k // 6, k % 6
    up = np.where(col % 2 == 0, row, 5 - row)
    xy = np.stack((1.6 * col, 1.6 * up), axis=-1)[None].repeat(2, axis=0)
    xy[1] += [0.25, -0.5]  # a second time, shifted
    assert _check(f, xy, 0.3) > 100
