"""Parameter sweeps on Dask distributed, and a generic ordered map over chunks.

A scenario's ``[sweep]`` table names parameter grids over dotted numeric scenario
fields (``"turn.pitch"``, ``"turn.radius"``, …) and the studies to run at each
point. :func:`run_sweep` makes every point of the Cartesian product a task on a
Dask cluster — a :class:`distributed.LocalCluster` sized to the machine by default,
or an existing cluster given by its scheduler address — and gathers one row per
point into a :class:`SweepResult`, in point order.

A point that fails (a :class:`~coilpath.errors.CoilpathError` such as a turning
radius too small for the longest link, or an invalid value for the scenario) gives
a row whose ``error`` column holds the one-line message and whose results of the
failed study are NaN; it never stops the sweep. The table holds no timings, so
re-running a sweep gives the same table.

Dask is an optional dependency (``pip install 'coilpath[dask]'``): it is imported
only inside the functions that need a cluster, so ``import coilpath.sweep`` works
without it; pyarrow is needed only by :meth:`SweepResult.to_parquet`.
"""

from __future__ import annotations

import asyncio
import contextlib
import csv
import itertools
import logging
import math
import os
import threading
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from pydantic import ValidationError

from .errors import CoilpathError, InputError
from .scenario import Scenario, ScenarioError

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

__all__ = [
    "CONNECT_TIMEOUT",
    "DASK_HINT",
    "STUDY_COLUMNS",
    "WORKER_WAIT",
    "DaskPool",
    "SweepResult",
    "dask_pool",
    "evaluate_point",
    "map_chunks",
    "result_columns",
    "run_sweep",
    "sweep_points",
]

#: One-line hint raised (as a CoilpathError) when dask/distributed are not installed.
DASK_HINT = "Dask is not installed: pip install 'coilpath[dask]'"

#: Seconds allowed to connect to an existing scheduler (the whole check takes at most ~1.5× this).
CONNECT_TIMEOUT = 5.0

#: Seconds to wait for at least one worker on an existing cluster before giving up.
WORKER_WAIT = 30.0

#: Result columns of each study, without the ``"<study>."`` prefix: the flattened
#: ``summary()`` of its result (lists flattened as ``.0``, ``.1``; ``None`` → NaN).
STUDY_COLUMNS: dict[str, tuple[str, ...]] = {
    "trajectory": ("t_start_s", "t_end_s", "dt_s", "handles"),
    "first_contact": (
        "time_s",
        "bodies.0",
        "bodies.1",
        "head_polar_angle_rad",
        "head_xy_m.0",
        "head_xy_m.1",
    ),
    "min_pitch": ("pitch_m", "turn_radius_m"),
    "turnaround": (
        "length_m",
        "radii_m.0",
        "radii_m.1",
        "entry_m.0",
        "entry_m.1",
        "exit_m.0",
        "exit_m.1",
        "join_m.0",
        "join_m.1",
        "centres_m.0.0",
        "centres_m.0.1",
        "centres_m.1.0",
        "centres_m.1.1",
        "sweeps_rad.0",
        "sweeps_rad.1",
        "entry_radius_m",
        "max_radius_m",
    ),
    "max_speed": ("speed_mps", "peak_ratio", "at_time_s", "handle"),
}

#: Units of the scenario fields most often swept (for axis labels).
_FIELD_UNITS = {
    "path.pitch": "m",
    "path.start_turns": "turns",
    "motion.head_speed": "m/s",
    "turn.pitch": "m",
    "turn.radius": "m",
    "turn.arc_ratio": "",
    "turn.entry_radius": "m",
    "limits.speed_limit": "m/s",
    "uncertainty.sigma": "m",
}
_SUFFIX_UNITS = (("_mps", "m/s"), ("_rad", "rad"), ("_m", "m"), ("_s", "s"))

Row = dict[str, float | str]
Progress = Callable[[int, int], None]


# ---------------------------------------------------------------------------
# Points and their evaluation (pure, picklable, no Dask)
# ---------------------------------------------------------------------------


