"""Parameter sweeps: a grid of scenario values, every point a task on Dask distributed.

A scenario's ``[sweep]`` table names parameter grids over dotted numeric scenario
fields (``"turn.pitch"``, ``"turn.radius"``, …) and the studies to run at each
point. :func:`run_sweep` makes every point of the Cartesian product a task on a
Dask cluster through the one Dask layer, :mod:`coilpath.parallel` — a
LocalCluster sized to the machine by default, or an existing cluster given by its
scheduler address — and gathers one row per point into a :class:`SweepResult`, in
point order. Its heat map is drawn by :func:`coilpath.plot.sweep_heatmap_figure`
from :meth:`SweepResult.value_grid`.

A point that fails (a :class:`~coilpath.errors.CoilpathError` such as a turning
radius too small for the longest link, or an invalid value for the scenario) gives
a row whose ``error`` column holds the one-line message and whose results of the
failed study are NaN; it never stops the sweep. The table holds no timings, so
re-running a sweep gives the same table.

A point that could not be computed at all because its Dask workers died (or the
scheduler went away) is a different matter: the cluster failed, not the study.
Such tasks are retried; those still lost are marked ``"lost: …"`` and
:func:`run_sweep` raises :class:`SweepIncomplete` carrying the table (the command
line writes it and exits with status 3). A bad scheduler address is a
:class:`~coilpath.parallel.SchedulerAddressError` within a few seconds.

Dask is an optional dependency (``pip install 'coilpath[dask]'``): it is imported
only inside :func:`run_sweep`, so ``import coilpath.sweep`` works without it;
pyarrow is needed only by :meth:`SweepResult.to_parquet`.

Examples
--------
A grid, its points and one of them evaluated in this process (no Dask):

>>> from coilpath.scenario import parse_scenario
>>> sc = parse_scenario('[sweep]\\nstudies = ["turnaround"]\\ngrid."turn.radius" = [4.5, 5.0]')
>>> sweep_points(sc)
[{'turn.radius': 4.5}, {'turn.radius': 5.0}]
>>> row = evaluate_point(sc, {"turn.radius": 4.5}, ["turnaround"])
>>> round(row["turnaround.length_m"], 6), row["error"]
(13.621245, '')
"""

from __future__ import annotations

import csv
import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from .errors import CoilpathError, InputError
from .parallel import DASK_HINT as DASK_HINT  # re-exported for imports from coilpath.sweep
from .parallel import DaskPool as DaskPool
from .parallel import Failed, Lost, Progress, WorkersLost, dask_pool, error_line, lost_reasons
from .parallel import SchedulerAddressError as SchedulerAddressError
from .parallel import map_chunks as map_chunks
from .scenario import Scenario, ScenarioError

__all__ = [
    "STUDY_COLUMNS",
    "SweepGrid",
    "SweepIncomplete",
    "SweepResult",
    "evaluate_point",
    "flat_summary",
    "result_columns",
    "run_sweep",
    "sweep_points",
]

