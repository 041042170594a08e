"""Writers: tidy CSV tables, the contest workbooks and summary.json.

The writers write into the staging folder of :func:`coilpath.output.staged_output`:
only a complete set of files replaces the output folder, and only a folder coilpath
wrote is ever replaced (:func:`coilpath.output.check_output`).

Examples
--------
Two handles' worth of a chain on a straight line, written as coilpath writes a run:

>>> import pathlib, shutil, tempfile
>>> from coilpath.formation import Formation
>>> from coilpath.kinematics import simulate
>>> from coilpath.paths import CompositePath, LineSegment
>>> f = Formation.uniform(2, 2.0, 0.3, 0.2)
>>> state = simulate(CompositePath([LineSegment((0.0, 0.0), (10.0, 0.0))]), f, [0.0, 1.0], lead_speed=0.5, s0=4.0)
>>> from coilpath.output import staged_output
>>> tmp = pathlib.Path(tempfile.mkdtemp())
>>> with staged_output(tmp / "results", command="example") as stage:
...     write_state_csv(stage / "trajectory.csv", state, f.labels())
...     write_table_workbook(stage / "result1.xlsx", state, f.labels())
...     write_summary(stage / "summary.json", {"trajectory": {"handles": state.n_handles}})
>>> sorted(p.name for p in (tmp / "results").iterdir())
['.coilpath-manifest.json', 'result1.xlsx', 'summary.json', 'trajectory.csv']
>>> shutil.rmtree(tmp)
"""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import xlsxwriter

from .kinematics import ChainState

__all__ = [
    "position_labels",
    "speed_labels",
    "time_labels",
    "write_probability_csv",
    "write_rows_csv",
    "write_snapshot_workbook",
    "write_state_csv",
    "write_summary",
    "write_table_workbook",
]

DECIMALS = 6


def position_labels(names: Sequence[str]) -> list[str]:
    """Row labels of the ``位置`` sheet: ``"<name>x (m)"``, ``"<name>y (m)"`` per handle.

    Examples
    --------
    >>> position_labels(["龙头", "龙尾"])
    ['龙头x (m)', '龙头y (m)', '龙尾x (m)', '龙尾y (m)']
    """
    return [f"{n}{axis} (m)" for n in names for axis in "xy"]


def speed_labels(names: Sequence[str]) -> list[str]:
    """Row labels of the ``速度`` sheet, exactly as in the contest templates.

    The templates put two spaces before ``(m/s)`` for the body handles and ``龙尾``,
    one for ``龙头`` and ``龙尾（后）``.

    Examples
    --------
    >>> speed_labels(["龙头", "第1节龙身", "龙尾", "龙尾（后）"])
    ['龙头 (m/s)', '第1节龙身  (m/s)', '龙尾  (m/s)', '龙尾（后） (m/s)']
    """
    out = []
    for i, n in enumerate(names):
        one_space = i == 0 or i == len(names) - 1
        out.append(f"{n} (m/s)" if one_space else f"{n}  (m/s)")
    return out


def time_labels(t: np.ndarray) -> list[str]:
    """Column labels ``"0 s"``, ``"1 s"``, …, ``"-100 s"`` (``%g`` for fractional times).

    Examples
    --------
    >>> time_labels([-100.0, -0.0, 0.5, 300.0])
    ['-100 s', '0 s', '0.5 s', '300 s']
    """
    return [f"{x:.0f} s" if float(x).is_integer() else f"{x:g} s" for x in np.asarray(t, dtype=float) + 0.0]


def _round(a: np.ndarray) -> np.ndarray:
    # +0.0 turns -0.0 into 0.0 so that tables never show "-0.000000".
    return np.round(np.asarray(a, dtype=float), DECIMALS) + 0.0