def sweep_points(scenario: Scenario) -> list[dict[str, float]]:
    """Every point of the scenario's sweep grid, in a stable order.

    Parameters
    ----------
    scenario : Scenario
        Must have a ``[sweep]`` table.

    Returns
    -------
    list of dict
        ``{parameter: value}`` for each point of the Cartesian product of
        ``scenario.sweep.axes()``; the last parameter varies fastest (row-major, as
        :func:`itertools.product`), parameters in file order.

    Raises
    ------
    CoilpathError
        The scenario has no ``[sweep]`` table, or its grid is empty.
    """
    spec = _sweep_spec(scenario)
    axes = spec.axes()
    names = list(axes)
    return [dict(zip(names, combo, strict=True)) for combo in itertools.product(*(axes[n] for n in names))]


def result_columns(parameters: Sequence[str], studies: Sequence[str]) -> tuple[str, ...]:
    """The columns of a sweep table: the parameters, each study's results, then ``"error"``."""
    cols = list(parameters)
    for s in _unique_studies(studies):
        cols.extend(f"{s}.{c}" for c in STUDY_COLUMNS[s])
    cols.append("error")
    return tuple(cols)


def evaluate_point(
    scenario: Scenario | Mapping[str, Any] | str,
    values: Mapping[str, float],
    studies: Sequence[str],
) -> Row:
    """Run the chosen studies at one sweep point and return one flat table row.

    A pure module-level function (picklable, no Dask): the same arguments give the
    same row in any process.

    Parameters
    ----------
    scenario : Scenario, dict or str
        The base scenario, as a model, its ``model_dump()`` or its JSON.
    values : mapping of str to float
        Dotted scenario fields and their values at this point, e.g.
        ``{"turn.pitch": 1.7, "turn.radius": 4.5}``.
    studies : sequence of str
        Any of ``"trajectory"``, ``"first_contact"``, ``"min_pitch"``,
        ``"turnaround"``, ``"max_speed"``.

    Returns
    -------
    dict
        The parameter values, then ``"<study>.<result>"`` floats for each study
        (:data:`STUDY_COLUMNS`; integers and booleans as floats, ``None`` as NaN),
        then ``"error"``: ``""`` when every study succeeded, otherwise
        ``"<study>: <message>"`` per failed study joined by ``"; "`` (``"scenario: …"``
        when the values do not make a valid scenario). A failed study's columns are
        NaN; the other studies' results are kept. Exceptions that are not a
        :class:`CoilpathError` (bugs) are caught as well and marked
        ``"unexpected <ExceptionType>: …"``.

    Raises
    ------
    CoilpathError
        An unknown study name (a programming error, not a point failure).
    """
    names = _unique_studies(studies)
    row: Row = {k: float(v) for k, v in values.items()}
    errors: list[str] = []
    try:
        base = _as_scenario(scenario)
        point = base.with_values(dict(values))
        formation = point.build_formation()
    except Exception as e:  # every study fails at an invalid point
        msg = _message(e)
        for s in names:
            row.update(_nan_columns(s))
        row["error"] = f"scenario: {msg}"
        return row
    for s in names:
        try:
            flat = _flatten(_STUDIES[s](point, formation))
            row.update({f"{s}.{c}": _as_float(flat.get(c)) for c in STUDY_COLUMNS[s]})
        except Exception as e:
            row.update(_nan_columns(s))
            errors.append(f"{s}: {_message(e)}")
    row["error"] = "; ".join(errors)
    return row


def _sweep_spec(scenario: Scenario):
    if not isinstance(scenario, Scenario):
        raise InputError("scenario", "a coilpath.scenario.Scenario", type(scenario).__name__)
    if scenario.sweep is None:
        raise CoilpathError(f"scenario {scenario.name!r} has no [sweep] table: nothing to sweep")
    if not scenario.sweep.grid:
        raise CoilpathError('[sweep] grid is empty: give at least one parameter, e.g. grid."turn.radius" = [4.5, 5.0]')
    return scenario.sweep


