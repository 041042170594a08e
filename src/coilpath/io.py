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
import datetime
import json
import re
from collections.abc import Iterator, Sequence
from io import StringIO
from pathlib import Path

import numpy as np

from .archive import ZIP64_SIZE, Member, write_zip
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
    xy, v = _round(state.xy), _round(state.speed)
    finite = all(_covered(a) for a in (xy, v))
    handles = [f"{h}," for h in range(H)]
    names = [_csv_field(str(n)) + "," for n in labels]
    with open(path, "wb") as fh:
        fh.write(b"t_s,handle,label,x_m,y_m,speed_mps\r\n")
        step = max(1, _CHUNK_CELLS // max(H, 1))  # instants per chunk: memory bounded for any formation
        for t0 in range(0, T, step):
            sl = slice(t0, min(T, t0 + step))
            if not finite:  # NaN or a coordinate beyond 1e9 m: the general (slow) path
                _write_state_rows(fh, state.t[sl], labels, xy[sl], v[sl])
                continue
            n = (sl.stop - sl.start) * H
            each = np.tile(np.arange(H), sl.stop - sl.start)
            times = _lookup([f"{a:g}," for a in state.t[sl]], np.repeat(np.arange(sl.stop - sl.start), H))
            comma, end = _constant(b",", n), _constant(b"\r\n", n)
            x, y, s = (_decimal_text(a, fixed=True) for a in (xy[sl, :, 0], xy[sl, :, 1], v[sl]))
            fields = [times, _lookup(handles, each), _lookup(names, each), x, comma, y, comma, s, end]
            fh.write(_concat(fields))


def _write_state_rows(fh, t: np.ndarray, labels: Sequence[str], xy: np.ndarray, v: np.ndarray) -> None:
    """Rows of the tidy CSV one by one through :mod:`csv` (values the vectorised path does not cover)."""
    T, H = v.shape
    text = StringIO(newline="")
    csv.writer(text).writerows(
        zip(
            (f"{a:g}" for a in np.repeat(t, H)),
            np.tile(np.arange(H), T).tolist(),
            np.tile(np.asarray(labels, dtype=object), T).tolist(),
            *((f"{a:.6f}" for a in c.ravel()) for c in (xy[..., 0], xy[..., 1], v)),
            strict=True,
        )
    )
    fh.write(text.getvalue().encode("utf-8"))


# Text of many numbers at once. A field is a pair of arrays (chars (n, w) uint8, keep (n, w) bool): row i's
# text is chars[i][keep[i]]; fields side by side make one line per row (:func:`_concat`). Python formats
# about a million floats a second; these are numpy operations on whole columns.

#: Largest magnitude the vectorised decimal text covers: integer and 6-decimal parts exact in int64.
_DECIMAL_MAX = 1e9
#: Cells (numbers) formatted at once: ~50 bytes of text and mask each, so a few MB per chunk.
_CHUNK_CELLS = 1 << 17


def _covered(values: np.ndarray) -> bool:
    """True when every value is finite and below :data:`_DECIMAL_MAX` in magnitude (:func:`_decimal_text`)."""
    return bool(np.isfinite(values).all()) and (values.size == 0 or float(np.abs(values).max()) < _DECIMAL_MAX)


def _digits(n: np.ndarray, width: int) -> np.ndarray:
    """ASCII digits (len(n), width) of the non-negative integers ``n`` (< 10**width), most significant first."""
    out = np.empty((n.size, width), dtype=np.uint8)
    rest = n.astype(np.int32)  # < 1e9: int32 divides about twice as fast as int64
    for j in range(width - 1, -1, -1):
        rest, d = np.divmod(rest, 10)
        out[:, j] = d
    return out + 48


def _decimal_text(values: np.ndarray, fixed: bool) -> tuple[np.ndarray, np.ndarray]:
    """The decimal text of ``values`` (:func:`_covered`) rounded to 6 decimals, one field per value.

    ``fixed``: always 6 decimals, as ``f"{v:.6f}"``; else the shortest text that reads back as ``v``
    (no trailing zeros, no decimal point for integers: ``"4"``, ``"4.5"``, ``"-0.000012"``).
    """
    v = _round(values).ravel()
    k = np.rint(v * 1e6).astype(np.int64)  # exact: v is within an ulp of k / 1e6
    whole, frac = np.divmod(np.abs(k), 1_000_000)
    n = k.size
    w = len(str(int(whole.max()))) if n else 1  # digits before the point, as many as the largest needs
    chars = np.empty((n, w + 8), dtype=np.uint8)
    keep = np.empty((n, w + 8), dtype=bool)
    chars[:, 0], keep[:, 0] = ord("-"), k < 0
    chars[:, 1 : w + 1] = _digits(whole, w)
    keep[:, 1 : w + 1] = whole[:, None] >= 10 ** np.arange(w - 1, -1, -1, dtype=np.int64)
    keep[:, w] = True  # at least one digit before the point
    chars[:, w + 1] = ord(".")
    chars[:, w + 2 :] = _digits(frac, 6)
    if fixed:
        keep[:, w + 1 :] = True
    else:  # a decimal is kept while digits after it are not all zero
        keep[:, w + 1] = frac != 0
        keep[:, w + 2 :] = frac[:, None] % 10 ** np.arange(6, 0, -1, dtype=np.int64) != 0
    return chars, keep


def _lookup(texts: Sequence[str], index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The field of row i = ``texts[index[i]]`` (UTF-8)."""
    raw = [t.encode("utf-8") for t in texts]
    width = max((len(b) for b in raw), default=0)
    table = np.frombuffer(b"".join(b.ljust(width, b"\0") for b in raw), dtype=np.uint8).reshape(len(raw), width)
    lengths = np.array([len(b) for b in raw], dtype=np.int64)
    return table[index], np.arange(width) < lengths[index][:, None]


def _constant(text: bytes, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The same ``text`` in each of ``n`` rows."""
    chars = np.broadcast_to(np.frombuffer(text, dtype=np.uint8), (n, len(text)))
    return chars, np.ones(chars.shape, dtype=bool)


def _concat(fields: list[tuple[np.ndarray, np.ndarray]]) -> bytes:
    """The fields of every row side by side, rows one after another."""
    chars = np.concatenate([c for c, _ in fields], axis=1)
    keep = np.concatenate([k for _, k in fields], axis=1)
    return chars[keep].tobytes()


def _csv_field(text: str) -> str:
    """``text`` as :mod:`csv` writes one field (quoted only where it must be)."""
    out = StringIO(newline="")
    csv.writer(out).writerow([text, ""])
    return out.getvalue()[:-3]  # the field without the trailing ",\r\n" of the empty second one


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
    xy = _round(state.xy)  # (T, H, 2)
    pos = xy.transpose(1, 2, 0).reshape(-1, state.n_times)  # rows: h0x, h0y, h1x, ...
    cols = time_labels(state.t)
    sheets = [("位置", position_labels(names), cols, pos), ("速度", speed_labels(names), cols, _round(state.speed).T)]
    _write_workbook(path, sheets, label_width=18)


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
    xy = _round(state.xy[index])
    values = np.column_stack([xy[:, 0], xy[:, 1], _round(state.speed[index])])
    _write_workbook(
        path, [("Sheet1", list(names), ["横坐标x (m)", "纵坐标y (m)", "速度 (m/s)"], values)], label_width=14
    )


# The workbooks' files (Office Open XML, ECMA-376 part 1), as XlsxWriter lays them out, in a ZIP archive of
# coilpath.archive dated as XlsxWriter dates its members, with the cells of a sheet written from whole columns
# at once (:func:`_decimal_text`): the same cells, labels and column widths.
_XML = '<?xml version="1.0" encoding="UTF-8" standalone="yes"?>\n'
_MAIN = "http://schemas.openxmlformats.org/spreadsheetml/2006/main"
_REL = "http://schemas.openxmlformats.org/officeDocument/2006/relationships"
_PKG_REL = "http://schemas.openxmlformats.org/package/2006/relationships"
_TYPE = "application/vnd.openxmlformats-officedocument"
_STYLES = (
    f'{_XML}<styleSheet xmlns="{_MAIN}"><fonts count="1"><font><sz val="11"/><name val="Calibri"/>'
    '<family val="2"/></font></fonts><fills count="2"><fill><patternFill patternType="none"/></fill><fill>'
    '<patternFill patternType="gray125"/></fill></fills><borders count="1"><border><left/><right/><top/><bottom/>'
    '<diagonal/></border></borders><cellStyleXfs count="1"><xf numFmtId="0" fontId="0" fillId="0" borderId="0"/>'
    '</cellStyleXfs><cellXfs count="1"><xf numFmtId="0" fontId="0" fillId="0" borderId="0" xfId="0"/></cellXfs>'
    '<cellStyles count="1"><cellStyle name="Normal" xfId="0" builtinId="0"/></cellStyles><dxfs count="0"/>'
    '<tableStyles count="0" defaultTableStyle="TableStyleMedium9" defaultPivotStyle="PivotStyleLight16"/>'
    "</styleSheet>"
)
#: Cells of a sheet formatted at once (~100 bytes each while formatted): bounded memory whatever the formation,
#: and small enough that the deflating of one chunk hides behind the layout of the next (result1.xlsx:
#: 106 ms in one chunk a sheet, 88-98 ms in chunks of 32,768 cells).
_SHEET_CHUNK_CELLS = 1 << 15
#: The most bytes a sheet's cell takes in its XML (a number beyond 1e9 as %.16G, in column XFD of row 1048576).
_CELL_BYTES = 64


def _column_letter(j: int) -> str:
    """Excel's name of column ``j`` (0-based): A … Z, AA, …

    Examples
    --------
    >>> [_column_letter(j) for j in (0, 25, 26, 301, 16383)]
    ['A', 'Z', 'AA', 'KP', 'XFD']
    """
    name, j = "", j + 1
    while j:
        j, r = divmod(j - 1, 26)
        name = chr(65 + r) + name
    return name


def _xml_text(text: str) -> str:
    """``<t>`` of an inline string, escaped; spaces at either end kept (``xml:space``), as XlsxWriter writes it."""
    body = text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    space = ' xml:space="preserve"' if re.search(r"^\s|\s$", text) else ""
    return f"<t{space}>{body}</t>"


def _string_cell(ref: str, text: str) -> str:
    return f'<c r="{ref}" t="inlineStr"><is>{_xml_text(text)}</is></c>'


def _sheet_xml(
    labels: Sequence[str], header: Sequence[str], values: np.ndarray, width: float, first: bool
) -> Iterator[bytes]:
    """One sheet's XML in chunks of rows: ``header`` from B1, ``labels`` from A2, ``values`` (rows, columns) from B2.

    At most :data:`_SHEET_CHUNK_CELLS` values are formatted at once, so a sheet of any size is
    made with a chunk's worth of memory (its archive deflates each chunk as it comes).
    """
    rows, ncols = values.shape
    letters = [_column_letter(j) for j in range(ncols + 1)]
    selected = 'tabSelected="1" ' if first else ""
    pixels = int(width * 7 + 0.5) + 5  # XlsxWriter's set_column(): Calibri 11's digit is 7 pixels, 5 of padding
    head = (
        f'{_XML}<worksheet xmlns="{_MAIN}" xmlns:r="{_REL}"><dimension ref="A1:{letters[-1]}{rows + 1}"/>'
        f'<sheetViews><sheetView {selected}workbookViewId="0"/></sheetViews><sheetFormatPr defaultRowHeight="15"/>'
        f'<cols><col min="1" max="1" width="{int(pixels / 7 * 256) / 256:.16g}" customWidth="1"/></cols>'
        '<sheetData><row r="1">'
    )
    out = [(head + "".join(_string_cell(f"{c}1", h) for c, h in zip(letters[1:], header, strict=True))).encode()]
    out.append(b"</row>")
    tail = (
        b'</sheetData><pageMargins left="0.7" right="0.7" top="0.75" bottom="0.75" header="0.3" footer="0.3"/>'
        b"</worksheet>"
    )
    finite = _covered(values)
    parts = max(1, -(-rows * ncols // _SHEET_CHUNK_CELLS))  # chunks of equal rows, the head in the first
    step = max(1, -(-rows // parts))
    for r0 in range(0, rows, step):
        block = values[r0 : r0 + step]
        n = block.shape[0]
        numbers = [f"{r0 + i + 2}" for i in range(n)]  # the sheet's row numbers
        if finite:
            at_row, at_col = np.repeat(np.arange(n), ncols), np.tile(np.arange(ncols), n)
            fields = [
                _constant(b'<c r="', n * ncols),
                _lookup(letters[1:], at_col),
                _lookup(numbers, at_row),
                _constant(b'"><v>', n * ncols),
                _decimal_text(block, fixed=False),
                _constant(b"</v></c>", n * ncols),
            ]
            chars = np.concatenate([c for c, _ in fields], axis=1)
            keep = np.concatenate([k for _, k in fields], axis=1)
            text = chars[keep].tobytes()
            ends = np.concatenate([[0], np.cumsum(keep.sum(axis=1).reshape(n, ncols).sum(axis=1))])
            cells = [text[ends[i] : ends[i + 1]] for i in range(n)]
        else:  # a value NaN, infinite or beyond 1e9: as XlsxWriter (NaN and infinity are refused by Excel)
            cells = [
                "".join(
                    f'<c r="{c}{numbers[i]}"><v>{_number(v)}</v></c>' for c, v in zip(letters[1:], row, strict=True)
                ).encode()
                for i, row in enumerate(block.tolist())
            ]
        for i in range(n):
            label = _string_cell(f"A{numbers[i]}", labels[r0 + i])
            out += [f'<row r="{numbers[i]}">{label}'.encode(), cells[i], b"</row>"]
        if r0 + step < rows:
            yield b"".join(out)
            out = []
    yield b"".join([*out, tail])


def _number(v: float) -> str:
    """A cell's number as XlsxWriter writes it (``%.16G``); refuses NaN and infinity as it does."""
    if not np.isfinite(v):
        raise ValueError(f"a workbook cell cannot hold {v} (NaN or infinite)")
    return f"{v:.16G}"


def _write_workbook(path: Path, sheets: list[tuple[str, Sequence[str], Sequence[str], np.ndarray]], label_width: float):
    """An .xlsx of ``sheets`` (name, row labels, column labels, values (rows, columns)), column A ``label_width`` wide.

    Values are written as numbers (to 6 decimals: they are rounded first), labels as inline strings.
    """
    k = len(sheets)
    names = "".join(f"<vt:lpstr>{_xml_text(name)[3:-4]}</vt:lpstr>" for name, *_ in sheets)
    stamp = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    doc = "http://schemas.openxmlformats.org/officeDocument/2006"
    parts = {
        "[Content_Types].xml": (
            f'{_XML}<Types xmlns="http://schemas.openxmlformats.org/package/2006/content-types">'
            '<Default Extension="rels" ContentType="application/vnd.openxmlformats-package.relationships+xml"/>'
            '<Default Extension="xml" ContentType="application/xml"/>'
            f'<Override PartName="/docProps/app.xml" ContentType="{_TYPE}.extended-properties+xml"/>'
            '<Override PartName="/docProps/core.xml" '
            'ContentType="application/vnd.openxmlformats-package.core-properties+xml"/>'
            f'<Override PartName="/xl/styles.xml" ContentType="{_TYPE}.spreadsheetml.styles+xml"/>'
            f'<Override PartName="/xl/workbook.xml" ContentType="{_TYPE}.spreadsheetml.sheet.main+xml"/>'
            + "".join(
                f'<Override PartName="/xl/worksheets/sheet{i}.xml" ContentType="{_TYPE}.spreadsheetml.worksheet+xml"/>'
                for i in range(1, k + 1)
            )
            + "</Types>"
        ),
        "_rels/.rels": (
            f'{_XML}<Relationships xmlns="{_PKG_REL}"><Relationship Id="rId1" Type="{_REL}/officeDocument" '
            f'Target="xl/workbook.xml"/><Relationship Id="rId2" Type="{_PKG_REL}/metadata/core-properties" '
            f'Target="docProps/core.xml"/><Relationship Id="rId3" Type="{_REL}/extended-properties" '
            'Target="docProps/app.xml"/></Relationships>'
        ),
        "docProps/app.xml": (
            f'{_XML}<Properties xmlns="{doc}/extended-properties" xmlns:vt="{doc}/docPropsVTypes">'
            "<Application>Microsoft Excel</Application><DocSecurity>0</DocSecurity><ScaleCrop>false</ScaleCrop>"
            '<HeadingPairs><vt:vector size="2" baseType="variant"><vt:variant><vt:lpstr>Worksheets</vt:lpstr>'
            f"</vt:variant><vt:variant><vt:i4>{k}</vt:i4></vt:variant></vt:vector></HeadingPairs><TitlesOfParts>"
            f'<vt:vector size="{k}" baseType="lpstr">{names}</vt:vector></TitlesOfParts><Company></Company>'
            "<LinksUpToDate>false</LinksUpToDate><SharedDoc>false</SharedDoc><HyperlinksChanged>false"
            "</HyperlinksChanged><AppVersion>12.0000</AppVersion></Properties>"
        ),
        "docProps/core.xml": (
            f'{_XML}<cp:coreProperties xmlns:cp="http://schemas.openxmlformats.org/package/2006/metadata/core-properties"'
            ' xmlns:dc="http://purl.org/dc/elements/1.1/" xmlns:dcterms="http://purl.org/dc/terms/"'
            ' xmlns:dcmitype="http://purl.org/dc/dcmitype/" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance">'
            "<dc:creator></dc:creator><cp:lastModifiedBy></cp:lastModifiedBy>"
            f'<dcterms:created xsi:type="dcterms:W3CDTF">{stamp}</dcterms:created>'
            f'<dcterms:modified xsi:type="dcterms:W3CDTF">{stamp}</dcterms:modified>'
            "</cp:coreProperties>"
        ),
        "xl/_rels/workbook.xml.rels": (
            f'{_XML}<Relationships xmlns="{_PKG_REL}">'
            + "".join(
                f'<Relationship Id="rId{i}" Type="{_REL}/worksheet" Target="worksheets/sheet{i}.xml"/>'
                for i in range(1, k + 1)
            )
            + f'<Relationship Id="rId{k + 1}" Type="{_REL}/styles" Target="styles.xml"/></Relationships>'
        ),
        "xl/styles.xml": _STYLES,
        "xl/workbook.xml": (
            f'{_XML}<workbook xmlns="{_MAIN}" xmlns:r="{_REL}"><fileVersion appName="xl" lastEdited="4" '
            'lowestEdited="4" rupBuild="4505"/><workbookPr defaultThemeVersion="124226"/><bookViews>'
            '<workbookView xWindow="240" yWindow="15" windowWidth="16095" windowHeight="9660"/></bookViews><sheets>'
            + "".join(
                f'<sheet name="{_xml_text(name)[3:-4].replace(chr(34), "&quot;")}" sheetId="{i}" r:id="rId{i}"/>'
                for i, (name, *_) in enumerate(sheets, start=1)
            )
            + '</sheets><calcPr calcId="124519" fullCalcOnLoad="1"/></workbook>'
        ),
    }
    members = [Member(name, [text.encode("utf-8")]) for name, text in parts.items()]
    for i, (_, labels, header, values) in enumerate(sheets, start=1):
        values = np.asarray(values, dtype=float)
        # Whether the sheet may reach 4 GiB (then ZIP64 records): each cell and label at its longest (an escaped
        # character is at most 6 bytes, a UTF-8 one 4), with a deflate's worst case of 5 bytes every 16 KiB.
        longest = max((len(t) for t in (*labels, *header)), default=0) * 6 + 120
        bound = (values.shape[0] + 1) * (values.shape[1] * _CELL_BYTES + longest) + len(header) * longest + 4096
        xml = _sheet_xml(labels, header, values, label_width, first=i == 1)
        members.append(Member(f"xl/worksheets/sheet{i}.xml", xml, large=bound * 1.001 >= ZIP64_SIZE))
    # Level 1, where XlsxWriter deflates at zlib's level 6: ISA-L's level 1 (coilpath.archive) is about as small
    # and several times faster; each sheet's chunk deflates in a thread while the next is laid out.
    write_zip(path, members)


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
