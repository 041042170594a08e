"""The compute budget: every study states its cost before it allocates, and refuses what will not fit.

A :class:`Cost` is an estimate of the peak memory (bytes) and the run time (seconds)
of a piece of work; the module that owns an algorithm also owns its estimator (for
example :func:`coilpath.kinematics.placement_cost`). :func:`require` compares a cost
with the budget in force and raises :class:`BudgetError`, naming the field that
made the work big, *before* anything large is allocated.

The budget in force is a context variable, like numpy's ``errstate``: library calls
see the default (half of this machine's memory, five minutes of estimated work)
unless a caller widens or narrows it with :func:`limit`. The scenario's ``[budget]``
table and the CLI's ``--max-memory`` / ``--max-seconds`` do exactly that.

Examples
--------
>>> from coilpath.budget import Cost, limit, require
>>> with limit(max_bytes=1e6):
...     require(Cost(bytes=5e5, seconds=0.1, what="a small table"), "dt")
>>> with limit(max_bytes=1e6):
...     require(Cost(bytes=5e9, what="a big table"), "dt")  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
coilpath.budget.BudgetError: dt: a big table needs about 4.66 GiB of memory, over the budget of ...
"""

from __future__ import annotations

import contextlib
import contextvars
import inspect
import math
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any, TypeVar

from .errors import CoilpathError, InputError

__all__ = [
    "DEFAULT_MAX_SECONDS",
    "LONG_MAX_SECONDS",
    "WORKER_BYTES",
    "WORKER_SECONDS",
    "Budget",
    "BudgetError",
    "Cost",
    "arguments",
    "check_workers",
    "current",
    "default_max_bytes",
    "format_bytes",
    "limit",
    "machine_cores",
    "require",
    "same_parameters",
]

#: Default bound on the estimated run time of one piece of work (s).
DEFAULT_MAX_SECONDS = 300.0
#: The default for work that is long by nature, the genetic designer (s): its documented
#: 1000 × 50 run takes about 8 minutes on two cores.
LONG_MAX_SECONDS = 3600.0


def default_max_bytes() -> float:
    """Half of this machine's physical memory (bytes); 4 GiB where the size cannot be read.

    Examples
    --------
    >>> current().max_bytes == default_max_bytes() > 0
    True
    """
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - platforms without sysconf
        total = 8 * 2**30
    return float(total) / 2.0


def format_bytes(n: float) -> str:
    """``n`` bytes in words: ``"512 B"``, ``"3.1 MiB"``, ``"4.66 GiB"``.

    Examples
    --------
    >>> format_bytes(512), format_bytes(3.25 * 2**20), format_bytes(float("inf"))
    ('512 B', '3.25 MiB', 'an unbounded amount')
    """
    if not math.isfinite(n):
        return "an unbounded amount"
    for unit, size in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} B"


def _format_seconds(s: float) -> str:
    if not math.isfinite(s):
        return "forever"
    if s >= 3600:
        return f"{s / 3600:.3g} h"
    if s >= 60:
        return f"{s / 60:.3g} min"
    return f"{s:.3g} s"


@dataclass(frozen=True)
class Budget:
    """What one piece of work may use.

    Attributes
    ----------
    max_bytes : float
        Peak memory (bytes), > 0.
    max_seconds : float
        Estimated run time (s), > 0.
    """

    max_bytes: float
    max_seconds: float


@dataclass(frozen=True)
class Cost:
    """An estimate of the work a call is about to do.

    Attributes
    ----------
    bytes : float
        Peak memory it allocates (bytes), >= 0.
    seconds : float
        Estimated run time on one core of this machine (s), >= 0.
    what : str
        The work in words, e.g. ``"301 times × 224 handles"``.
    field : str
        The parameter that makes it big (the one a user would change), e.g. ``"dt"``;
        :func:`require` names it unless told otherwise.

    Examples
    --------
    >>> c = Cost(bytes=2e6, seconds=0.5, what="a") + Cost(bytes=1e6, seconds=0.25, what="b")
    >>> (c.bytes, c.seconds, c.what)
    (2000000.0, 0.75, 'a, then b')
    """

    bytes: float = 0.0
    seconds: float = 0.0
    what: str = "the work"
    field: str = ""

    def __add__(self, other: Cost) -> Cost:
        # Work done one after the other: memory peaks do not add up, times do. The
        # field is the one of the larger part.
        big = self if (self.bytes, self.seconds) >= (other.bytes, other.seconds) else other
        return Cost(
            float(max(self.bytes, other.bytes)),
            float(self.seconds + other.seconds),
            f"{self.what}, then {other.what}",
            big.field,
        )


class BudgetError(CoilpathError):
    """A piece of work would exceed the compute budget; raised before it allocates.

    Attributes
    ----------
    field : str
        The parameter (library argument, CLI flag or scenario field path) that made it big.
    cost : Cost
    budget : Budget
    """

    def __init__(self, field: str, cost: Cost, budget: Budget) -> None:
        self.field = field
        self.cost = cost
        self.budget = budget
        super().__init__(self._message())

    def _message(self) -> str:
        c, b = self.cost, self.budget
        if not (c.bytes <= b.max_bytes):
            over = f"needs about {format_bytes(c.bytes)} of memory, over the budget of {format_bytes(b.max_bytes)}"
            knob = "budget.max_memory_gib / --max-memory"
        else:
            over = f"would take about {_format_seconds(c.seconds)}, over the budget of {_format_seconds(b.max_seconds)}"
            knob = "budget.max_seconds / --max-seconds"
        return f"{self.field}: {c.what} {over}; make the study smaller or raise {knob}"

    def with_field(self, field: str) -> BudgetError:
        """The same error, naming ``field`` instead (a scenario path or CLI flag)."""
        return BudgetError(field, self.cost, self.budget)