def _unique_studies(studies: Sequence[str]) -> list[str]:
    if isinstance(studies, str):
        studies = [studies]
    out: list[str] = []
    for s in studies:
        if s not in STUDY_COLUMNS:
            raise InputError("studies", f"any of {', '.join(STUDY_COLUMNS)}", s)
        if s not in out:
            out.append(s)
    return out


def _as_scenario(scenario: Scenario | Mapping[str, Any] | str) -> Scenario:
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, str | bytes):
        return Scenario.model_validate_json(scenario)
    return Scenario.model_validate(dict(scenario))


def _message(e: BaseException) -> str:
    """One line describing ``e``; non-coilpath exceptions are marked as unexpected."""
    if isinstance(e, ValidationError):
        parts = []
        for err in e.errors(include_url=False):
            loc = ".".join(str(p) for p in err["loc"]) or "(top level)"
            parts.append(f"{loc}: {err['msg'].removeprefix('Value error, ')}")
        text = "; ".join(parts)
    elif isinstance(e, ScenarioError):
        text = "; ".join(p.removeprefix("scenario: ") for p in e.problems)
    elif isinstance(e, CoilpathError):
        text = str(e)
    else:
        text = f"unexpected {type(e).__name__}: {e}"
    return " ".join(text.split())  # one line


def _nan_columns(study: str) -> dict[str, float]:
    return {f"{study}.{c}": math.nan for c in STUDY_COLUMNS[study]}


def _as_float(v: Any) -> float:
    if v is None:
        return math.nan
    return float(v)


def _flatten(obj: Any, prefix: str = "") -> dict[str, Any]:
    """Nested dicts/lists as one level: ``{"a": [1, 2]}`` → ``{"a.0": 1, "a.1": 2}``."""
    out: dict[str, Any] = {}
    if isinstance(obj, Mapping):
        items: Any = obj.items()
    elif isinstance(obj, list | tuple):
        items = enumerate(obj)
    else:
        return {prefix: obj}
    for k, v in items:
        key = f"{prefix}.{k}" if prefix else str(k)
        out.update(_flatten(v, key))
    return out


def _summary_of(name: str) -> Callable[[Scenario, Any], dict]:
    def run(sc: Scenario, formation) -> dict:
        from .runner import run_study

        return run_study(sc, formation, name).summary()

    return run


_STUDIES: dict[str, Callable[[Scenario, Any], dict]] = {
    name: _summary_of(name) for name in ("trajectory", "first_contact", "min_pitch", "turnaround", "max_speed")
}


# ---------------------------------------------------------------------------
# Dask clients
# ---------------------------------------------------------------------------


def _import_distributed():
    try:
        import dask  # noqa: F401
        import distributed
    except ImportError:
        raise CoilpathError(DASK_HINT) from None
    return distributed


def _default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _probe_scheduler(address: str, timeout: float) -> dict:
    """The scheduler's identity at ``address``, or a CoilpathError within about ``1.5 * timeout`` s.

    ``distributed.Client`` retries the TCP connection only until its timeout, but
    then waits without limit for the handshake, so a port that accepts connections
    and never answers would hang it. The probe runs the handshake and an
    ``identity`` request on its own event loop (in a thread, so it also works when
    the caller already runs one) under one overall deadline.
    """
    from distributed.comm import connect

    async def ask() -> dict:
        comm = await connect(address, timeout=timeout)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    deadline = 1.5 * timeout
    box: dict[str, Any] = {}

    def target() -> None:
        try:
            box["identity"] = asyncio.run(asyncio.wait_for(ask(), deadline))
        except BaseException as e:
            box["error"] = e

    th = threading.Thread(target=target, name="coilpath-scheduler-probe", daemon=True)
    th.start()
    th.join(deadline + 1.0)
    where = f"cannot reach the Dask scheduler at {address}"
    if th.is_alive():  # pragma: no cover - wait_for always returns first
        raise CoilpathError(f"{where}: no answer within {deadline:g} s")
    err = box.get("error")
    if isinstance(err, asyncio.TimeoutError | TimeoutError):
        raise CoilpathError(f"{where}: no answer within {deadline:g} s (is it a Dask scheduler?)")
    if err is not None:
        raise CoilpathError(f"{where}: {' '.join(str(err).split()) or type(err).__name__}")
    identity = box.get("identity")
    if not isinstance(identity, dict) or identity.get("type") != "Scheduler":
        kind = identity.get("type") if isinstance(identity, dict) else type(identity).__name__
        raise CoilpathError(f"{address} is not a Dask scheduler (it answered as {kind!r})")
    return identity


