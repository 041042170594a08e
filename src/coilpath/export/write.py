"""The export files: which formats exist, what they cost, and writing them from a run or a results folder.

A run with ``[outputs] export`` writes ``export/`` in its results: the exact handle motions
(:data:`~coilpath.export.motion.MOTION_STORE`) and the files of each format asked for.
``coilpath export RESULTS`` reads that store back and writes any format, for agents or
handles, into a folder of its own (through :func:`coilpath.output.staged_output`, like every
result). Layout, for each motion (``trajectory``, ``turnaround``):

* ``<motion>.csv`` / ``<motion>.parquet``: one row per (time, handle or agent), :data:`COLUMNS`;
* ``<motion>.geojson``: RFC 7946 (:func:`~coilpath.export.geo.geojson_text`);
* ``<motion>.kml``: time-stamped ``gx:Track`` (:func:`~coilpath.export.geo.kml_document`);
* ``mission/<motion>/<kind>_<index>.waypoints``: QGroundControl ``QGC WPL 110``, one per handle or agent.
"""

from __future__ import annotations

import csv
import importlib.util
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..budget import Cost, require
from ..errors import CoilpathError, InputError
from ..output import check_output, read_manifest, staged_output
from .geo import GeoFrame, geojson_text, kml_document, mission_text
from .motion import MOTION_STORE, MotionTable, agent_motion, read_motion_store, write_motion_store

__all__ = [
    "COLUMNS",
    "FORMATS",
    "GEO_FORMATS",
    "MAX_MISSION_FILES",
    "export_cost",
    "export_results",
    "read_results",
    "select",
    "write_exports",
    "write_run_exports",
]

#: The export formats (the scenario's ``outputs.export`` lists them too: coilpath.scenario.geodetic).
FORMATS = ("csv", "parquet", "geojson", "kml", "mission")
#: Those that need the geodetic origin.
GEO_FORMATS = ("geojson", "kml", "mission")
#: The columns of the CSV and Parquet tables: headings in rad counter-clockwise from the local x axis.
COLUMNS = (
    "t_s",
    "index",
    "label",
    "x_m",
    "y_m",
    "heading_ccw_from_x_rad",
    "speed_mps",
    "accel_mps2",
    "curvature_per_m",
    "yaw_rate_ccw_rad_s",
)
#: Most handles or agents a mission export writes (one file each, per motion).
MAX_MISSION_FILES = 10_000
_FLOATS = ("x", "y", "heading", "speed", "accel", "curvature", "yaw_rate")

# Cost per sample (one handle or agent at one time) of each format: bytes of memory at the peak
# (tracemalloc: csv 280, parquet 58 + pyarrow's own, geojson 1,898, kml 720, mission 3) and seconds
# (csv 14, parquet 0.8, geojson 39, kml 15, mission 6 µs at load 9 on the 2-core Xeon of
# docs/performance.md#exports, 223 agents × 1,001 times), rounded to cover both.
_PER_SAMPLE = {
    "csv": (400.0, 1.5e-5),
    "parquet": (120.0, 1.5e-6),
    "geojson": (2500.0, 3e-5),
    "kml": (1000.0, 1.5e-5),
    "mission": (20.0, 8e-6),  # one agent's text at a time
}
# Reading the store and converting to agents, per sample.
_BASE = (400.0, 1e-6)