_CURRENT: contextvars.ContextVar[Budget | None] = contextvars.ContextVar("coilpath_budget", default=None)


def current() -> Budget:
    """The budget in force: the innermost :func:`limit`, else the defaults.

    Examples
    --------
    >>> current().max_seconds
    300.0
    """
    b = _CURRENT.get()
    return b if b is not None else Budget(default_max_bytes(), DEFAULT_MAX_SECONDS)


@contextlib.contextmanager
def limit(max_bytes: float | None = None, max_seconds: float | None = None) -> Iterator[Budget]:
    """Set the budget for the calls inside the block; ``None`` keeps the value in force.

    Parameters
    ----------
    max_bytes : float, optional
        Peak memory (bytes), > 0.
    max_seconds : float, optional
        Estimated run time (s), > 0.

    Examples
    --------
    >>> with limit(max_seconds=10.0) as b:
    ...     b.max_seconds
    10.0
    """
    from .checks import check_positive

    old = current()
    new = Budget(
        old.max_bytes if max_bytes is None else check_positive("max_bytes", max_bytes, "bytes"),
        old.max_seconds if max_seconds is None else check_positive("max_seconds", max_seconds, "s"),
    )
    token = _CURRENT.set(new)
    try:
        yield new
    finally:
        _CURRENT.reset(token)


def require(cost: Cost, field: str | None = None) -> None:
    """Raise :class:`BudgetError` naming ``field`` (default ``cost.field``) if ``cost`` does not fit.

    The budget is the one in force (:func:`current`).

    A NaN or infinite estimate never fits: it means the work is unbounded.

    Examples
    --------
    >>> require(Cost(bytes=1.0, seconds=1.0), "dt")  # fits the default budget
    """
    b = current()
    if not (cost.bytes <= b.max_bytes and cost.seconds <= b.max_seconds):
        raise BudgetError(field or cost.field or "budget", cost, b)


# --- worker processes ---------------------------------------------------------------------------

#: Memory of one local worker process (bytes): measured 161 MiB resident for a Dask worker that has
#: imported the designer's fast evaluation (2026-12-15, this 2-core machine), with slack.
WORKER_BYTES = 200.0 * 2**20
#: Start-up time of one local worker process (s): 2 Dask workers started in 0.45 s.
WORKER_SECONDS = 0.25


def machine_cores() -> int:
    """The cores this process may run on (its CPU affinity; the CPU count elsewhere), >= 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def check_workers(n: Any, field: str = "workers") -> int:
    """``n`` worker processes to start on this machine, checked: 1 … 4 × its cores, and their memory fits.

    More processes than that only compete for the same cores; a mistyped count must not
    start thousands of them.

    Raises
    ------
    coilpath.errors.InputError
        ``n`` is not an integer from 1 to 4 × :func:`machine_cores` (naming ``field``).
    BudgetError
        Their memory (:data:`WORKER_BYTES` each) does not fit the budget in force.

    Examples
    --------
    >>> check_workers(1)
    1
    >>> check_workers(10**5)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    coilpath.errors.InputError: workers = 100000 is out of range: allowed an integer from 1 to ...
    """
    top = 4 * machine_cores()
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= top:
        raise InputError(field, f"an integer from 1 to {top} (4 × this machine's {machine_cores()} cores)", n)
    require(Cost(n * WORKER_BYTES, n * WORKER_SECONDS, f"{n} worker processes", field))
    return n


# --- cost functions with their work's signature -----------------------------------------------
# Every study ``name`` (and the designer) has a ``name_cost`` with the same parameters. They are
# written once, on the work itself: :func:`same_parameters` gives the cost function that
# signature (what ``help`` and :func:`inspect.signature` show) and :func:`arguments` binds a call
# to it, defaults filled in, so the two cannot drift apart.

F = TypeVar("F", bound=Callable[..., Any])
_SIGNATURES: dict[Callable[..., Any], inspect.Signature] = {}


def _signature(study: Callable[..., Any]) -> inspect.Signature:
    sig = _SIGNATURES.get(study)
    if sig is None:
        sig = _SIGNATURES[study] = inspect.signature(study)
    return sig


def same_parameters(study: Callable[..., Any]) -> Callable[[F], F]:
    """Decorator: the decorated cost function shows the signature of ``study``, returning a ``Cost``.

    The function itself is returned (its module, name and docstring stay its own);
    it should take ``*args, **kwargs`` and pass them through :func:`arguments`.

    Examples
    --------
    >>> def study(formation=None, *, pitch=0.55):
    ...     '''A study.'''
    >>> @same_parameters(study)
    ... def study_cost(*args, **kwargs):
    ...     return arguments(study, args, kwargs)
    >>> study_cost(pitch=0.5)
    {'formation': None, 'pitch': 0.5}
    >>> import inspect
    >>> str(inspect.signature(study_cost))
    "(formation=None, *, pitch=0.55) -> 'Cost'"
    """

    def decorate(fn: F) -> F:
        fn.__signature__ = _signature(study).replace(return_annotation="Cost")  # type: ignore[attr-defined]
        return fn

    return decorate


def arguments(study: Callable[..., Any], args: tuple, kwargs: dict[str, Any]) -> dict[str, Any]:
    """A call of ``study`` as keyword arguments in its parameter order, defaults filled in.

    Raises
    ------
    TypeError
        For a call ``study`` itself would refuse (a missing, unknown or repeated
        argument), with Python's own message.
    """
    bound = _signature(study).bind(*args, **kwargs)
    bound.apply_defaults()
    return dict(bound.arguments)