@contextlib.contextmanager
def _quiet_logs() -> Iterator[None]:
    """Raise the distributed loggers to ERROR for the duration (nothing printed on success)."""
    names = ("distributed", "distributed.client", "distributed.scheduler", "distributed.worker", "tornado")
    loggers = [logging.getLogger(n) for n in names]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.ERROR)
    try:
        yield
    finally:
        for lg, level in zip(loggers, levels, strict=True):
            lg.setLevel(level)


@contextlib.contextmanager
def _client(scheduler: str | None, n_workers: int | None, n_tasks: int) -> Iterator[Any]:
    """A distributed Client on a new LocalCluster (``scheduler=None``) or an existing cluster."""
    distributed = _import_distributed()
    if n_workers is not None and (isinstance(n_workers, bool) or not isinstance(n_workers, int) or n_workers < 1):
        raise InputError("n_workers", "an integer >= 1", n_workers)
    with _quiet_logs():
        if scheduler is None:
            n = n_workers if n_workers is not None else max(1, min(_default_workers(), n_tasks))
            try:
                cluster = distributed.LocalCluster(
                    n_workers=n,
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    dashboard_address=None,
                    silence_logs=logging.ERROR,
                )
            except Exception as e:
                raise CoilpathError(
                    f"cannot start a local Dask cluster of {n} worker{'s' * (n != 1)}: {_message(e)} "
                    "(in a script, run the sweep under `if __name__ == '__main__':`)"
                ) from None
            try:
                client = distributed.Client(cluster, set_as_default=False)
                try:
                    yield client
                finally:
                    client.close()
            finally:
                cluster.close()
            return
        if n_workers is not None:
            raise InputError("n_workers", "None with an existing scheduler (it has its own workers)", n_workers)
        if not isinstance(scheduler, str) or not scheduler.strip():
            raise InputError("scheduler", 'a scheduler address such as "tcp://127.0.0.1:8786"', scheduler)
        address = scheduler.strip()
        try:
            from distributed.comm import parse_address, parse_host_port

            scheme, loc = parse_address(address)
            if scheme in ("tcp", "tls"):
                parse_host_port(loc)
        except Exception as e:
            raise CoilpathError(f"invalid Dask scheduler address {address!r}: {e}") from None
        identity = _probe_scheduler(address, CONNECT_TIMEOUT)
        try:
            client = distributed.Client(address, timeout=CONNECT_TIMEOUT, set_as_default=False)
        except Exception as e:
            raise CoilpathError(f"cannot connect to the Dask scheduler at {address}: {e}") from None
        try:
            if not identity.get("n_workers"):
                try:
                    client.wait_for_workers(1, timeout=WORKER_WAIT)
                except Exception:
                    raise CoilpathError(
                        f"the Dask scheduler at {address} has no workers (waited {WORKER_WAIT:g} s)"
                    ) from None
            yield client
        finally:
            client.close()


def _submit_all(
    client: Any,
    fn: Callable[..., Any],
    args: Sequence[tuple],
    progress: Progress | None,
    *,
    retries: int,
) -> list[Any]:
    """Submit ``fn(*a)`` for every ``a`` and return the futures in submission order once all are done."""
    from distributed import as_completed

    total = len(args)
    if progress is not None:
        progress(0, total)
    if not args:
        return []
    futures = client.map(fn, *zip(*args, strict=True), pure=False, retries=retries)
    try:
        for done, _ in enumerate(as_completed(futures, loop=client.loop), start=1):
            if progress is not None:
                progress(done, total)
    except BaseException:
        client.cancel(futures)
        raise
    return futures


