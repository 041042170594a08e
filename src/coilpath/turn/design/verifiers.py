"""The exact verifications of a design run, in forked copies of this process beside the GA.

:func:`~coilpath.turn.design.ga.design_turnaround` without a ``map_fn`` evaluates its
population on this process's threads (the compiled batch) and verifies the S-curve baseline
and the winners exactly (:func:`~coilpath.turn.design.verify.verify_design`, seconds each).
:class:`Verifiers` runs those verifications in a few forked processes: the baseline's while
the GA runs, the winners' side by side at the end. Each verification is a pure function of
its arguments, so the results are the same wherever it runs.

The processes are forked when :class:`Verifiers` is made, before the GA starts a compiled
thread pool (:func:`fork_safe`). Where forking is not safe (not Linux, another Python thread
or numba's pool already running in this process, or a daemon process) the verifications run
in this process when their results are asked for, as before.

Examples
--------
>>> from coilpath.formation import Formation
>>> from coilpath.turn.design.genes import s_curve_design
>>> with Verifiers(Formation.uniform(8, 2.2, 0.3, 0.275), None, 0.5, n_procs=2) as v:
...     job = v.submit(s_curve_design())
...     round(job().length, 6)
13.621245
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable

from ...formation import Formation
from .constraints import DesignConstraints
from .genes import Design
from .verify import DesignEvaluation, verify_design

__all__ = ["Verifiers", "fork_safe"]


def fork_safe() -> bool:
    """Whether this process may fork: Linux, no other Python thread, no compiled thread pool yet, not a daemon.

    A fork copies only the calling thread. numba's thread pool (GNU OpenMP here) is not safe in
    a child forked after it started; BLAS pools are (they mend themselves at a fork).

    Examples
    --------
    >>> isinstance(fork_safe(), bool)
    True
    """
    import multiprocessing
    import threading

    if not sys.platform.startswith("linux") or multiprocessing.current_process().daemon:
        return False
    if threading.active_count() != 1:
        return False
    try:
        import numba
    except ImportError:  # pragma: no cover - no compiled threads without numba
        return True
    try:
        numba.threading_layer()  # raises until a parallel kernel has started the pool
    except ValueError:
        return True
    return False


class Verifiers:
    """Exact verifications of designs, in ``n_procs`` forked processes where that is safe.

    Parameters
    ----------
    formation : Formation
    constraints : DesignConstraints or None
    scan_step : float
        Lead-travel step of the clearance scan (m), as :func:`verify_design` takes it.
    n_procs : int
        Processes to fork (fewer than 2: none, everything in this process).

    Attributes
    ----------
    forked : bool
        Whether the verifications run in forked processes.
    """

    def __init__(
        self, formation: Formation, constraints: DesignConstraints | None, scan_step: float, n_procs: int
    ) -> None:
        self._verify = functools.partial(
            verify_design, formation=formation, constraints=constraints, scan_step=scan_step
        )
        self._pool = None
        if n_procs >= 2 and fork_safe():
            import multiprocessing

            self._pool = multiprocessing.get_context("fork").Pool(n_procs)

    @property
    def forked(self) -> bool:
        return self._pool is not None

    def submit(self, design: Design) -> Callable[[], DesignEvaluation]:
        """Start verifying ``design``; call the returned function for its result (it waits, or computes here)."""
        if self._pool is None:
            return functools.partial(self._verify, design)
        return self._pool.apply_async(self._verify, (design,)).get

    def run(self, design: Design) -> DesignEvaluation:
        """Verify ``design`` in this process (its share while the forked ones work)."""
        return self._verify(design)

    def close(self) -> None:
        """End the processes (their work is done or no longer wanted)."""
        if self._pool is not None:
            self._pool.terminate()
            self._pool.join()
            self._pool = None

    def __enter__(self) -> Verifiers:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
