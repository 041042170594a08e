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
>>> with Verifiers(Formation.uniform(4, 2.2, 0.3, 0.275), None, 1.0, n_procs=2) as v:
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
            from concurrent.futures import ProcessPoolExecutor

            # A process that dies fails its job (BrokenProcessPool) instead of leaving it waiting, and
            # none is forked again later; the no-op forks them all now, before the GA's threads exist.
            fork = multiprocessing.get_context("fork")
            self._pool = ProcessPoolExecutor(n_procs, mp_context=fork, initializer=_default_signals)
            self._pool.submit(int).result()

    @property
    def forked(self) -> bool:
        return self._pool is not None

    def submit(self, design: Design) -> Callable[[], DesignEvaluation]:
        """Start verifying ``design``; call the returned function for its result (it waits, or computes here)."""
        if self._pool is None:
            return functools.partial(self._verify, design)
        return self._pool.submit(self._verify, design).result

    def run(self, design: Design) -> DesignEvaluation:
        """Verify ``design`` in this process (its share while the forked ones work)."""
        return self._verify(design)

    def close(self, *, wanted: bool = True) -> None:
        """End the processes once their work is done (not ``wanted``: the jobs not started are dropped)."""
        if self._pool is not None:
            pool, self._pool = self._pool, None
            pool.shutdown(wait=True, cancel_futures=not wanted)  # what still runs is seconds of work

    def __enter__(self) -> Verifiers:
        return self

    def __exit__(self, exc_type, *exc) -> None:
        self.close(wanted=exc_type is None)


def _default_signals() -> None:
    """A verification process's signals: the default actions (a parent's handlers, e.g. the CLI's, are not its own).

    With the CLI's handler (SIGTERM raises KeyboardInterrupt) a process told to stop could go on
    waiting on its task queue's lock.
    """
    import signal

    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, signal.SIG_DFL)