# ---------------------------------------------------------------------------
# Public runners
# ---------------------------------------------------------------------------


class DaskPool:
    """A client on a Dask cluster that maps functions over chunks, in order; see :func:`dask_pool`.

    Attributes
    ----------
    address : str
        The scheduler's address.
    """

    def __init__(self, client: Any) -> None:
        self._client = client
        self.address: str = client.scheduler.address

    @property
    def n_workers(self) -> int:
        """Workers currently connected to the scheduler."""
        return len(self._client.scheduler_info(n_workers=-1).get("workers", {}))

    def map(self, fn: Callable[[Any], Any], chunks: Sequence[Any], *, progress: Progress | None = None) -> list:
        """``[fn(c) for c in chunks]``, one task per chunk; see :func:`map_chunks`."""
        items = list(chunks)
        futures = _submit_all(self._client, fn, [(c,) for c in items], progress, retries=0)
        return self._client.gather(futures) if futures else []


@contextlib.contextmanager
def dask_pool(
    *, scheduler: str | None = None, n_workers: int | None = None, max_workers: int | None = None
) -> Iterator[DaskPool]:
    """Open a Dask client once for many ordered maps (e.g. one per GA generation).

    Parameters
    ----------
    scheduler : str, optional
        Address of an existing scheduler (``"tcp://HOST:PORT"``); default a new
        LocalCluster on 127.0.0.1 (worker processes with one thread each, no
        dashboard, logs silenced), closed when the block ends.
    n_workers : int, optional
        Workers of the LocalCluster; default the number of usable CPUs (at most
        ``max_workers``). Only with ``scheduler=None``.
    max_workers : int, optional
        Upper bound of the default LocalCluster size, e.g. the number of tasks.

    Yields
    ------
    DaskPool

    Raises
    ------
    CoilpathError
        Dask is not installed; the scheduler cannot be reached (within ~10 s) or has
        no workers; the LocalCluster cannot start.
    """
    cap = _default_workers() if max_workers is None else max(1, int(max_workers))
    with _client(scheduler, n_workers, cap) as client:
        yield DaskPool(client)


def map_chunks(
    fn: Callable[[Any], Any],
    chunks: Sequence[Any],
    *,
    scheduler: str | None = None,
    n_workers: int | None = None,
    progress: Progress | None = None,
) -> list:
    """``[fn(c) for c in chunks]`` with every call a task on Dask distributed, in order.

    Parameters
    ----------
    fn : callable
        A picklable function of one argument (module level, or a
        :func:`functools.partial` of one), deterministic and without side effects —
        e.g. the fitness of a population chunk. Its results are exactly those of a
        plain loop, whatever the number of workers.
    chunks : sequence
        Picklable arguments, one task each.
    scheduler : str, optional
        Address of an existing scheduler (``"tcp://HOST:PORT"``); default a new
        LocalCluster on this machine.
    n_workers : int, optional
        Worker processes of the LocalCluster (one thread each); default the number
        of usable CPUs, at most the number of chunks. Only with ``scheduler=None``.
    progress : callable, optional
        ``progress(done, total)``, called with 0 first and then as tasks complete.

    Returns
    -------
    list
        ``fn(chunk)`` for each chunk, in the order of ``chunks``.

    Raises
    ------
    CoilpathError
        Dask is not installed, or the scheduler cannot be reached (within ~10 s).
    Exception
        The first exception raised by ``fn``, re-raised unchanged.

    Notes
    -----
    Each call opens (and closes) its own client, and with ``scheduler=None`` its
    own cluster (a few seconds of start-up); to evaluate many batches (e.g. GA
    generations) open the cluster once with :func:`dask_pool` and call
    :meth:`DaskPool.map`. Large constant inputs bound into ``fn`` with
    :func:`functools.partial` are pickled with every task.
    """
    items = list(chunks)
    if not items:
        _import_distributed()
        if progress is not None:
            progress(0, 0)
        return []
    with dask_pool(scheduler=scheduler, n_workers=n_workers, max_workers=len(items)) as pool:
        return pool.map(fn, items, progress=progress)