def write_state_csv(path: Path, state: ChainState, labels: Sequence[str]) -> None:
    """Tidy CSV: one row per (time, handle) with ``t_s, handle, label, x_m, y_m, speed_mps``.

    Positions and speeds are written to 6 decimals, ``-0`` as ``0``.

    Examples
    --------
    >>> import pathlib, shutil, tempfile
    >>> from coilpath.formation import Formation
    >>> from coilpath.kinematics import simulate
    >>> from coilpath.paths import CompositePath, LineSegment
    >>> f = Formation.uniform(2, 2.0, 0.3, 0.2)  # links of 1.6 m
    >>> state = simulate(CompositePath([LineSegment((0.0, 0.0), (10.0, 0.0))]), f, [0.0, 1.0], 0.5, s0=4.0)
    >>> tmp = pathlib.Path(tempfile.mkdtemp())
    >>> write_state_csv(tmp / "t.csv", state, f.labels())
    >>> print((tmp / "t.csv").read_text(encoding="utf-8"), end="")
    t_s,handle,label,x_m,y_m,speed_mps
    0,0,龙头,4.000000,0.000000,0.500000
    0,1,龙尾,2.400000,0.000000,0.500000
    0,2,龙尾（后）,0.800000,0.000000,0.500000
    1,0,龙头,4.500000,0.000000,0.500000
    1,1,龙尾,2.900000,0.000000,0.500000
    1,2,龙尾（后）,1.300000,0.000000,0.500000
    >>> shutil.rmtree(tmp)
    """
    T, H = state.n_times, state.n_handles
    t = np.repeat(state.t, H)
    handle = np.tile(np.arange(H), T)
    lab = np.tile(np.asarray(labels, dtype=object), T)
    x = _round(state.xy[..., 0]).ravel()
    y = _round(state.xy[..., 1]).ravel()
    v = _round(state.speed).ravel()
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["t_s", "handle", "label", "x_m", "y_m", "speed_mps"])
        w.writerows(
            zip(
                (f"{a:g}" for a in t),
                handle.tolist(),
                lab.tolist(),
                (f"{a:.6f}" for a in x),
                (f"{a:.6f}" for a in y),
                (f"{a:.6f}" for a in v),
                strict=True,
            )
        )


def _flat(row: dict) -> dict:
    """A summary row with its lists spread over columns ``name.0``, ``name.1``, …"""
    out = {}
    for k, v in row.items():
        if isinstance(v, list | tuple):
            out.update({f"{k}.{i}": x for i, x in enumerate(v)})
        else:
            out[k] = v
    return out


def _cell(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{round(v, DECIMALS) + 0.0:.6f}" if np.isfinite(v) else ""
    return "" if v is None else str(v)


def write_rows_csv(path: Path, rows: Sequence[dict]) -> None:
    """A CSV of summary rows (one dict per row, the same keys): floats to 6 decimals, lists spread out.

    Examples
    --------
    >>> import pathlib, shutil, tempfile
    >>> tmp = pathlib.Path(tempfile.mkdtemp())
    >>> write_rows_csv(tmp / "rows.csv", [{"r_m": 4.4, "pair": [0, 16], "ok": True, "t_s": None}])
    >>> print((tmp / "rows.csv").read_text(encoding="utf-8").strip())
    r_m,pair.0,pair.1,ok,t_s
    4.400000,0,16,true,
    >>> shutil.rmtree(tmp)
    """
    flat = [_flat(r) for r in rows]
    columns = list(flat[0]) if flat else []
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(columns)
        w.writerows([_cell(r.get(c)) for c in columns] for r in flat)


def write_probability_csv(path: Path, rows: Sequence[dict]) -> None:
    """The collision-probability study's tidy CSV: ``t_s`` to 6 decimals, ``bound`` to 6 significant digits.

    Probabilities span many decades (1e-12 … 1), so they are written in exponent form.

    Examples
    --------
    >>> import pathlib, shutil, tempfile
    >>> tmp = pathlib.Path(tempfile.mkdtemp())
    >>> write_probability_csv(tmp / "p.csv", [{"t_s": 0.1, "bound": 1.25e-9, "pair_i": 3, "pair_j": 40}])
    >>> print((tmp / "p.csv").read_text(encoding="utf-8").strip())
    t_s,bound,pair_i,pair_j
    0.100000,1.25000e-09,3,40
    >>> shutil.rmtree(tmp)
    """
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["t_s", "bound", "pair_i", "pair_j"])
        w.writerows([_cell(float(r["t_s"])), f"{r['bound']:.5e}", r["pair_i"], r["pair_j"]] for r in rows)


