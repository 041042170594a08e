"""Operators of the paper's genetic algorithm for pymoo: selection, replacement, initial sampling.

One small class per operator, in the style of pymoo's own:

* :class:`RouletteWheelSelection` — fitness-proportionate selection under the
  feasibility-first rule;
* :class:`ElitistReplacement` — generational replacement keeping the best parents;
* :class:`SCurveSampling` — the initial population, uniform within the gene bounds
  plus S-curve variants (:func:`initial_population`);
* :class:`SeededGaussianMutation` — pymoo's Gaussian mutation with its bound repair drawn
  from the algorithm's random state (reproducible for a seed).

Examples
--------
>>> X = initial_population(5, seed=0, seeded_fraction=0.4)
>>> X.shape, bool(np.all(X >= GENE_LOWER) and np.all(X <= GENE_UPPER))
((5, 10), True)
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from pymoo.core.sampling import Sampling
from pymoo.core.selection import Selection
from pymoo.core.survival import Survival
from pymoo.core.variable import get
from pymoo.operators.mutation.gauss import GaussianMutation
from pymoo.operators.repair.bounds_repair import repair_random_init

from .genes import GENE_LOWER, GENE_UPPER, N_GENES, s_curve_genes

__all__ = [
    "ElitistReplacement",
    "RouletteWheelSelection",
    "SCurveSampling",
    "SeededGaussianMutation",
    "feasibility_first_order",
    "initial_population",
]

FloatArray = NDArray[np.float64]


def feasibility_first_order(F: FloatArray, cv: FloatArray) -> NDArray[np.intp]:
    """Indices best first: feasible by objective, then infeasible by constraint violation.

    Examples
    --------
    >>> feasibility_first_order(np.array([[3.0], [1.0], [0.5]]), np.array([0.0, 0.0, 2.0])).tolist()
    [1, 0, 2]
    """
    return np.lexsort((F[:, 0], cv))


class RouletteWheelSelection(Selection):
    """Fitness-proportionate (roulette-wheel) selection, as in the paper.

    Fitness under pymoo's feasibility-first rule (single objective, minimised): a
    feasible individual gets ``w = (f_worst − f) + 0.05 (f_worst − f_best) + ε`` (linear
    scaling, so the worst feasible still has a slice); an infeasible one gets
    ``w_floor · cv_min / cv`` with ``w_floor`` below the smallest feasible weight, so
    every feasible individual outweighs every infeasible one. Parents are drawn with
    replacement with probability ``w / Σw``.

    Examples
    --------
    >>> from pymoo.core.population import Population
    >>> pop = Population.new(X=np.zeros((3, 10)), F=np.array([[1.0], [2.0], [3.0]]), CV=np.zeros((3, 1)))
    >>> idx = RouletteWheelSelection().do(None, pop, 1000, 1, to_pop=False, random_state=np.random.default_rng(0))
    >>> np.bincount(idx.ravel()).tolist()  # weights 2.1 : 1.1 : 0.1
    [615, 352, 33]
    """

    def _do(self, problem, pop, n_select, n_parents, *args, random_state=None, **kwargs):
        F, cv = pop.get("F", "CV")  # one pass over the individuals
        F, cv = F[:, 0].astype(float), cv[:, 0].astype(float)
        feas = cv <= 0.0
        w = np.zeros(len(pop))
        floor = 1.0
        if feas.any():
            f = F[feas]
            span = float(f.max() - f.min())
            wf = (f.max() - f) + 0.05 * span + 1e-12 * (1.0 + abs(float(f.max())))
            w[feas] = wf
            floor = 0.5 * float(wf.min())
        if (~feas).any():
            c = cv[~feas]
            w[~feas] = floor * float(c.min()) / c
        p = w / w.sum()
        idx = random_state.choice(len(pop), size=n_select * n_parents, replace=True, p=p)
        return idx.reshape(n_select, n_parents)


class ElitistReplacement(Survival):
    """Generational replacement with elitism (the paper): the offspring replace the
    parents, except that the ``n_elite`` best parents (feasibility first) survive.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> from pymoo.core.population import Population
    >>> from pymoo.core.problem import Problem
    >>> pop = Population.new(X=np.zeros((4, 10)), F=np.array([[2.0], [1.0], [5.0], [3.0]]), CV=np.zeros((4, 1)))
    >>> out = ElitistReplacement().do(Problem(n_var=10), pop, n_survive=2, algorithm=SimpleNamespace(pop=pop[:2]))
    >>> out.get("F").ravel().tolist()  # the best parent, then the best offspring
    [1.0, 3.0]
    """

    def __init__(self, n_elite: int = 1) -> None:
        super().__init__(filter_infeasible=False)
        self.n_elite = int(n_elite)

    def _do(self, problem, pop, *args, n_survive=None, algorithm=None, **kwargs):
        n_par = len(algorithm.pop) if algorithm is not None and algorithm.pop is not None else 0
        F, cv = pop.get("F", "CV")  # one pass over the individuals
        cv = cv[:, 0]
        if n_par == 0 or n_par >= len(pop):  # initial population
            return pop[feasibility_first_order(F, cv)[:n_survive]]
        par = np.arange(n_par)
        off = np.arange(n_par, len(pop))
        elite = par[feasibility_first_order(F[par], cv[par])[: self.n_elite]]
        rest = off[feasibility_first_order(F[off], cv[off])[: max(n_survive - elite.size, 0)]]
        keep = np.concatenate((elite, rest))
        if keep.size < n_survive:  # too few offspring: fill with the next best parents
            more = [i for i in par[feasibility_first_order(F[par], cv[par])] if i not in set(elite)]
            keep = np.concatenate((keep, np.array(more[: n_survive - keep.size], dtype=np.intp)))
        return pop[keep]


def initial_population(
    n: int, seed: int, *, pitch: float = 1.7, turn_radius: float = 4.5, seeded_fraction: float = 0.1
) -> FloatArray:
    """Initial genes: uniform random within the bounds, plus a fraction of S-curve variants.

    The variants are :func:`s_curve_genes` for random ``k = r1/r2`` in [0.5, 4] and
    ``R'/R`` in [0.9, 1] (``numpy.random.default_rng(seed)``, so deterministic); they give
    the feasibility-first search feasible individuals from the start (random curves
    are rarely traversable).

    Returns
    -------
    ndarray, shape (n, 10)

    Examples
    --------
    >>> X = initial_population(10, seed=0)
    >>> X.shape, round(float(X[0, 0]), 3)  # one S-curve variant first (10 %), R'/R in [0.9, 1]
    ((10, 10), 0.923)
    """
    rng = np.random.default_rng(seed)
    X = GENE_LOWER + rng.random((n, N_GENES)) * (GENE_UPPER - GENE_LOWER)
    k = round(seeded_fraction * n)
    for i in range(k):
        ratio = float(np.exp(rng.uniform(math.log(0.5), math.log(4.0))))
        frac = float(rng.uniform(0.9, 1.0))
        X[i] = s_curve_genes(pitch, turn_radius, ratio, frac * turn_radius)
    return X


class SCurveSampling(Sampling):
    """Initial sampling of :func:`initial_population`: deterministic in its own ``seed``.

    Parameters
    ----------
    seed : int
    pitch, turn_radius : float
        m.
    seeded_fraction : float
        Fraction of S-curve variants.

    Examples
    --------
    >>> from pymoo.core.problem import Problem
    >>> pop = SCurveSampling(3).do(Problem(n_var=10, xl=GENE_LOWER, xu=GENE_UPPER), 4)
    >>> bool(np.array_equal(pop.get("X"), initial_population(4, 3)))
    True
    """

    def __init__(
        self, seed: int, *, pitch: float = 1.7, turn_radius: float = 4.5, seeded_fraction: float = 0.1
    ) -> None:
        super().__init__()
        self.seed, self.pitch, self.turn_radius, self.seeded_fraction = seed, pitch, turn_radius, seeded_fraction

    def _do(self, problem, n_samples, *args, random_state=None, **kwargs):
        # pymoo's random state is not used: the same seed gives the same population as initial_population.
        return initial_population(
            n_samples, self.seed, pitch=self.pitch, turn_radius=self.turn_radius, seeded_fraction=self.seeded_fraction
        )


class SeededGaussianMutation(GaussianMutation):
    """pymoo's Gaussian mutation, its bound repair drawn from the algorithm's random state.

    A gene mutated outside its bounds is redrawn uniformly between the bound and its parent's
    value. pymoo 0.6.2's ``mut_gauss`` makes that draw with a new, unseeded generator (it calls
    ``repair_random_init`` without its ``random_state``), so a run was not the same twice for a
    seed once a gene left its bounds (a 1000 × 12 run, generation 7 on). Here the draw comes
    from the random state pymoo hands the operator; everything else is ``mut_gauss``, step for
    step.

    Examples
    --------
    >>> from pymoo.core.problem import Problem
    >>> problem = Problem(n_var=10, xl=GENE_LOWER, xu=GENE_UPPER)
    >>> X = np.tile(GENE_UPPER, (200, 1))  # every mutation upwards leaves the bounds
    >>> m = SeededGaussianMutation(sigma=0.05, prob_var=0.5)
    >>> a, b = (m._do(problem, X, random_state=np.random.default_rng(1)) for _ in range(2))
    >>> bool(np.array_equal(a, b)), bool(np.all((a >= GENE_LOWER) & (a <= GENE_UPPER)))
    (True, True)
    """

    def _do(self, problem, X, random_state=None, **kwargs):
        X = X.astype(float)
        sigma = get(self.sigma, size=len(X))
        prob = self.get_prob_var(problem, size=len(X))
        xl, xu = problem.xl, problem.xu
        n_var = X.shape[1]
        mut = random_state.random(X.shape) < prob[:, None]
        Xp = np.full(X.shape, np.inf)
        Xp[:, :] = X
        lo = np.repeat(xl[None, :], X.shape[0], axis=0)[mut]
        hi = np.repeat(xu[None, :], X.shape[0], axis=0)[mut]
        sig = sigma[:, None].repeat(n_var, axis=1)[mut]
        Xp[mut] = random_state.normal(X[mut], sig * (hi - lo))
        return repair_random_init(Xp, X, xl, xu, random_state=random_state)