def export_cost(
    n_samples: int,
    formats: Sequence[str],
    *,
    geodetic: bool,
    n_points: int = 0,
    field: str = "outputs.export",
    geo_field: str = "geodetic",
) -> Cost:
    """Check an export request and estimate its memory and time, before anything is read or written.

    Parameters
    ----------
    n_samples : int
        Handles (or agents) × times, summed over the motions exported.
    formats : sequence of str
        Each one of :data:`FORMATS`.
    geodetic : bool
        Whether a geodetic origin is known (the formats of :data:`GEO_FORMATS` need one).
    n_points : int, optional
        Handles or agents of each motion: a mission is one file each, at most :data:`MAX_MISSION_FILES`.
    field, geo_field : str
        The names errors give the formats and the origin (scenario fields or flags).

    Returns
    -------
    Cost
        Naming ``field``.

    Raises
    ------
    InputError
        An unknown format, a geographic one without an origin, or missions for too many agents.

    Examples
    --------
    >>> c = export_cost(223 * 301, ["csv", "kml"], geodetic=True)
    >>> c.field, round(c.seconds, 1)
    ('outputs.export', 2.1)
    >>> export_cost(10, ["kml"], geodetic=False)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    coilpath.errors.InputError: geodetic = None is out of range: allowed a geodetic origin ...
    """
    if not formats:
        raise InputError(field, f"at least one of {', '.join(FORMATS)}", list(formats))
    for f in formats:
        if f not in FORMATS:
            raise InputError(field, f"one of {', '.join(FORMATS)}", f)
    if "parquet" in formats and importlib.util.find_spec("pyarrow") is None:
        raise InputError(
            field, "csv, geojson, kml or mission: parquet needs pyarrow (pip install coilpath[parquet])", "parquet"
        )
    geo = [f for f in formats if f in GEO_FORMATS]
    if geo and not geodetic:
        need = "a geodetic origin (the scenario's [geodetic] lat_deg, lon_deg or --origin LAT,LON[,ALT])"
        raise InputError(geo_field, f"{need}: {', '.join(geo)} write geographic coordinates", None)
    if "mission" in formats and n_points > MAX_MISSION_FILES:
        allowed = f"mission: at most {MAX_MISSION_FILES:,} handles or agents (one file each); export csv or parquet"
        raise InputError(field, allowed, f"mission for {n_points:,}")
    n = float(n_samples)
    per_bytes = _BASE[0] + max(_PER_SAMPLE[f][0] for f in formats)  # one format at a time
    per_s = _BASE[1] + sum(_PER_SAMPLE[f][1] for f in formats)
    return Cost(bytes=n * per_bytes, seconds=n * per_s, what=f"the export of {n_samples:,} samples", field=field)


def select(handles: Sequence[MotionTable], of: str) -> list[MotionTable]:
    """The tables to write: the handles' as they are, or the agents' (:func:`agent_motion`).

    Examples
    --------
    >>> one = np.zeros((1, 2))
    >>> h = MotionTable("m", "handle", ("front", "rear"), np.zeros(1), np.array([[1.0, 0.0]]), *(one,) * 6)
    >>> [(t.kind, t.labels) for t in select([h], "agents")], select([h], "handles")[0] is h
    ([('agent', ('front',))], True)
    """
    if of not in ("agents", "handles"):
        raise InputError("export_of", "'agents' or 'handles'", of)
    return list(handles) if of == "handles" else [agent_motion(h) for h in handles]


def _write_csv(path: Path, tab: MotionTable) -> None:
    T, N = tab.n_times, tab.n_points
    cols = [np.repeat(tab.t, N).tolist(), np.tile(np.arange(N), T).tolist(), list(tab.labels) * T]
    cols += [(getattr(tab, k) + 0.0).ravel().tolist() for k in _FLOATS]  # +0.0: never "-0.0"
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(COLUMNS)
        w.writerows(zip(*cols, strict=True))  # floats as repr: the shortest text that reads back exactly


def _write_parquet(path: Path, tab: MotionTable) -> None:
    import pyarrow as pa  # export_cost checked that it is installed
    import pyarrow.parquet as pq

    T, N = tab.n_times, tab.n_points
    data = {
        "t_s": np.repeat(tab.t, N),
        "index": np.tile(np.arange(N, dtype=np.int32), T),
        "label": list(tab.labels) * T,
    }
    data |= {c: getattr(tab, k).ravel() for c, k in zip(COLUMNS[3:], _FLOATS, strict=True)}
    pq.write_table(pa.table(data), path)


