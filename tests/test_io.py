"""Tests for coilpath.io: contest labels, rounding, tidy CSV, staged publishing (more in test_output.py)."""

import csv
import os
import threading
import time
import xml.etree.ElementTree as ET
import zipfile
import zlib

import numpy as np
import openpyxl
import pytest
from hypothesis import given, settings
from hypothesis import strategies as hs

from coilpath import io, output
from coilpath.formation import bench_dragon
from coilpath.kinematics import ChainState
from coilpath.studies import trajectory
from conftest import read_sheets


@pytest.fixture(scope="module")
def short_run():
    return trajectory(t_end=3.0)


def test_labels_match_the_contest_templates():
    names = bench_dragon().labels()
    pos = io.position_labels(names)
    spd = io.speed_labels(names)
    assert len(pos) == 448 and len(spd) == 224
    assert pos[:3] == ["龙头x (m)", "龙头y (m)", "第1节龙身x (m)"]
    assert pos[-2:] == ["龙尾（后）x (m)", "龙尾（后）y (m)"]
    # The templates' spacing: one space for the head and the rear tail handle, two otherwise.
    assert spd[:2] == ["龙头 (m/s)", "第1节龙身  (m/s)"]
    assert spd[-2:] == ["龙尾  (m/s)", "龙尾（后） (m/s)"]
    assert io.time_labels(np.array([-100.0, 0.0, 1.0, 2.5])) == ["-100 s", "0 s", "1 s", "2.5 s"]


def test_table_workbook(tmp_path, short_run):
    names = bench_dragon().labels()
    p = tmp_path / "result1.xlsx"
    io.write_table_workbook(p, short_run.state, names)
    sheets = read_sheets(p)
    assert list(sheets) == ["位置", "速度"]
    pos, spd = sheets["位置"], sheets["速度"]
    assert pos[0] == (None, "0 s", "1 s", "2 s", "3 s")
    assert len(pos) == 449 and len(spd) == 225
    assert [r[0] for r in pos[1:]] == io.position_labels(names)
    assert [r[0] for r in spd[1:]] == io.speed_labels(names)
    xy, v = short_run.state.xy, short_run.state.speed
    assert pos[1][1:] == tuple(np.round(xy[:, 0, 0], 6))
    assert pos[4][3] == round(xy[2, 1, 1], 6)
    assert spd[2][4] == round(v[3, 1], 6)
    assert pos[1][1] == 8.8 and pos[2][1] == 0.0


def test_snapshot_workbook(tmp_path, short_run):
    names = bench_dragon().labels()
    p = tmp_path / "result2.xlsx"
    io.write_snapshot_workbook(p, short_run.state, names, index=2)
    rows = read_sheets(p)["Sheet1"]
    assert rows[0] == (None, "横坐标x (m)", "纵坐标y (m)", "速度 (m/s)")
    assert [r[0] for r in rows[1:]] == names
    s = short_run.state
    assert rows[5][1:] == (round(s.xy[2, 4, 0], 6), round(s.xy[2, 4, 1], 6), round(s.speed[2, 4], 6))


