"""The genetic algorithm of the turnaround designer (pymoo): problem, algorithms, run and result.

:func:`design_turnaround` builds the :class:`~coilpath.turn.design.fast.DesignContext`,
runs pymoo's ``minimize`` on :class:`DesignProblem` (population chunks evaluated by
:func:`~coilpath.turn.design.fast.evaluate_chunk`, in process or through ``map_fn``),
then verifies the best distinct candidates and the S-curve baseline exactly
(:func:`~coilpath.turn.design.verify.verify_design`).

Examples
--------
>>> from coilpath.turn.design.fast import make_context
>>> problem = DesignProblem(make_context())
>>> problem.n_var, problem.n_obj, problem.n_ieq_constr
(10, 1, 7)
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.algorithms.soo.nonconvex.ga import GA
from pymoo.core.callback import Callback
from pymoo.core.problem import Problem
from pymoo.operators.crossover.pntx import TwoPointCrossover
from pymoo.operators.crossover.sbx import SBX
from pymoo.operators.mutation.pm import PM
from pymoo.optimize import minimize
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

from ...budget import Cost, arguments, check_workers, require, same_parameters
from ...errors import InputError
from ...formation import Formation, bench_dragon
from ..geometry import Turnaround
from . import fast
from .constraints import DesignConstraints
from .fast import DesignContext, FastEvaluation, FastModel, evaluate_chunk, fast_evaluate, make_context
from .genes import GENE_LOWER, GENE_UPPER, N_GENES, Design, decode, s_curve_design
from .operators import (
    ElitistReplacement,
    RouletteWheelSelection,
    SCurveSampling,
    SeededGaussianMutation,
    feasibility_first_order,
)
from .verifiers import Verifiers, fork_safe
from .verify import DesignEvaluation, verify_design

__all__ = [
    "ALGORITHMS",
    "DesignProblem",
    "DesignResult",
    "MapFn",
    "Progress",
    "default_algorithm",
    "design_cost",
    "design_problem",
    "design_turnaround",
    "paper_algorithm",
]

FloatArray = NDArray[np.float64]

#: The algorithms of :func:`design_turnaround`.
ALGORITHMS = ("paper", "default")

#: ``map_fn(func, chunks)``: evaluates ``func`` on every chunk, results in order.
MapFn = Callable[[Callable[..., fast.ChunkResult], list], Iterable[fast.ChunkResult]]


class DesignProblem(Problem):
    """The design problem for pymoo: 10 real genes, 1 or 2 objectives, 7 inequality constraints.

    ``map_fn(func, chunks)`` (e.g. ``concurrent.futures.Executor.map`` or a Dask client's
    map + gather, order-preserving) evaluates :func:`evaluate_chunk` over population
    chunks; default: in process.

    Examples
    --------
    >>> from coilpath.turn.design.fast import make_context
    >>> from coilpath.turn.design.genes import s_curve_genes
    >>> F, G = DesignProblem(make_context()).evaluate(s_curve_genes()[None], return_values_of=["F", "G"])
    >>> round(float(F[0, 0]), 6), bool((G <= 0).all())
    (13.621245, True)
    """

    def __init__(self, ctx: DesignContext, map_fn: MapFn | None = None, chunk_size: int = 64) -> None:
        super().__init__(
            n_var=N_GENES, n_obj=ctx.n_objectives, n_ieq_constr=fast.N_CONSTRAINTS, xl=GENE_LOWER, xu=GENE_UPPER
        )
        self.ctx = ctx
        self.map_fn = map_fn
        self.chunk_size = int(chunk_size)
        self.n_evaluated = 0

    def _evaluate(self, x, out, *args, **kwargs):
        X = np.clip(np.asarray(x, dtype=float), GENE_LOWER, GENE_UPPER)
        chunks = [X[i : i + self.chunk_size] for i in range(0, X.shape[0], self.chunk_size)]
        if self.map_fn is None:  # in process: one compiled batch on all cores (the same numbers as chunks)
            res = [evaluate_chunk(X, self.ctx)]
        else:
            res = list(self.map_fn(functools.partial(evaluate_chunk, ctx=self.ctx), chunks))
        out["F"] = np.vstack([r.F for r in res])
        out["G"] = np.vstack([r.G for r in res])
        self.n_evaluated += X.shape[0]


def design_problem(ctx: DesignContext, map_fn: MapFn | None = None) -> DesignProblem:
    """The pymoo :class:`~pymoo.core.problem.Problem` of a context.

    Examples
    --------
    >>> from coilpath.turn.design.fast import make_context
    >>> design_problem(make_context(objective="pareto")).n_obj
    2
    """
    return DesignProblem(ctx, map_fn)


def paper_algorithm(pop_size: int, sampling=None) -> GA:
    """The paper's GA: roulette wheel, two-point crossover (p = 0.9), Gaussian mutation, one elite.

    Examples
    --------
    >>> type(paper_algorithm(10).mating.selection).__name__
    'RouletteWheelSelection'
    """
    return GA(
        pop_size=pop_size,
        sampling=sampling,
        selection=RouletteWheelSelection(),
        crossover=TwoPointCrossover(prob=0.9),
        mutation=SeededGaussianMutation(sigma=0.05, prob=0.1),  # pymoo's, its bound repair seeded
        survival=ElitistReplacement(n_elite=1),
        eliminate_duplicates=False,
    )


def default_algorithm(pop_size: int, n_obj: int, sampling=None) -> GA | NSGA2:
    """pymoo's GA (one objective) or NSGA-II (two): SBX η = 15, polynomial mutation η = 20.

    Examples
    --------
    >>> type(default_algorithm(10, 2)).__name__
    'NSGA2'
    """
    operators = {"crossover": SBX(prob=0.9, eta=15), "mutation": PM(eta=20), "eliminate_duplicates": True}
    return (NSGA2 if n_obj == 2 else GA)(pop_size=pop_size, sampling=sampling, **operators)


@dataclass(frozen=True)
class Progress:
    """What the per-generation callback receives.

    Attributes
    ----------
    generation, n_generations : int
        1-based generation and the total.
    best, mean : float
        Best and mean fitness of the feasible individuals in natural units (turn length in
        m for ``length``/``pareto``, admissible lead speed in m/s for ``speed``); NaN if none
        is feasible yet.
    n_feasible : int
    n_evaluations : int
        Evaluations so far.
    best_genes : tuple of floats
        Genes of the best individual (feasibility first), or () if unknown.

    Examples
    --------
    >>> seen = []
    >>> from coilpath.formation import Formation, bench_dragon
    >>> _ = design_turnaround(Formation(bench_dragon().bodies[:12]), population=4, generations=2, n_verify=1,
    ...                       scan_step=0.5, callback=seen.append)
    >>> [(p.generation, p.n_generations, p.n_evaluations) for p in seen]
    [(1, 2, 4), (2, 2, 8)]
    """

    generation: int
    n_generations: int
    best: float
    mean: float
    n_feasible: int
    n_evaluations: int
    best_genes: tuple[float, ...]


def _natural(ctx: DesignContext, F: FloatArray) -> FloatArray:
    """Objective 0 in natural units (length m, or admissible speed m/s)."""
    return -F[:, 0] if ctx.objective == "speed" else F[:, 0]


class _Recorder(Callback):
    def __init__(self, ctx: DesignContext, n_gen: int, user: Callable[[Progress], Any] | None) -> None:
        super().__init__()
        self.ctx, self.n_gen, self.user = ctx, n_gen, user
        self.best: list[float] = []
        self.mean: list[float] = []
        self.genes: list[tuple[float, ...]] = []
        self.n_feasible: list[int] = []

    def notify(self, algorithm) -> None:
        pop = algorithm.pop
        F, cv, X = pop.get("F", "CV", "X")  # one pass over the individuals
        cv = cv[:, 0]
        feas = cv <= 0
        order = feasibility_first_order(F, cv)
        nat = _natural(self.ctx, F)
        if feas.any():
            b = float(nat[order[0]])
            m = float(np.mean(nat[feas]))
        else:
            b = m = math.nan
        self.best.append(b)
        self.mean.append(m)
        self.genes.append(tuple(float(v) for v in X[order[0]]))
        self.n_feasible.append(int(feas.sum()))
        if self.user is not None:
            self.user(
                Progress(
                    generation=len(self.best),
                    n_generations=self.n_gen,
                    best=b,
                    mean=m,
                    n_feasible=int(feas.sum()),
                    n_evaluations=int(algorithm.evaluator.n_eval),
                    best_genes=self.genes[-1],
                )
            )


def _dominates(a: DesignEvaluation, b: DesignEvaluation) -> bool:
    """``a`` is shorter and at least as fast as ``b``, or faster and no longer (and feasible)."""
    if not a.feasible:
        return False
    return (a.length < b.length and a.admissible_speed >= b.admissible_speed) or (
        a.admissible_speed > b.admissible_speed and a.length <= b.length
    )


def _snapshot_generations(n: int, k: int = 6) -> list[int]:
    g = np.unique(np.round(np.geomspace(1, n, min(k, n))).astype(int))
    return [int(x) for x in g]


@dataclass(frozen=True)
class DesignResult:
    """Result of :func:`design_turnaround`.

    Attributes
    ----------
    best : DesignEvaluation
        The chosen design, re-verified exactly.
    best_fast : FastEvaluation
        Its fast evaluation (the GA's view).
    baseline : DesignEvaluation
        The two-arc S-curve (k = 2, R' = R), evaluated exactly the same way.
    baseline_fast : FastEvaluation
    verified : tuple of DesignEvaluation
        Every candidate verified exactly (best first as chosen).
    history_best, history_mean : tuple of floats
        Best and mean feasible fitness per generation (natural units, see :class:`Progress`).
    history_feasible : tuple of ints
        Feasible individuals per generation.
    generation_best : tuple of tuples
        Best genes of every generation.
    snapshots : tuple of (int, ndarray (M, 2))
        Best curve of several generations (the paper's Fig. 8).
    front : ndarray, shape (K, 2) or None
        ``pareto``: the feasible non-dominated ``(length m, admissible speed m/s)`` of the last
        population (fast evaluation).
    settings : dict
        Inputs of the run.
    n_evaluations : int

    Examples
    --------
    >>> from coilpath.formation import Formation, bench_dragon
    >>> f = Formation(bench_dragon().bodies[:12])
    >>> r = design_turnaround(f, population=4, generations=1, n_verify=1, scan_step=0.5)
    >>> sorted(r.summary())[:4], round(r.baseline.length, 6)
    (['baseline_s_curve', 'best', 'best_fast', 'dominates_baseline'], 13.621245)
    """

    best: DesignEvaluation
    best_fast: FastEvaluation
    baseline: DesignEvaluation
    baseline_fast: FastEvaluation
    verified: tuple[DesignEvaluation, ...]
    history_best: tuple[float, ...]
    history_mean: tuple[float, ...]
    history_feasible: tuple[int, ...]
    generation_best: tuple[tuple[float, ...], ...]
    snapshots: tuple[tuple[int, FloatArray], ...] = field(repr=False)
    front: FloatArray | None = field(repr=False)
    settings: dict = field(repr=False)
    n_evaluations: int = 0

    @property
    def dominates_baseline(self) -> bool:
        """Whether the best design dominates the S-curve (exact values)."""
        return _dominates(self.best, self.baseline)

    def summary(self) -> dict:
        """Plain-number summary (the ``--json`` object)."""

        def finite(x):
            return None if not math.isfinite(x) else x

        return {
            "settings": dict(self.settings),
            "best": {**self.best.summary(), "design": self.best.design.summary()},
            "best_fast": {
                "length_m": self.best_fast.length,
                "peak_ratio": self.best_fast.peak_ratio,
                "min_clearance_m": self.best_fast.min_clearance,
            },
            "baseline_s_curve": self.baseline.summary(),
            "dominates_baseline": self.dominates_baseline,
            "history": {
                "best": [finite(x) for x in self.history_best],
                "mean": [finite(x) for x in self.history_mean],
                "feasible": list(self.history_feasible),
            },
            "n_evaluations": self.n_evaluations,
            "n_verified": len(self.verified),
        }


def _baseline_design(turn: Turnaround) -> Design:
    """The S-curve ``turn`` as a design (the GA's baseline)."""
    return s_curve_design(turn.pitch, turn.turn_radius, turn.ratio, turn.entry_radius)


# Exact evaluations of S-curve baselines, by (turn, formation, constraints, scan_step): each a pure
# function of its key, so memoised (at most _N_BASELINES, the oldest dropped first).
_BASELINES: dict = {}
_N_BASELINES = 8


def _remember(key, value: DesignEvaluation) -> DesignEvaluation:
    if len(_BASELINES) >= _N_BASELINES:
        del _BASELINES[next(iter(_BASELINES))]
    _BASELINES[key] = value
    return value


def _verified_baseline(turn, formation, constraints, scan_step) -> DesignEvaluation:
    """Exact evaluation of the S-curve baseline (memoised: a pure function of its arguments)."""
    key = (turn, formation, constraints, scan_step)
    if key not in _BASELINES:
        _remember(key, verify_design(_baseline_design(turn), formation, constraints, scan_step=scan_step))
    return _BASELINES[key]


def _verify_all(designs, turn, formation, constraints, scan_step, map_fn):
    """The exact verification of ``designs`` and of the S-curve baseline; through ``map_fn`` when given.

    One task per design (each a pure function of its arguments, so the result is the same
    whichever worker computes it); the baseline joins them unless it is memoised already.
    """
    if map_fn is None:
        verified = [verify_design(d, formation, constraints, scan_step=scan_step) for d in designs]
        return verified, _verified_baseline(turn, formation, constraints, scan_step)
    key = (turn, formation, constraints, scan_step)
    known = _BASELINES.get(key)
    todo = list(designs) if known is not None else [*designs, _baseline_design(turn)]
    verify = functools.partial(verify_design, formation=formation, constraints=constraints, scan_step=scan_step)
    out = list(map_fn(verify, todo))
    if known is not None:
        return out, known
    return out[:-1], _remember(key, out[-1])


# Measured on the 2-core machine of docs/performance.md (2026-12-15, the 223-body echelon): the compiled
# batch (turn/design/_batch_kernel.py) costs ~0.9-1.1 ms of CPU per evolved design, shared by the cores
# (the GA's own operators ~0.1 ms more); 1.5 ms keeps a loaded machine in range. The fixed part: the
# context, the exact verification of the baseline and the winners (~3 s each, side by side in forked
# processes) and the figures. Both grow with the formation.
_SECONDS_PER_EVALUATION = 0.0015
# With agility or probability constraints each design is evaluated on its own, on one thread (3.7 ms
# per evaluation with everything, measured before the batch; 6 ms keeps a loaded machine in range).
_SECONDS_PER_DESIGN = 0.006
_SECONDS_FIXED = 12.0
_REFERENCE_HANDLES = 224
# With sigma > 0 (measured at load ~5 on the 2 cores, 2026-12-15, rounded): a fast evaluation
# costs ~0.12 s more (the bound on the sampled chains, numpy: 20x the compiled fitness), and the
# exact bound over a default traversal (3,933 instants, ~460 near pairs each) with its Monte
# Carlo ~40 s per verified design.
_PROBABILITY_EVALUATION_FACTOR = 20.0
_PROBABILITY_VERIFY_SECONDS = 40.0
# Genes, objectives, constraints and the copies pymoo keeps of them, per individual.
_BYTES_PER_INDIVIDUAL = 4096.0


def _check_int(name: str, value: Any, lo: int) -> int:
    if isinstance(value, bool) or int(value) != value or value < lo:
        raise InputError(name, f"an integer >= {lo}", value)
    return int(value)


def design_turnaround(
    formation: Formation | None = None,
    turn: Turnaround | None = None,
    constraints: DesignConstraints | None = None,
    *,
    objective: str = "length",
    algorithm: str = "paper",
    population: int = 1000,
    generations: int = 50,
    seed: int = 0,
    model: FastModel | None = None,
    callback: Callable[[Progress], Any] | None = None,
    map_fn: MapFn | None = None,
    n_verify: int = 3,
    scan_step: float = 0.1,
    seeded_fraction: float = 0.1,
    workers: int = 1,
) -> DesignResult:
    """Design a turnaround curve with a genetic algorithm (pymoo) and verify it exactly.

    Parameters
    ----------
    formation : Formation, optional
        Default: the 223-agent echelon (bodies 1.. must be identical).
    turn : Turnaround, optional
        The S-curve of the space (:func:`coilpath.turn.geometry.s_curve`): the designs
        fit its pitch and turning radius, the initial population holds variants of it,
        and the result compares the best design with it. Default: the contest's.
    constraints : DesignConstraints, optional
        Speed limit, lead speed and clearance margin of a feasible design, used by the
        fast evaluation and again by the exact verification of the winners; default
        :class:`~coilpath.turn.design.constraints.DesignConstraints`.
    objective : {"length", "speed", "pareto"}
        Minimise the turn length, maximise the admissible lead speed, or both (NSGA-II
        front; with ``algorithm="paper"`` the paper's GA is single-objective, so
        ``pareto`` always uses NSGA-II).
    algorithm : {"paper", "default"}
        ``paper``: roulette-wheel selection, two-point crossover (p = 0.9), Gaussian
        mutation (σ = 5 % of the range, p = 0.1 per gene), generational replacement with
        one elite. ``default``: pymoo's GA (binary tournament on feasibility first, SBX
        η = 15, polynomial mutation η = 20, (μ + λ) survival) or NSGA-II.
    population : int, default 1000
        >= 2.
    generations : int, default 50
        >= 1 (the initial population is generation 1).
    seed : int, default 0
        Same seed → the same result, bit for bit (the evaluation is deterministic).
    callback : callable, optional
        Called with a :class:`Progress` after every generation.
    map_fn : callable, optional
        ``map_fn(func, chunks)`` evaluating population chunks (order-preserving), e.g.
        ``ProcessPoolExecutor(2).map``; default in process.
    n_verify : int, default 3
        Best distinct candidates (fast, feasibility first) verified exactly; the best
        exactly feasible one is returned.
    scan_step : float, default 0.1
        Lead-travel step of the exact clearance scan (m).
    model : FastModel, optional
        Scope and resolution of the fast evaluation (:class:`~coilpath.turn.design.fast.FastModel`).
    workers : int, default 1
        With ``workers > 1`` and no ``map_fn``, chunks are evaluated in a
        :class:`concurrent.futures.ProcessPoolExecutor` of that many processes (the
        result is bit for bit the same as in process).
    seeded_fraction : float, default 0.1
        Fraction of the initial population that are S-curve variants
        (:func:`~coilpath.turn.design.operators.initial_population`); 0 for a purely
        random start as in the paper.

    Returns
    -------
    DesignResult

    Raises
    ------
    InputError
        ``population < 2``, ``generations < 1``, an unknown objective or algorithm, or
        another parameter out of range.
    BudgetError
        If :func:`design_cost` does not fit the budget in force (:mod:`coilpath.budget`).

    Examples
    --------
    >>> from coilpath.formation import Formation, bench_dragon
    >>> f = Formation(bench_dragon().bodies[:12])  # a short chain: the example runs in well under a second
    >>> r = design_turnaround(f, population=4, generations=1, seed=0, n_verify=1, scan_step=0.5, seeded_fraction=0.5)
    >>> r.best.feasible, r.n_evaluations, round(r.best.length, 6), r.dominates_baseline
    (True, 4, 12.664365, True)
    """
    pop = _check_int("population", population, 2)
    gens = _check_int("generations", generations, 1)
    n_verify = _check_int("n_verify", n_verify, 1)
    seed = _check_int("seed", seed, 0)
    if objective not in fast.OBJECTIVES:
        raise InputError("objective", "one of 'length', 'speed', 'pareto'", objective)
    if algorithm not in ALGORITHMS:
        raise InputError("algorithm", "one of 'paper', 'default'", algorithm)
    formation = bench_dragon() if formation is None else formation
    workers = _check_int("workers", workers, 1)
    require(design_cost(formation, population=pop, generations=gens, workers=workers, n_verify=n_verify))
    ctx = make_context(formation, turn, constraints, objective=objective, model=model)
    if ctx.limits.probabilistic:
        # The fast model bounds the bodies around the turn only: the rest (the in- and out-spiral
        # turns side by side) is calibrated once on the S-curve, exact minus fast (the GA's view;
        # every winner's bound is computed exactly over the whole formation and traversal).
        base = _verified_baseline(ctx.turn, formation, ctx.limits, scan_step)
        region = fast_evaluate(_baseline_design(ctx.turn), ctx).peak_bound
        floor = max(0.0, base.probability.peak_bound - region) if region < 1.0 else 0.0
        ctx = dataclasses.replace(ctx, probability_floor=floor)
    run = functools.partial(
        _run,
        ctx,
        formation,
        algorithm=algorithm,
        population=pop,
        generations=gens,
        seed=seed,
        callback=callback,
        n_verify=n_verify,
        scan_step=scan_step,
        seeded_fraction=seeded_fraction,
    )
    if workers > 1 and map_fn is None:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        check_workers(workers)  # processes on this machine: a bounded number that fits in memory
        # Forked only before numba's thread pool exists (a child forked after it could hang in its batch).
        start = multiprocessing.get_context("fork" if fork_safe() else "spawn")
        with ProcessPoolExecutor(workers, mp_context=start) as pool:
            return run(map_fn=pool.map)
    if map_fn is None:  # the population on this process's threads, the verifications in forked copies of it
        with Verifiers(formation, ctx.limits, scan_step, min(_cpu_count(), n_verify + 1)) as verifiers:
            return run(map_fn=None, verifiers=verifiers)
    return run(map_fn=map_fn)


def _cpu_count() -> int:
    import os

    return os.cpu_count() or 1


@same_parameters(design_turnaround)
def design_cost(*args, **kwargs) -> Cost:
    """What :func:`design_turnaround` would cost, without running it; it takes the same parameters.

    Returns
    -------
    Cost
        ``population × generations`` fast evaluations shared by the cores (or the ``workers``
        where there are more of them), plus
        the tables and the exact verification of ``n_verify`` winners; ``field`` is
        whichever of ``population`` and ``generations`` is the larger factor.

    Examples
    --------
    >>> c = design_cost(population=1000, generations=50, workers=64)  # e.g. 64 Dask workers
    >>> round(c.seconds), c.field
    (13, 'population')
    """
    kw = arguments(design_turnaround, args, kwargs)
    pop = _check_int("population", kw["population"], 2)
    gens = _check_int("generations", kw["generations"], 1)
    workers = _check_int("workers", kw["workers"], 1)
    n_verify = _check_int("n_verify", kw["n_verify"], 1)
    formation = kw["formation"]
    n_handles = (bench_dragon() if formation is None else formation).n_handles
    scale = n_handles / _REFERENCE_HANDLES
    n_eval = float(pop) * float(gens)
    c = kw["constraints"]
    per_eval, per_verify = _SECONDS_PER_EVALUATION, _SECONDS_FIXED / 4.0
    # The population is evaluated on every core of this machine (the compiled batch's threads), or by
    # `workers` processes or Dask workers where there are more of them.
    parallel = max(workers, _cpu_count())
    if isinstance(c, DesignConstraints) and (c.agile or c.probabilistic):
        per_eval, parallel = _SECONDS_PER_DESIGN, workers
    if isinstance(c, DesignConstraints) and c.probabilistic:
        per_eval *= _PROBABILITY_EVALUATION_FACTOR
        per_verify += _PROBABILITY_VERIFY_SECONDS
    seconds = scale * (per_verify * (1.0 + n_verify) + n_eval * per_eval / parallel)
    return Cost(
        bytes=float(pop) * _BYTES_PER_INDIVIDUAL,
        seconds=seconds,
        what=f"a GA of {pop:,} designs × {gens:,} generations",
        field="population" if pop >= gens else "generations",
    )


def _run(
    ctx: DesignContext,
    formation: Formation,
    *,
    algorithm: str,
    population: int,
    generations: int,
    seed: int,
    callback: Callable[[Progress], Any] | None,
    map_fn: MapFn | None,
    n_verify: int,
    scan_step: float,
    seeded_fraction: float,
    verifiers: Verifiers | None = None,
) -> DesignResult:
    """The GA on a validated context, then the exact verification (see :func:`design_turnaround`)."""
    pop, gens, objective = population, generations, ctx.objective
    limits = ctx.limits
    key = (ctx.turn, formation, limits, scan_step)
    forked = verifiers is not None and verifiers.forked
    # The S-curve baseline's verification runs in a forked process beside the GA.
    base_job = verifiers.submit(_baseline_design(ctx.turn)) if forked and key not in _BASELINES else None
    problem = DesignProblem(ctx, map_fn)
    X0 = SCurveSampling(seed, pitch=ctx.pitch, turn_radius=ctx.turn_radius, seeded_fraction=seeded_fraction)
    if algorithm == "paper" and ctx.n_objectives == 1:
        alg = paper_algorithm(pop, X0)
    else:
        alg = default_algorithm(pop, ctx.n_objectives, X0)
    rec = _Recorder(ctx, gens, callback)
    res = minimize(problem, alg, ("n_gen", gens), seed=seed, callback=rec, verbose=False, save_history=False)
    final = res.algorithm.pop
    F, cv, X = final.get("F"), final.get("CV")[:, 0], final.get("X")
    front = None
    if ctx.n_objectives == 2:
        feas = np.flatnonzero(cv <= 0)
        if feas.size:
            nd = feas[NonDominatedSorting().do(F[feas], only_non_dominated_front=True)]
            nd = nd[np.argsort(F[nd, 0], kind="stable")]
            front = np.column_stack((F[nd, 0], -F[nd, 1]))
            pick = np.unique(np.round(np.linspace(0, nd.size - 1, min(n_verify, nd.size))).astype(int))
            order = nd[pick]
        else:
            order = np.argsort(cv, kind="stable")
    else:
        order = feasibility_first_order(F, cv)
    cands: list[FloatArray] = []
    for i in order:
        if not any(np.array_equal(X[i], c) for c in cands):
            cands.append(X[i])
        if len(cands) >= n_verify:
            break
    designs = [decode(c, pitch=ctx.pitch, turn_radius=ctx.turn_radius) for c in cands]
    if forked:  # the winners side by side: the first here, the others in the forked processes
        jobs = [verifiers.submit(d) for d in designs[1:]]
        verified = [verifiers.run(designs[0])] + [job() for job in jobs]
        baseline = _remember(key, base_job()) if base_job is not None else _verified_baseline(*key)
    else:
        verified, baseline = _verify_all(designs, ctx.turn, formation, limits, scan_step, map_fn)
    feasible = [v for v in verified if v.feasible]
    if feasible:
        if objective == "speed":
            best = max(feasible, key=lambda v: v.admissible_speed)
        else:
            best = min(feasible, key=lambda v: v.length)
    else:
        best = verified[0]
    if objective == "pareto":
        dom = [v for v in feasible if _dominates(v, baseline)]
        if dom:
            best = min(dom, key=lambda v: v.length)
    snaps = tuple(
        (g, decode(rec.genes[g - 1], pitch=ctx.pitch, turn_radius=ctx.turn_radius).polyline(300))
        for g in _snapshot_generations(len(rec.genes))
    )
    settings = {
        "pitch_m": ctx.pitch,
        "turn_radius_m": ctx.turn_radius,
        "speed_limit_mps": ctx.speed_limit,
        "lead_speed_mps": ctx.lead_speed,
        "objective": objective,
        "algorithm": algorithm,
        "population": pop,
        "generations": gens,
        "seed": seed,
        "constraints": {k: v for k, v in dataclasses.asdict(limits).items()},
    }
    return DesignResult(
        best=best,
        best_fast=fast_evaluate(best.design, ctx),
        baseline=baseline,
        baseline_fast=fast_evaluate(baseline.design, ctx),
        verified=tuple([best] + [v for v in verified if v is not best]),
        history_best=tuple(rec.best),
        history_mean=tuple(rec.mean),
        history_feasible=tuple(rec.n_feasible),
        generation_best=tuple(rec.genes),
        snapshots=snaps,
        front=front,
        settings=settings,
        n_evaluations=int(problem.n_evaluated),
    )