def run_sweep(
    scenario: Scenario,
    *,
    scheduler: str | None = None,
    n_workers: int | None = None,
    progress: Progress | None = None,
) -> SweepResult:
    """Run the scenario's sweep: every grid point is a task on Dask distributed.

    Parameters
    ----------
    scenario : Scenario
        With a ``[sweep]`` table (studies, grid and optionally the heat-map axes).
    scheduler : str, optional
        Address of an existing scheduler, e.g. ``"tcp://127.0.0.1:8786"``; default
        a new LocalCluster (worker processes with one thread each, no dashboard,
        logs silenced), closed at the end.
    n_workers : int, optional
        Workers of the LocalCluster; default the number of usable CPUs, at most the
        number of points. Only with ``scheduler=None``.
    progress : callable, optional
        ``progress(done, total)``: called with 0 first, then as each point completes.

    Returns
    -------
    SweepResult
        One row per point, in the order of :func:`sweep_points`.

    Raises
    ------
    CoilpathError
        No ``[sweep]`` table; a heat-map value that is not a result of the chosen
        studies; Dask not installed; an unreachable scheduler (within ~10 s) or one
        without workers. Failing points do not raise: they become error rows.
    """
    spec = _sweep_spec(scenario)
    points = sweep_points(scenario)
    studies = _unique_studies(spec.studies)
    params = tuple(spec.axes())
    columns = result_columns(params, studies)
    if spec.heatmap is not None:
        _check_value_column(spec.heatmap.value, columns, params)
    payload = scenario.model_dump_json(exclude={"sweep"})
    with _client(scheduler, n_workers, len(points)) as client:
        base = client.scatter(payload, broadcast=True)  # sent once to each worker, not with every task
        futures = _submit_all(client, evaluate_point, [(base, p, tuple(studies)) for p in points], progress, retries=1)
        rows = []
        for f, p in zip(futures, points, strict=True):
            if f.status == "finished":
                rows.append(f.result())
            else:  # a worker died (e.g. out of memory): keep the sweep, mark the point
                rows.append(_lost_row(p, studies, f.exception()))
    return _assemble(scenario, rows)


def _assemble(scenario: Scenario, rows: Sequence[Mapping[str, float | str]]) -> SweepResult:
    """The :class:`SweepResult` of ``scenario`` from its rows (dicts, in point order)."""
    spec = _sweep_spec(scenario)
    axes = spec.axes()
    columns = result_columns(tuple(axes), spec.studies)
    hm = spec.heatmap
    return SweepResult(
        columns=columns,
        rows=tuple(tuple(r.get(c, math.nan) for c in columns) for r in rows),
        parameters=tuple(axes),
        axes={k: tuple(v) for k, v in axes.items()},
        studies=tuple(_unique_studies(spec.studies)),
        heatmap=None if hm is None else (hm.x, hm.y, hm.value),
        name=scenario.name,
    )


def _lost_row(values: Mapping[str, float], studies: Sequence[str], exc: BaseException | None) -> Row:
    row: Row = {k: float(v) for k, v in values.items()}
    for s in studies:
        row.update(_nan_columns(s))
    row["error"] = f"task: {_message(exc) if exc is not None else 'lost'}"
    return row


def _check_value_column(value: str, columns: Sequence[str], params: Sequence[str]) -> None:
    results = [c for c in columns if c not in params and c != "error"]
    if value not in results:
        shown = ", ".join(results[:8]) + (", …" if len(results) > 8 else "")
        raise CoilpathError(
            f"[sweep] heatmap value {value!r} is not a result of the chosen studies; try one of: {shown}"
        )


# ---------------------------------------------------------------------------
# The table
# ---------------------------------------------------------------------------


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return type(a) is type(b) and a == b


