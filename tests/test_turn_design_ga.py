"""Tests for coilpath.turn.design.ga: the pymoo problem, the algorithms and design_turnaround end to end."""

import numpy as np
import pytest

from coilpath.errors import InputError
from coilpath.turn.design.fast import evaluate_chunk, make_context
from coilpath.turn.design.ga import DesignProblem, default_algorithm, design_turnaround, paper_algorithm
from coilpath.turn.design.operators import initial_population

REF_LENGTH = 13.621245


def test_bad_inputs():
    with pytest.raises(InputError, match="population"):
        design_turnaround(population=1, generations=1)
    with pytest.raises(InputError, match="generations"):
        design_turnaround(population=4, generations=0)
    with pytest.raises(InputError, match="objective"):
        design_turnaround(population=4, generations=1, objective="beauty")
    with pytest.raises(InputError, match="algorithm"):
        design_turnaround(population=4, generations=1, algorithm="magic")


@pytest.mark.parametrize("algorithm", ["paper", "default"])
def test_tiny_run_end_to_end_and_reproducible(algorithm):
    seen = []
    kw = dict(population=8, generations=2, seed=5, n_verify=1, scan_step=0.5, algorithm=algorithm)
    a = design_turnaround(callback=seen.append, **kw)
    assert [p.generation for p in seen] == [1, 2]
    assert len(a.history_best) == 2 and len(a.history_mean) == 2
    assert a.best.design.n_via <= 2 and len(a.best.design.genes) == 10
    assert a.baseline.length == pytest.approx(REF_LENGTH, abs=1e-6)
    s = a.summary()
    assert s["settings"]["population"] == 8 and "best" in s and "baseline_s_curve" in s
    assert a.snapshots[0][0] == 1 and a.snapshots[-1][0] == 2
    b = design_turnaround(**kw)
    assert a.best.design.genes == b.best.design.genes  # bit for bit
    # Bit for bit, NaN (no feasible individual yet) included.
    np.testing.assert_array_equal(np.array(a.history_best), np.array(b.history_best))
    assert a.generation_best == b.generation_best


def test_pareto_run_returns_its_non_dominated_front():
    """A run that has a front must return it (the old test passed with ``front is None``)."""
    # population 16 × 3 generations, seed 0: a front of two feasible designs (fast evaluation).
    r = design_turnaround(population=16, generations=3, seed=0, objective="pareto", n_verify=2, scan_step=0.5)
    assert r.settings["objective"] == "pareto"
    assert r.front is not None and r.front.shape == (2, 2)
    length, speed = r.front[:, 0], r.front[:, 1]
    # Sorted by length; a longer member must be faster, or it would be dominated.
    assert np.all(np.diff(length) > 0) and np.all(np.diff(speed) > 0)
    # The verified candidates are the front's members: their fast objectives are its rows, feasible.
    ctx = make_context(objective="pareto")
    rows = evaluate_chunk(np.array([v.design.genes for v in r.verified]), ctx)
    assert np.all(rows.G <= 0)
    got = sorted(zip(rows.F[:, 0], -rows.F[:, 1], strict=True))
    assert got == sorted(map(tuple, r.front.tolist()))


def test_problem_evaluates_chunks_through_map_fn():
    ctx = make_context()
    X = initial_population(10, seed=2)
    calls = []

    def map_fn(func, chunks):
        calls.append(len(chunks))
        return map(func, chunks)

    Fa, Ga = DesignProblem(ctx, chunk_size=4).evaluate(X, return_values_of=["F", "G"])
    p = DesignProblem(ctx, map_fn=map_fn, chunk_size=4)
    Fb, Gb = p.evaluate(X, return_values_of=["F", "G"])
    assert calls == [3] and p.n_evaluated == 10  # chunks of 4, 4 and 2
    np.testing.assert_array_equal(Fa, Fb)
    np.testing.assert_array_equal(Ga, Gb)
    np.testing.assert_array_equal(Gb, evaluate_chunk(X, ctx).G)


def test_algorithms():
    paper = paper_algorithm(10)
    assert type(paper.mating.selection).__name__ == "RouletteWheelSelection"
    assert type(paper.survival).__name__ == "ElitistReplacement"
    assert type(default_algorithm(10, 1)).__name__ == "GA" and type(default_algorithm(10, 2)).__name__ == "NSGA2"


def test_dask_evaluation_equals_single_process():
    """Population chunks evaluated on a Dask LocalCluster give the same run, bit for bit."""
    from coilpath.parallel import dask_pool

    kw = dict(population=12, generations=2, seed=7, n_verify=1, scan_step=0.5, algorithm="default")
    a = design_turnaround(**kw)
    with dask_pool(n_workers=2) as pool:
        b = design_turnaround(map_fn=pool.map, **kw)
    assert a.best.design.genes == b.best.design.genes
    assert a.generation_best == b.generation_best
    np.testing.assert_array_equal(np.array(a.history_best), np.array(b.history_best))