def write_exports(folder: Path, tables: Sequence[MotionTable], formats: Sequence[str], frame: GeoFrame | None) -> None:
    """Write each format of each table into ``folder`` (the layout of the module docstring).

    Parameters
    ----------
    folder : Path
        Inside a staging folder; created if missing.
    tables : sequence of MotionTable
        Handles or agents, one per motion.
    formats : sequence of str
        Checked by :func:`export_cost` first.
    frame : GeoFrame or None
        Needed by the formats of :data:`GEO_FORMATS`.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> one = np.ones((2, 1))
    >>> tab = MotionTable("m", "agent", ("a",), np.array([0.0, 1.0]), np.array([[0.0], [1.0]]), *(one,) * 6)
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> write_exports(folder, [tab], ["csv", "mission"], GeoFrame(47.0, 8.0))
    >>> sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file())
    ['m.csv', 'mission/m/agent_000.waypoints']
    """
    for tab in tables:  # before any file: no format writes a NaN
        bad = [k for k in ("t", *_FLOATS) if not np.isfinite(getattr(tab, k)).all()]
        if bad:
            raise CoilpathError(f"the {tab.name} motion's {', '.join(bad)} are not finite everywhere: nothing exported")
    folder.mkdir(parents=True, exist_ok=True)
    for tab in tables:
        for f in formats:
            if f == "csv":
                _write_csv(folder / f"{tab.name}.csv", tab)
            elif f == "parquet":
                _write_parquet(folder / f"{tab.name}.parquet", tab)
            elif f == "geojson":
                (folder / f"{tab.name}.geojson").write_text(geojson_text(tab, frame), encoding="utf-8")
            elif f == "kml":
                (folder / f"{tab.name}.kml").write_text(kml_document(tab, frame), encoding="utf-8")
            elif f == "mission":
                sub = folder / "mission" / tab.name
                sub.mkdir(parents=True, exist_ok=True)
                width = max(3, len(str(tab.n_points - 1)))  # names sort in agent order
                for k in range(tab.n_points):
                    text = mission_text(tab, frame, k)
                    (sub / f"{tab.kind}_{k:0{width}d}.waypoints").write_text(text, encoding="utf-8")


def write_run_exports(
    stage: Path, handles: Sequence[MotionTable], formats: Sequence[str], *, of: str, frame: GeoFrame | None
) -> dict:
    """A run's ``export/``: the exact motion store and the formats asked for; returns the summary entry.

    Parameters
    ----------
    stage : Path
        The run's staging folder.
    handles : sequence of MotionTable
        The handle tables of the run's motions (:func:`~coilpath.export.motion.handle_motion`).
    formats, of, frame
        ``[outputs] export``, ``[outputs] export_of`` and the ``[geodetic]`` frame.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> tab = MotionTable("m", "handle", ("a", "b"), np.zeros(1), np.array([[1.0, 0.0]]), *(np.zeros((1, 2)),) * 6)
    >>> tmp = pathlib.Path(tempfile.mkdtemp())
    >>> with staged_output(tmp / "run", command="run") as stage:
    ...     write_run_exports(stage, [tab], ["csv"], of="agents", frame=GeoFrame(47.0, 8.0))
    {'motions': ['m'], 'of': 'agents', 'formats': ['csv'], 'store': 'export/motion.npz'}
    >>> tables, frame = read_results(tmp / "run")  # what `coilpath export` reads back
    >>> tables[0].labels, tables[0].x.tolist(), frame.lat_deg
    (('a', 'b'), [[1.0, 0.0]], 47.0)
    """
    store = stage / MOTION_STORE
    store.parent.mkdir(parents=True, exist_ok=True)
    write_motion_store(store, handles, {"geodetic": None if frame is None else frame.origin()})
    write_exports(store.parent, select(handles, of), formats, frame)
    return {"motions": [h.name for h in handles], "of": of, "formats": list(formats), "store": MOTION_STORE}