def write_table_workbook(path: Path, state: ChainState, names: Sequence[str]) -> None:
    """Contest workbook with sheets ``位置`` and ``速度`` (result1.xlsx, result4.xlsx).

    Rows are handles (x and y rows for positions), columns are times, values are
    rounded to 6 decimals.

    Examples
    --------
    >>> import pathlib, shutil, tempfile
    >>> import openpyxl
    >>> from coilpath.formation import Formation
    >>> from coilpath.kinematics import simulate
    >>> from coilpath.paths import CompositePath, LineSegment
    >>> f = Formation.uniform(2, 2.0, 0.3, 0.2)
    >>> state = simulate(CompositePath([LineSegment((0.0, 0.0), (10.0, 0.0))]), f, [0.0, 1.0], 0.5, s0=4.0)
    >>> tmp = pathlib.Path(tempfile.mkdtemp())
    >>> write_table_workbook(tmp / "result1.xlsx", state, f.labels())
    >>> wb = openpyxl.load_workbook(tmp / "result1.xlsx", read_only=True)
    >>> wb.sheetnames, list(wb["位置"].iter_rows(max_row=3, values_only=True))
    (['位置', '速度'], [(None, '0 s', '1 s'), ('龙头x (m)', 4, 4.5), ('龙头y (m)', 0, 0)])
    >>> wb.close(); shutil.rmtree(tmp)
    """
    wb = xlsxwriter.Workbook(str(path), {"constant_memory": True})
    cols = time_labels(state.t)
    xy = _round(state.xy)  # (T, H, 2)
    pos = xy.transpose(1, 2, 0).reshape(-1, state.n_times)  # rows: h0x, h0y, h1x, ...
    for sheet, labels, values in (
        ("位置", position_labels(names), pos),
        ("速度", speed_labels(names), _round(state.speed).T),
    ):
        ws = wb.add_worksheet(sheet)
        ws.write_row(0, 1, cols)
        for r, (label, row) in enumerate(zip(labels, values, strict=True), start=1):
            ws.write_string(r, 0, label)
            ws.write_row(r, 1, row.tolist())
        ws.set_column(0, 0, 18)
    wb.close()


def write_snapshot_workbook(path: Path, state: ChainState, names: Sequence[str], index: int = 0) -> None:
    """Contest workbook ``Sheet1`` with one row per handle: x, y and speed at one instant (result2.xlsx).

    Examples
    --------
    The paper's echelon at 0 s and 300 s, written at 300 s (its lead at the published
    (4.420274, 2.320429)):

    >>> import math, pathlib, shutil, tempfile
    >>> import openpyxl
    >>> from coilpath.formation import bench_dragon
    >>> from coilpath.studies import trajectory
    >>> run = trajectory(bench_dragon(), pitch=0.55, theta_lead=32 * math.pi, t_end=300.0, dt=300.0)
    >>> tmp = pathlib.Path(tempfile.mkdtemp())
    >>> write_snapshot_workbook(tmp / "result2.xlsx", run.state, bench_dragon().labels(), index=1)
    >>> wb = openpyxl.load_workbook(tmp / "result2.xlsx", read_only=True)
    >>> list(wb["Sheet1"].iter_rows(max_row=2, values_only=True))
    [(None, '横坐标x (m)', '纵坐标y (m)', '速度 (m/s)'), ('龙头', 4.420274, 2.320429, 1)]
    >>> wb.close(); shutil.rmtree(tmp)
    """
    wb = xlsxwriter.Workbook(str(path))
    ws = wb.add_worksheet("Sheet1")
    ws.write_row(0, 1, ["横坐标x (m)", "纵坐标y (m)", "速度 (m/s)"])
    xy = _round(state.xy[index])
    v = _round(state.speed[index])
    for h, name in enumerate(names):
        ws.write_string(h + 1, 0, name)
        ws.write_row(h + 1, 1, [float(xy[h, 0]), float(xy[h, 1]), float(v[h])])
    ws.set_column(0, 0, 14)
    wb.close()


def write_summary(path: Path, summary: dict) -> None:
    """summary.json, UTF-8, indented, keys in insertion order.

    Examples
    --------
    >>> import pathlib, shutil, tempfile
    >>> tmp = pathlib.Path(tempfile.mkdtemp())
    >>> write_summary(tmp / "summary.json", {"turnaround": {"length_m": 13.621245}, "label": "龙头"})
    >>> print((tmp / "summary.json").read_text(encoding="utf-8"), end="")
    {
      "turnaround": {
        "length_m": 13.621245
      },
      "label": "龙头"
    }
    >>> shutil.rmtree(tmp)
    """
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(summary, fh, ensure_ascii=False, indent=2)
        fh.write("\n")