@dataclass(frozen=True, eq=False)
class SweepResult:
    """The table of a sweep: one row per point, one column per parameter and result.

    Attributes
    ----------
    columns : tuple of str
        The parameters (dotted scenario fields, in file order), then
        ``"<study>.<result>"`` for each study (:data:`STUDY_COLUMNS`), then ``"error"``.
    rows : tuple of tuples
        One per point, in the order of :func:`sweep_points`; floats (NaN where a
        study failed) and the ``error`` string (``""`` when fine).
    parameters : tuple of str
    axes : dict of str to tuple of float
        The grid values of each parameter.
    studies : tuple of str
    heatmap : tuple of 3 str or None
        ``(x, y, value)`` column names from the scenario's ``[sweep.heatmap]``.
    name : str
        Scenario name.

    Notes
    -----
    ``==`` compares the tables cell by cell with NaN equal to NaN.
    """

    columns: tuple[str, ...]
    rows: tuple[tuple[float | str, ...], ...]
    parameters: tuple[str, ...]
    axes: dict[str, tuple[float, ...]]
    studies: tuple[str, ...]
    heatmap: tuple[str, str, str] | None = None
    name: str = "sweep"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SweepResult):
            return NotImplemented
        return (
            self.columns == other.columns
            and len(self.rows) == len(other.rows)
            and all(
                len(r) == len(s) and all(_same(a, b) for a, b in zip(r, s, strict=True))
                for r, s in zip(self.rows, other.rows, strict=True)
            )
        )

    __hash__ = None  # type: ignore[assignment]

    @property
    def n_points(self) -> int:
        return len(self.rows)

    @property
    def n_errors(self) -> int:
        """Rows with a non-empty ``error``."""
        i = self.columns.index("error")
        return sum(1 for r in self.rows if r[i])

    def column(self, name: str) -> np.ndarray:
        """One column: float64 for parameters and results, an object array for ``error``."""
        try:
            i = self.columns.index(name)
        except ValueError:
            raise InputError("column", f"one of {', '.join(self.columns)}", name) from None
        values = [r[i] for r in self.rows]
        return np.array(values, dtype=object if name == "error" else float)

    def records(self) -> list[dict[str, float | str]]:
        """The rows as dicts ``{column: value}``."""
        return [dict(zip(self.columns, r, strict=True)) for r in self.rows]

    def to_csv(self, path: Path | str) -> Path:
        """Write the table as CSV (UTF-8, a header row, floats exact as ``repr``, NaN as an empty field).

        Returns
        -------
        Path
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh, lineterminator="\n")
            w.writerow(self.columns)
            for r in self.rows:
                w.writerow(
                    [
                        "" if isinstance(v, float) and math.isnan(v) else repr(v) if isinstance(v, float) else v
                        for v in r
                    ]
                )
        return path

    def to_parquet(self, path: Path | str) -> Path:
        """Write the table as Parquet (float64 columns, ``error`` as string); needs pyarrow.

        Raises
        ------
        CoilpathError
            pyarrow is not installed.
        """
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            raise CoilpathError("Parquet output needs pyarrow: pip install pyarrow") from None
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        data = {}
        for i, c in enumerate(self.columns):
            values = [r[i] for r in self.rows]
            data[c] = pa.array(values, type=pa.string() if c == "error" else pa.float64())
        pq.write_table(pa.table(data), path)
        return path

    def heatmap_figure(
        self,
        x: str | None = None,
        y: str | None = None,
        value: str | None = None,
        *,
        at: Mapping[str, float] | None = None,
        cmap: str = "viridis",
        title: str | None = None,
    ) -> Figure:
        """Heat map of one result over two parameters (no pyplot; draw with :func:`coilpath.plot.save_figure`).

        Parameters
        ----------
        x, y, value : str, optional
            Column names; default the scenario's ``[sweep.heatmap]``.
        at : mapping, optional
            Values of the other parameters (default: the first value of each).
        cmap : str, default "viridis"
        title : str, optional

        Returns
        -------
        matplotlib.figure.Figure
            Cells centred on the grid values; points without a value (errors) are
            left grey.

        Raises
        ------
        CoilpathError
            No heat-map axes given or set, or a name that is not a column.
        """
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        spec = self.heatmap or (None, None, None)
        x, y, value = x or spec[0], y or spec[1], value or spec[2]
        if x is None or y is None or value is None:
            raise CoilpathError("no heat-map axes: set [sweep.heatmap] x, y, value or pass them")
        for name, axis in (("x", x), ("y", y)):
            if axis not in self.parameters:
                raise InputError(f"heatmap {name}", f"one of the parameters {', '.join(self.parameters)}", axis)
        if x == y:
            raise InputError("heatmap y", f"a parameter other than x = {x!r}", y)
        if value not in self.columns or value in self.parameters or value == "error":
            _check_value_column(value, self.columns, self.parameters)
        fixed = {p: (at or {}).get(p, self.axes[p][0]) for p in self.parameters if p not in (x, y)}
        xs = sorted(set(self.axes[x]))
        ys = sorted(set(self.axes[y]))
        z = np.full((len(ys), len(xs)), np.nan)
        ix, iy, iv = (self.columns.index(c) for c in (x, y, value))
        others = [(self.columns.index(p), v) for p, v in fixed.items()]
        seen = np.zeros(z.shape, dtype=bool)
        for r in self.rows:
            if any(r[i] != v for i, v in others):
                continue
            j, k = ys.index(r[iy]), xs.index(r[ix])
            if not seen[j, k]:  # the first of duplicate grid values
                z[j, k] = r[iv]
                seen[j, k] = True

        fig = Figure(figsize=(6.4, 4.8), dpi=100, layout="constrained")
        FigureCanvasAgg(fig)
        ax = fig.add_subplot()
        ax.set_facecolor("0.85")
        finite = np.isfinite(z)
        vmin, vmax = (float(z[finite].min()), float(z[finite].max())) if finite.any() else (0.0, 1.0)
        if vmin == vmax:
            vmin, vmax = vmin - 0.5, vmax + 0.5
        mesh = ax.pcolormesh(
            _edges(xs), _edges(ys), np.ma.masked_invalid(z), cmap=cmap, vmin=vmin, vmax=vmax, shading="flat"
        )
        cb = fig.colorbar(mesh, ax=ax, pad=0.02)
        cb.set_label(_label(value))
        ax.set_xlabel(_label(x))
        ax.set_ylabel(_label(y))
        if len(xs) <= 12:
            ax.set_xticks(xs)
        if len(ys) <= 12:
            ax.set_yticks(ys)
        n_bad = int((~finite).sum())
        parts = [title or f"{self.name}: {value}"]
        if fixed:
            parts.append(", ".join(f"{p} = {v:g}" for p, v in fixed.items()))
        if n_bad:
            parts.append(f"grey: no value ({n_bad} point{'s' * (n_bad != 1)})")
        ax.set_title("\n".join(parts), fontsize=10)
        return fig


def _edges(v: Sequence[float]) -> np.ndarray:
    """Cell edges around sorted centres ``v`` (midpoints; half a step beyond the ends)."""
    a = np.asarray(v, dtype=float)
    if a.size == 1:
        return np.array([a[0] - 0.5, a[0] + 0.5])
    mid = 0.5 * (a[1:] + a[:-1])
    return np.concatenate(([a[0] - (mid[0] - a[0])], mid, [a[-1] + (a[-1] - mid[-1])]))


def _unit(name: str) -> str:
    if name in _FIELD_UNITS:
        return _FIELD_UNITS[name]
    leaf = name.split(".")
    while leaf and leaf[-1].isdigit():
        leaf.pop()
    tail = leaf[-1] if leaf else ""
    for suffix, unit in _SUFFIX_UNITS:
        if tail.endswith(suffix):
            return unit
    return ""


def _label(name: str) -> str:
    unit = _unit(name)
    return f"{name} ({unit})" if unit else name
