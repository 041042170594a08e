"""The genetic turnaround designer: genes, fast and exact fitness, the GA (pymoo).

One abstraction per module:

* :mod:`~coilpath.turn.design.genes` — the 10-gene space of G1 arc chains from the
  entry to the exit, :func:`decode`, :class:`Design`, the S-curve as genes;
* :mod:`~coilpath.turn.design.constraints` — what a feasible design must satisfy
  (:class:`DesignConstraints`);
* :mod:`~coilpath.turn.design.tables` — curve tables and follower maps;
* :mod:`~coilpath.turn.design.fast` — the fast (tabulated) evaluation of designs and
  of population chunks (pure and picklable, for Dask);
* :mod:`~coilpath.turn.design.verify` — the exact verification, on the traversal
  engine of :mod:`coilpath.turn.traversal`;
* :mod:`~coilpath.turn.design.operators` — the paper's GA operators for pymoo;
* :mod:`~coilpath.turn.design.ga` — the pymoo problem, the algorithms and
  :func:`design_turnaround`.

Examples
--------
>>> from coilpath.turn.design import decode, s_curve_genes
>>> round(decode(s_curve_genes()).length, 6)
13.621245
"""

from .constraints import DesignConstraints, check_constraints
from .fast import (
    N_CONSTRAINTS,
    OBJECTIVES,
    ChunkResult,
    DesignContext,
    FastEvaluation,
    FastModel,
    evaluate_chunk,
    fast_evaluate,
    make_context,
)
from .ga import (
    ALGORITHMS,
    DesignProblem,
    DesignResult,
    MapFn,
    Progress,
    default_algorithm,
    design_cost,
    design_problem,
    design_turnaround,
    paper_algorithm,
)
from .genes import GENE_LOWER, GENE_NAMES, GENE_UPPER, N_GENES, Design, decode, s_curve_design, s_curve_genes
from .operators import (
    ElitistReplacement,
    RouletteWheelSelection,
    SCurveSampling,
    SeededGaussianMutation,
    feasibility_first_order,
    initial_population,
)
from .verify import DesignEvaluation, verify_design

__all__ = [
    "ALGORITHMS",
    "GENE_LOWER",
    "GENE_NAMES",
    "GENE_UPPER",
    "N_CONSTRAINTS",
    "N_GENES",
    "OBJECTIVES",
    "ChunkResult",
    "Design",
    "DesignConstraints",
    "DesignContext",
    "DesignEvaluation",
    "DesignProblem",
    "DesignResult",
    "ElitistReplacement",
    "FastEvaluation",
    "FastModel",
    "MapFn",
    "Progress",
    "RouletteWheelSelection",
    "SCurveSampling",
    "SeededGaussianMutation",
    "check_constraints",
    "decode",
    "default_algorithm",
    "design_cost",
    "design_problem",
    "design_turnaround",
    "evaluate_chunk",
    "fast_evaluate",
    "feasibility_first_order",
    "initial_population",
    "make_context",
    "paper_algorithm",
    "s_curve_design",
    "s_curve_genes",
    "verify_design",
]
