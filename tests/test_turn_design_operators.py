"""Tests for coilpath.turn.design.operators: roulette-wheel selection, elitist replacement, initial sampling."""

from types import SimpleNamespace

import numpy as np
from pymoo.core.population import Population
from pymoo.core.problem import Problem

from coilpath.turn.design.genes import GENE_LOWER, GENE_UPPER
from coilpath.turn.design.operators import (
    ElitistReplacement,
    RouletteWheelSelection,
    SCurveSampling,
    feasibility_first_order,
    initial_population,
)


def _population(F, G):
    pop = Population.new(X=np.zeros((len(F), 10)), F=np.array(F, float), G=np.array(G, float))
    pop.set("CV", np.maximum(np.array(G, float), 0.0))
    return pop


def test_roulette_selection_draws_in_proportion_to_the_weights():
    """Each count within 5 σ of its binomial expectation (the old test ended with ``counts[3] >= 0``)."""
    # Feasible f = 1, 2, 3: weights (3 − f) + 0.05·2 = 2.1, 1.1, 0.1; the infeasible one gets
    # half the smallest feasible weight, 0.05 (its cv is the smallest cv).
    pop = _population([[1.0], [2.0], [3.0], [10.0]], [[-1.0], [-1.0], [-1.0], [5.0]])
    n = 40_000
    idx = RouletteWheelSelection().do(None, pop, n, 1, to_pop=False, random_state=np.random.default_rng(0)).ravel()
    counts = np.bincount(idx, minlength=4)
    p = np.array([2.1, 1.1, 0.1, 0.05]) / 3.35
    sigma = np.sqrt(n * p * (1 - p))
    assert np.all(np.abs(counts - n * p) < 5 * sigma), (counts, n * p)
    assert counts[2] > counts[3] > 0  # the worst feasible outweighs the infeasible, which still has a slice


def test_roulette_selection_without_feasible_individuals_prefers_small_violations():
    pop = _population([[1.0], [1.0], [1.0]], [[1.0], [2.0], [4.0]])
    idx = RouletteWheelSelection().do(None, pop, 7000, 1, to_pop=False, random_state=np.random.default_rng(1)).ravel()
    counts = np.bincount(idx, minlength=3)
    p = np.array([4.0, 2.0, 1.0]) / 7.0  # weights ∝ 1/cv
    assert np.all(np.abs(counts - 7000 * p) < 5 * np.sqrt(7000 * p * (1 - p))), counts


def test_feasibility_first_order():
    F = np.array([[3.0], [1.0], [0.5], [2.0]])
    cv = np.array([0.0, 0.0, 2.0, 0.5])
    assert feasibility_first_order(F, cv).tolist() == [1, 0, 3, 2]


def test_elitist_replacement_keeps_the_best_parent_and_the_best_offspring():
    # Parents 0..3 (the best parent is 1), offspring 4..7 (best first: 6, 4, 7, 5).
    F = [[3.0], [1.0], [2.0], [4.0], [2.5], [9.0], [1.5], [5.0]]
    G = [[-1.0]] * 8
    pop = _population(F, G)
    algorithm = SimpleNamespace(pop=pop[:4])
    out = ElitistReplacement(n_elite=1).do(Problem(n_var=10, n_obj=1), pop, n_survive=4, algorithm=algorithm)
    assert out.get("F")[:, 0].tolist() == [1.0, 1.5, 2.5, 5.0]
    # The initial population (no parents yet): the best n_survive, feasibility first.
    first = ElitistReplacement().do(Problem(n_var=10, n_obj=1), pop[:4], n_survive=2, algorithm=None)
    assert first.get("F")[:, 0].tolist() == [1.0, 2.0]


def test_initial_population_is_bounded_seeded_and_deterministic():
    X = initial_population(20, seed=4, seeded_fraction=0.25)
    assert X.shape == (20, 10) and np.all(X >= GENE_LOWER) and np.all(X <= GENE_UPPER)
    np.testing.assert_array_equal(X, initial_population(20, seed=4, seeded_fraction=0.25))
    # The first quarter are S-curve variants: entry radius 0.9–1 R, no outer-biarc ratio.
    assert np.all(X[:5, 0] >= 0.9) and np.all(X[:5, 7] == 0.0) and np.all(X[:5, 9] == 0.0)
    assert not np.any(np.all(X[5:, [7, 9]] == 0.0, axis=1))  # the rest are uniform
    assert np.all(X[:5, 8] >= np.log(0.5) - 1e-12) and np.all(X[:5, 8] <= np.log(4.0) + 1e-12)  # ln k


def test_sampling_is_the_initial_population():
    problem = Problem(n_var=10, xl=GENE_LOWER, xu=GENE_UPPER)
    pop = SCurveSampling(9, seeded_fraction=0.5).do(problem, 12, random_state=np.random.default_rng(123))
    np.testing.assert_array_equal(pop.get("X"), initial_population(12, 9, seeded_fraction=0.5))


def test_seeded_gaussian_mutation_is_pymoos_where_no_gene_leaves_its_bounds():
    from pymoo.core.problem import Problem
    from pymoo.operators.mutation.gauss import mut_gauss

    from coilpath.turn.design.operators import SeededGaussianMutation

    problem = Problem(n_var=10, xl=GENE_LOWER, xu=GENE_UPPER)
    X = np.tile(0.5 * (GENE_LOWER + GENE_UPPER), (300, 1))  # mid-range: a 5 % sigma never reaches a bound
    m = SeededGaussianMutation(sigma=0.05, prob_var=0.3)
    ours = m._do(problem, X, random_state=np.random.default_rng(7))
    sigma, prob = np.full(300, 0.05), m.get_prob_var(problem, size=300)
    theirs = mut_gauss(X, GENE_LOWER, GENE_UPPER, sigma, prob, random_state=np.random.default_rng(7))
    assert np.array_equal(ours, theirs) and (ours != X).sum() > 500


def test_seeded_gaussian_mutation_repairs_from_the_algorithms_random_state():
    from pymoo.core.problem import Problem

    from coilpath.turn.design.operators import SeededGaussianMutation

    problem = Problem(n_var=10, xl=GENE_LOWER, xu=GENE_UPPER)
    X = np.tile(GENE_UPPER, (100, 1))
    m = SeededGaussianMutation(sigma=0.05, prob_var=0.5)
    a = m._do(problem, X, random_state=np.random.default_rng(3))
    b = m._do(problem, X, random_state=np.random.default_rng(3))
    c = m._do(problem, X, random_state=np.random.default_rng(4))
    moved = a != X
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert moved.sum() > 200 and np.all(a[moved] < X[moved]) and np.all(a >= GENE_LOWER)  # redrawn inside