def read_results(results: Path | str) -> tuple[list[MotionTable], GeoFrame | None]:
    """The exact handle motions kept in a results folder, and the run's geodetic frame if it had one.

    Raises
    ------
    InputError
        Naming ``RESULTS``: not a folder coilpath wrote, or written without an export (no store).

    Examples
    --------
    >>> import tempfile
    >>> read_results(tempfile.mkdtemp())  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    coilpath.errors.InputError: RESULTS = '...' is out of range: allowed a results folder of `coilpath run` ...
    """
    folder = Path(results)
    shown = str(results)
    doc = read_manifest(folder) if folder.is_dir() else None
    if doc is None:
        raise InputError("RESULTS", "a results folder of `coilpath run` (with its manifest)", shown)
    listed = {f["path"]: f["bytes"] for f in doc["files"]}
    store = folder / MOTION_STORE
    if MOTION_STORE not in listed:
        allowed = f"a run with [outputs] export = [...], which keeps the exact motions in {MOTION_STORE}"
        raise InputError("RESULTS", allowed, shown)
    if not store.is_file() or store.is_symlink() or store.stat().st_size != listed[MOTION_STORE]:
        raise InputError("RESULTS", f"a results folder whose {MOTION_STORE} is as coilpath wrote it", shown)
    tables, meta = read_motion_store(store)
    g = meta.get("geodetic") if isinstance(meta, dict) else None
    if not g:
        return tables, None
    import datetime as dt

    try:
        return tables, GeoFrame(**{**g, "epoch": dt.datetime.fromisoformat(g["epoch"])})
    except (TypeError, KeyError, ValueError, InputError):  # a store edited to the same size
        raise InputError("RESULTS", f"a results folder whose {MOTION_STORE} is as coilpath wrote it", shown) from None


def export_results(
    results: Path | str, out: Path | str, formats: Sequence[str], *, of: str = "agents", frame: GeoFrame | None = None
) -> list[str]:
    """``coilpath export``: the formats of a run's kept motions into the folder ``out``; returns the files.

    Parameters
    ----------
    results : path
        A results folder of a run with an export (:func:`read_results`).
    out : path or OutputTarget
        Replaced as a whole once every file is written (:func:`coilpath.output.staged_output`);
        neither ``results`` nor inside it.
    formats : sequence of str
        Of :data:`FORMATS`.
    of : {"agents", "handles"}
    frame : GeoFrame, optional
        The geodetic frame; default the run's ``[geodetic]``.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from coilpath.formation import Formation
    >>> from coilpath.kinematics import simulate
    >>> from coilpath.paths import CompositePath, LineSegment
    >>> path = CompositePath([LineSegment((0.0, 0.0), (10.0, 0.0))])
    >>> st = simulate(path, Formation.uniform(2, 2.0, 0.3, 0.2), [0.0, 1.0], 0.5, s0=4.0)
    >>> from coilpath.export import handle_motion
    >>> tmp = pathlib.Path(tempfile.mkdtemp())
    >>> with staged_output(tmp / "run", command="run") as stage:
    ...     _ = write_run_exports(stage, [handle_motion("line", path, st, "abc")], ["csv"], of="agents", frame=None)
    >>> export_results(tmp / "run", tmp / "out", ["csv", "kml"], frame=GeoFrame(47.0, 8.0))
    ['line.csv', 'line.kml']
    """
    target = check_output(out)
    handles, run_frame = read_results(results)
    res = Path(results).resolve()
    if target.path.resolve() == res or res in target.path.resolve().parents:
        raise InputError("--out", "a folder other than RESULTS and outside it", str(out))
    frame = frame if frame is not None else run_frame
    n = sum(h.n_times * (h.n_points - (of == "agents")) for h in handles)
    most = max((h.n_points - (of == "agents") for h in handles), default=0)
    cost = export_cost(n, formats, geodetic=frame is not None, n_points=most, field="--format", geo_field="--origin")
    require(cost)
    tables = select(handles, of)
    with staged_output(target, command="export") as stage:
        write_exports(stage, tables, formats, frame)
        files = sorted(p.relative_to(stage).as_posix() for p in stage.rglob("*") if p.is_file())
    return files