def test_tidy_csv(tmp_path, short_run):
    names = bench_dragon().labels()
    p = tmp_path / "t.csv"
    io.write_state_csv(p, short_run.state, names)
    with open(p, encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["t_s", "handle", "label", "x_m", "y_m", "speed_mps"]
    assert len(rows) == 1 + 4 * 224
    assert rows[1] == ["0", "0", "龙头", "8.800000", "0.000000", "1.000000"]
    r = rows[1 + 224 * 2 + 7]
    s = short_run.state
    assert r[:3] == ["2", "7", names[7]]
    assert float(r[3]) == round(s.xy[2, 7, 0], 6) and float(r[5]) == round(s.speed[2, 7], 6)


def test_staged_output_replaces_only_on_success(tmp_path):
    out = tmp_path / "res"
    with output.staged_output(out) as st:
        (st / "a.txt").write_text("1")
    assert (out / "a.txt").read_text() == "1"
    with pytest.raises(RuntimeError), output.staged_output(out) as st:
        (st / "b.txt").write_text("half")
        raise RuntimeError("boom")
    assert sorted(os.listdir(out)) == [output.MANIFEST, "a.txt"]
    assert sorted(os.listdir(tmp_path)) == ["res"]  # no staging folder left behind
    # Every command replaces its folder as a whole: c.txt replaces a.txt, nothing is merged.
    with output.staged_output(out) as st:
        (st / "c.txt").write_text("2")
    assert sorted(os.listdir(out)) == [output.MANIFEST, "c.txt"]
    umask = os.umask(0)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o777 & ~umask  # not mkdtemp's private 0700


def test_output_folder_that_cannot_be_written(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(output.OutputError, match="not a folder"):
        with output.staged_output(f):
            pass
    with pytest.raises(output.OutputError, match="cannot be written"):
        with output.staged_output(f / "sub"):
            pass
    assert f.read_text() == "x"


# The writers format whole columns at once (coilpath.io._decimal_text); the oracles below are the per-cell
# writers they replace: the csv module with f"{v:.6f}", and XlsxWriter cell by cell.


class _State:
    """What the writers read of a ChainState: times (T,), positions (T, H, 2), speeds (T, H)."""

    def __init__(self, t, xy, speed):
        self.t, self.xy, self.speed = np.asarray(t, float), np.asarray(xy, float), np.asarray(speed, float)
        self.n_times, self.n_handles = self.speed.shape


def _oracle_csv(path, state, labels):
    T, H = state.n_times, state.n_handles
    r = lambda a: np.round(a, 6) + 0.0  # noqa: E731
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["t_s", "handle", "label", "x_m", "y_m", "speed_mps"])
        for i in range(T):
            for h in range(H):
                x, y, v = r(state.xy[i, h, 0]), r(state.xy[i, h, 1]), r(state.speed[i, h])
                w.writerow([f"{state.t[i]:g}", h, labels[h], f"{x:.6f}", f"{y:.6f}", f"{v:.6f}"])


def _oracle_workbook(path, sheets, width):
    import xlsxwriter

    wb = xlsxwriter.Workbook(str(path), {"constant_memory": True})
    for name, labels, header, values in sheets:
        ws = wb.add_worksheet(name)
        ws.write_row(0, 1, header)
        for r, (label, row) in enumerate(zip(labels, np.round(values, 6) + 0.0, strict=True), start=1):
            ws.write_string(r, 0, label)
            ws.write_row(r, 1, row.tolist())
        ws.set_column(0, 0, width)
    wb.close()


def _cells(path):
    """Every cell as (value, type): 4 (int) and 4.0 (float) are different cells to a reader."""
    return {name: [[(v, type(v)) for v in row] for row in rows] for name, rows in read_sheets(path).items()}


# Values that exercise every branch of the text: signs, integers, 1e-6, 16-digit renderings, 1e8.
_AWKWARD = [0.0, -0.0, 4.0, -3.0, 4.5, 1e-6, -1.2e-5, 9.507466, -8.796375, 0.1, 123456789.123456, 1e8, 0.0000004]


def _awkward_state(T=3, H=5):
    rng = np.random.default_rng(7)
    xy = rng.uniform(-20.0, 20.0, (T, H, 2))
    flat = xy.reshape(-1)
    flat[: len(_AWKWARD)] = _AWKWARD
    return _State(np.arange(T) * 0.5 - 0.5, xy, rng.uniform(0.0, 2.0, (T, H)))


def test_csv_is_the_csv_module_byte_for_byte(tmp_path):
    state = _awkward_state()
    labels = ["龙头", 'say "hi"', "a,b", " lead ", "x"]  # quoting as the csv module does it
    io.write_state_csv(tmp_path / "new.csv", state, labels)
    _oracle_csv(tmp_path / "old.csv", state, labels)
    assert (tmp_path / "new.csv").read_bytes() == (tmp_path / "old.csv").read_bytes()


def test_csv_with_nan_or_huge_values_takes_the_general_path(tmp_path):
    state = _awkward_state()
    state.speed[1, 2] = np.nan
    state.xy[2, 0, 1] = 3e12
    labels = list("abcde")
    io.write_state_csv(tmp_path / "new.csv", state, labels)
    _oracle_csv(tmp_path / "old.csv", state, labels)
    assert (tmp_path / "new.csv").read_bytes() == (tmp_path / "old.csv").read_bytes()
    assert b",nan\r\n" in (tmp_path / "new.csv").read_bytes()


def test_csv_in_chunks_is_one_file(tmp_path, monkeypatch):
    state = _awkward_state(T=7, H=3)
    io.write_state_csv(tmp_path / "whole.csv", state, list("abc"))
    monkeypatch.setattr(io, "_CHUNK_CELLS", 4)  # one instant a chunk
    io.write_state_csv(tmp_path / "chunks.csv", state, list("abc"))
    assert (tmp_path / "whole.csv").read_bytes() == (tmp_path / "chunks.csv").read_bytes()


def test_table_workbook_is_xlsxwriters_cell_for_cell(tmp_path, short_run):
    names = bench_dragon().labels()
    io.write_table_workbook(tmp_path / "new.xlsx", short_run.state, names)
    st = short_run.state
    cols = io.time_labels(st.t)
    pos = st.xy.transpose(1, 2, 0).reshape(-1, st.n_times)
    sheets = [("位置", io.position_labels(names), cols, pos), ("速度", io.speed_labels(names), cols, st.speed.T)]
    _oracle_workbook(tmp_path / "old.xlsx", sheets, 18)
    assert _cells(tmp_path / "new.xlsx") == _cells(tmp_path / "old.xlsx")


def test_workbook_awkward_values_labels_and_chunks(tmp_path, monkeypatch):
    state = _awkward_state(T=4, H=6)
    labels = ["a&b", "<c>", " lead", "tail ", "龙尾（后）", "x"]
    io.write_table_workbook(tmp_path / "new.xlsx", state, labels)
    cols = io.time_labels(state.t)
    pos = state.xy.transpose(1, 2, 0).reshape(-1, state.n_times)
    sheets = [("位置", io.position_labels(labels), cols, pos), ("速度", io.speed_labels(labels), cols, state.speed.T)]
    _oracle_workbook(tmp_path / "old.xlsx", sheets, 18)
    expected = _cells(tmp_path / "old.xlsx")
    assert _cells(tmp_path / "new.xlsx") == expected
    monkeypatch.setattr(io, "_SHEET_CHUNK_CELLS", 7)  # a row or a few formatted at a time: the same sheets
    io.write_table_workbook(tmp_path / "chunks.xlsx", state, labels)
    assert _cells(tmp_path / "chunks.xlsx") == expected
    state.xy[0, 0, 0] = 5e9  # beyond the vectorised text: XlsxWriter's %.16G, the same cells
    io.write_table_workbook(tmp_path / "big.xlsx", state, labels)
    sheets[0] = ("位置", io.position_labels(labels), cols, state.xy.transpose(1, 2, 0).reshape(-1, state.n_times))
    _oracle_workbook(tmp_path / "big_old.xlsx", sheets, 18)
    assert _cells(tmp_path / "big.xlsx") == _cells(tmp_path / "big_old.xlsx")
    assert _cells(tmp_path / "big.xlsx")["位置"][1][1] == (5000000000, int)
    state.speed[0, 0] = np.nan
    with pytest.raises(ValueError, match="NaN or infinite"):
        io.write_table_workbook(tmp_path / "nan.xlsx", state, labels)


def test_workbook_parts_and_column_width(tmp_path, short_run):
    io.write_snapshot_workbook(tmp_path / "r2.xlsx", short_run.state, bench_dragon().labels())
    with zipfile.ZipFile(tmp_path / "r2.xlsx") as z:
        for name in z.namelist():  # every part is well-formed XML
            ET.fromstring(z.read(name))
        assert z.testzip() is None
    wb = openpyxl.load_workbook(tmp_path / "r2.xlsx")  # not read-only: styles and dimensions are parsed too
    ws = wb["Sheet1"]
    assert ws.column_dimensions["A"].width == pytest.approx(14.7109375)  # XlsxWriter's set_column(0, 0, 14)
    assert ws.max_row == 225 and ws.max_column == 4
    wb.close()


@settings(max_examples=60, deadline=None)
@given(hs.lists(hs.floats(min_value=-9.99e8, max_value=9.99e8, allow_nan=False), min_size=1, max_size=40))
def test_decimal_text_reads_back_exactly(values):
    v = np.round(np.array(values), 6) + 0.0
    for fixed in (True, False):
        chars, keep = io._decimal_text(v, fixed=fixed)
        texts = [bytes(c[k]).decode() for c, k in zip(chars, keep, strict=True)]
        if fixed:
            assert texts == [f"{x:.6f}" for x in v.tolist()]
        else:
            assert [float(t) for t in texts] == v.tolist()  # the shortest text of the rounded value
            assert all(("." in t) == (not float(x).is_integer()) for t, x in zip(texts, v.tolist(), strict=True))
            assert all(not t.endswith("0") or "." not in t for t in texts)


def _two_handles():
    from coilpath.formation import Formation
    from coilpath.kinematics import simulate
    from coilpath.paths import CompositePath, LineSegment

    f = Formation.uniform(2, 2.0, 0.3, 0.2)
    return simulate(CompositePath([LineSegment((0.0, 0.0), (10.0, 0.0))]), f, [0.0, 1.0], 0.5, s0=4.0), f.labels()


class _Engine:
    """A deflate engine like isal's and zlib's whose compress is slow, or fails, on some chunks."""

    DEFLATED = zlib.DEFLATED

    def __init__(self, slow=lambda chunk: False, fail=lambda chunk: False):
        self.slow, self.fail = slow, fail

    def compressobj(self, *args):
        real, engine = zlib.compressobj(*args), self

        class Compress:
            def compress(self, chunk):
                if engine.slow(chunk):
                    time.sleep(0.3)
                if engine.fail(chunk):
                    raise OSError("disk full")
                return real.compress(chunk)

            def flush(self):
                return real.flush()

        return Compress()


def test_a_chunk_deflated_in_the_background_raises_its_error_here(tmp_path, monkeypatch):
    # Each chunk of a sheet deflates in a thread while the next is laid out: its failure is the writer's.
    from coilpath import archive

    state, labels = _two_handles()
    monkeypatch.setattr(archive, "_engine", _Engine(fail=lambda chunk: b'tabSelected="1"' in bytes(chunk[:1000])))
    before = set(threading.enumerate())  # other tests may have left threads of their own (Dask's offload thread)
    with pytest.raises(OSError, match="disk full"):
        io.write_table_workbook(tmp_path / "result1.xlsx", state, labels)
    assert set(threading.enumerate()) <= before  # no writer thread left behind


def test_a_sheet_that_fails_waits_for_the_chunk_being_deflated(tmp_path, monkeypatch):
    # The second sheet's layout refuses a NaN while its first chunk is still deflating in its thread.
    from coilpath import archive

    state, labels = _two_handles()
    state.speed[0, 0] = np.nan
    monkeypatch.setattr(archive, "_engine", _Engine(slow=lambda chunk: True))
    before = set(threading.enumerate())
    with pytest.raises(ValueError, match="NaN or infinite"):
        io.write_table_workbook(tmp_path / "result1.xlsx", state, labels)
    assert set(threading.enumerate()) <= before  # waited for, not left running


def test_a_large_sheet_is_written_with_a_chunks_worth_of_memory(tmp_path, monkeypatch):
    # 2,000 handles x 301 instants: 1.2 million cells, ~60 MB of XML. Formatted 32,768 cells at a time, the
    # writer holds a few chunks (~3 MB each while formatted), not the sheet; the cells read back as written.
    import tracemalloc

    rng = np.random.default_rng(1)
    T, H = 301, 2000
    state = ChainState(
        np.arange(T, dtype=float), np.zeros((T, H)), rng.uniform(-50, 50, (T, H, 2)), np.zeros((T, H, 2)),
        rng.uniform(0, 2, (T, H)), np.zeros((T, H), dtype=int),
    )  # fmt: skip
    labels = [f"b{i}" for i in range(H)]
    tracemalloc.start()
    io.write_table_workbook(tmp_path / "big.xlsx", state, labels)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 40e6, peak  # the whole sheet's XML alone would be ~60 MB, formatted at once ~400 MB
    with zipfile.ZipFile(tmp_path / "big.xlsx") as z:
        assert z.testzip() is None
    wb = openpyxl.load_workbook(tmp_path / "big.xlsx", read_only=True)
    rows = list(wb["速度"].iter_rows(min_row=H + 1, max_row=H + 1, values_only=True))
    # the last row, read back exactly: each value is written as the shortest text of its rounding
    assert rows[0][0] == io.speed_labels(labels)[-1] and list(rows[0][1:]) == io._round(state.speed[:, -1]).tolist()
    wb.close()