#: Result columns of each study, without the ``"<study>."`` prefix: the flattened
#: ``summary()`` of its result (lists flattened as ``.0``, ``.1``; ``None`` → NaN).
STUDY_COLUMNS: dict[str, tuple[str, ...]] = {
    "trajectory": ("t_start_s", "t_end_s", "dt_s", "handles"),
    "first_contact": (
        "time_s",
        "bodies.0",
        "bodies.1",
        "lead_polar_angle_rad",
        "lead_xy_m.0",
        "lead_xy_m.1",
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

Row = dict[str, float | str]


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
        return _failed_row(values, names, f"scenario: {_message(e)}")
    for s in names:
        try:
            flat = flat_summary(_STUDIES[s](point, formation))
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
    else:
        return error_line(e)
    return " ".join(text.split())  # one line


def _nan_columns(study: str) -> dict[str, float]:
    return {f"{study}.{c}": math.nan for c in STUDY_COLUMNS[study]}


def _as_float(v: Any) -> float:
    if v is None:
        return math.nan
    return float(v)


def flat_summary(obj: Any, prefix: str = "") -> dict[str, Any]:
    """A study summary (nested dicts and lists) as one level: the names of the sweep's result columns.

    Parameters
    ----------
    obj : dict, list, tuple or a value
        E.g. a study result's ``summary()``.
    prefix : str, optional
        Prepended to every key, with a dot.

    Returns
    -------
    dict
        Keys joined with dots, list items numbered from 0; values unchanged.

    Examples
    --------
    >>> flat_summary({"length_m": 13.6, "radii_m": [3.0, 1.5], "centres_m": [[1, 2], [3, 4]]})  # doctest: +ELLIPSIS
    {'length_m': 13.6, 'radii_m.0': 3.0, 'radii_m.1': 1.5, 'centres_m.0.0': 1, 'centres_m.0.1': 2, ...}
    """
    out: dict[str, Any] = {}
    if isinstance(obj, Mapping):
        items: Any = obj.items()
    elif isinstance(obj, list | tuple):
        items = enumerate(obj)
    else:
        return {prefix: obj}
    for k, v in items:
        key = f"{prefix}.{k}" if prefix else str(k)
        out.update(flat_summary(v, key))
    return out


def _summary_of(name: str) -> Callable[[Scenario, Any], dict]:
    def run(sc: Scenario, formation) -> dict:
        from .runner import run_study

        # A sweep draws no study figures: the studies skip what only figures need.
        return run_study(sc.with_overrides({"outputs.figures": False}), formation, name).summary()

    return run


_STUDIES: dict[str, Callable[[Scenario, Any], dict]] = {
    name: _summary_of(name) for name in ("trajectory", "first_contact", "min_pitch", "turnaround", "max_speed")
}


# ---------------------------------------------------------------------------
# The sweep on Dask
# ---------------------------------------------------------------------------


class SweepIncomplete(WorkersLost):
    """A sweep in which some points were lost (see :class:`WorkersLost`); ``result`` holds the rows it has.

    Attributes
    ----------
    result : SweepResult
        The whole table, in point order: computed rows as usual (error rows for
        points whose study failed) and, for each lost point, NaN results and an
        ``error`` starting with ``"lost: "``.
    """

    what = "sweep points"

    def __init__(self, result: SweepResult, reasons: Sequence[str]) -> None:
        self.result = result
        super().__init__(result.n_lost, result.n_points, reasons)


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
        studies; Dask not installed; a bad scheduler address, an unreachable
        scheduler or one that is not a Dask scheduler
        (:class:`~coilpath.parallel.SchedulerAddressError`, within ~10 s), or one
        without workers. Points whose study fails do not
        raise: they become error rows.
    SweepIncomplete
        Some points could not be computed because their Dask workers died (after
        :data:`~coilpath.parallel.TASK_RETRIES` retries, or when no worker was left
        for :data:`~coilpath.parallel.WORKER_LOSS_WAIT` s) or the scheduler went away. Raised once every
        other point is done; ``.result`` holds the whole table with those points
        marked ``"lost: …"``, ``.n_lost`` and ``.n_total`` count them.
    """
    spec = _sweep_spec(scenario)
    points = sweep_points(scenario)
    studies = _unique_studies(spec.studies)
    params = tuple(spec.axes())
    columns = result_columns(params, studies)
    if spec.heatmap is not None:
        _check_value_column(spec.heatmap.value, columns, params)
    payload = scenario.model_dump_json(exclude={"sweep"})
    with dask_pool(scheduler=scheduler, n_workers=n_workers, max_workers=len(points)) as pool:
        # The scenario is passed with every task (a few kB as JSON): a scattered copy
        # would live on one worker only, and die with it.
        outcomes = pool.run(evaluate_point, [(payload, p, tuple(studies)) for p in points], progress=progress)
    rows = []
    for o, p in zip(outcomes, points, strict=True):
        if isinstance(o, Lost):
            rows.append(_failed_row(p, studies, f"lost: {o.reason}"))
        elif isinstance(o, Failed):  # evaluate_point catches study errors: this is a bug or a transport error
            rows.append(_failed_row(p, studies, f"task: {_message(o.error)}"))
        else:
            rows.append(o)
    result = SweepResult.from_rows(scenario, rows)
    if result.n_lost:
        raise SweepIncomplete(result, lost_reasons(outcomes))
    return result


def _failed_row(values: Mapping[str, float], studies: Sequence[str], error: str) -> Row:
    """The row of a point without results: its values, NaN for every study, and ``error``."""
    row: Row = {k: float(v) for k, v in values.items()}
    for s in studies:
        row.update(_nan_columns(s))
    row["error"] = error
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

    @classmethod
    def from_rows(cls, scenario: Scenario, rows: Sequence[Mapping[str, float | str]]) -> SweepResult:
        """The table of ``scenario``'s sweep from its rows (dicts as :func:`evaluate_point` returns, in point order).

        A missing cell is NaN. :func:`run_sweep` builds its result this way; so can a
        caller that evaluated the points itself, e.g. in this process.

        Examples
        --------
        >>> from coilpath.scenario import parse_scenario
        >>> sc = parse_scenario('[sweep]\\nstudies = ["turnaround"]\\ngrid."turn.radius" = [4.5]')
        >>> t = SweepResult.from_rows(sc, [evaluate_point(sc, p, ["turnaround"]) for p in sweep_points(sc)])
        >>> t.n_points, t.n_errors, t.columns[:2]
        (1, 0, ('turn.radius', 'turnaround.length_m'))
        """
        spec = _sweep_spec(scenario)
        axes = spec.axes()
        columns = result_columns(tuple(axes), spec.studies)
        hm = spec.heatmap
        return cls(
            columns=columns,
            rows=tuple(tuple(r.get(c, math.nan) for c in columns) for r in rows),
            parameters=tuple(axes),
            axes={k: tuple(v) for k, v in axes.items()},
            studies=tuple(_unique_studies(spec.studies)),
            heatmap=None if hm is None else (hm.x, hm.y, hm.value),
            name=scenario.name,
        )

    @property
    def n_points(self) -> int:
        return len(self.rows)

    @property
    def n_errors(self) -> int:
        """Rows with a non-empty ``error`` (lost points included)."""
        i = self.columns.index("error")
        return sum(1 for r in self.rows if r[i])

    @property
    def n_lost(self) -> int:
        """Rows of points that were not computed because their Dask workers died (``error`` ``"lost: …"``)."""
        i = self.columns.index("error")
        return sum(1 for r in self.rows if str(r[i]).startswith("lost: "))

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

    def value_grid(
        self,
        x: str | None = None,
        y: str | None = None,
        value: str | None = None,
        *,
        at: Mapping[str, float] | None = None,
    ) -> SweepGrid:
        """One result over two parameters, as a 2-D grid (the data of the heat map).

        Parameters
        ----------
        x, y, value : str, optional
            Column names; default the scenario's ``[sweep.heatmap]``.
        at : mapping, optional
            Values of the other parameters (default: the first value of each).

        Returns
        -------
        SweepGrid
            ``z[j, k]`` is ``value`` at ``y = ys[j]``, ``x = xs[k]`` (NaN where the
            point has no value); of duplicate grid values the first row counts.

        Raises
        ------
        CoilpathError
            No heat-map axes given or set, or a name that is not a column.

        Examples
        --------
        >>> t = SweepResult(("p", "q", "r.v", "error"), ((1.0, 5.0, 0.5, ""), (2.0, 5.0, 0.7, "")),
        ...                 ("p", "q"), {"p": (1.0, 2.0), "q": (5.0,)}, ("r",))
        >>> g = t.value_grid("p", "q", "r.v")
        >>> g.xs, g.ys, g.z.tolist()
        ((1.0, 2.0), (5.0,), [[0.5, 0.7]])
        """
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
        return SweepGrid(x, y, value, tuple(xs), tuple(ys), z, fixed, self.name)


@dataclass(frozen=True, eq=False)
class SweepGrid:
    """One result of a sweep over two of its parameters (:meth:`SweepResult.value_grid`).

    Attributes
    ----------
    x, y, value : str
        The column names.
    xs, ys : tuple of float
        The sorted grid values of ``x`` and ``y``.
    z : ndarray, shape (len(ys), len(xs))
        ``value`` at each point, NaN where it has none (an error row).
    fixed : dict of str to float
        The values of the other parameters.
    name : str
        Scenario name.
    """

    x: str
    y: str
    value: str
    xs: tuple[float, ...]
    ys: tuple[float, ...]
    z: np.ndarray
    fixed: dict[str, float]
    name: str = "sweep"
