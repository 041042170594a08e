"""Tests for coilpath.io: contest labels, rounding, tidy CSV, staged publishing (more in test_output.py)."""

import csv
import os

import numpy as np
import pytest

from coilpath import io, output
from coilpath.formation import bench_dragon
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
