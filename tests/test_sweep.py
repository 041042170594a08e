"""Parameter sweeps (coilpath.sweep): the grid, one point's row, the table and its files, a sweep on Dask.

The tests of the Dask layer itself — existing clusters, killed workers, scheduler
addresses — are in test_parallel.py. The one sweep here runs on a LocalCluster started
by ``run_sweep`` (the ``dask`` extra is installed with the test extra: it never
skips). To stay fast on a 2-core machine the sweeps use a 31-body echelon (the paper's
lead and 30 standard bodies): the maximum lead speed is decided at the front of the
chain, so it is the same as for the 223-body echelon.
"""

from __future__ import annotations

import csv
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from coilpath import runner
from coilpath.errors import CoilpathError, InputError
from coilpath.formation import Body, Formation
from coilpath.parallel import DASK_HINT
from coilpath.runner import in_scenario_terms
from coilpath.scenario import SWEEP_STUDIES, ScenarioError, load_scenario, parse_scenario
from coilpath.studies import max_lead_speed, turnaround_geometry
from coilpath.sweep import (
    STUDY_COLUMNS,
    SweepResult,
    evaluate_point,
    flat_summary,
    result_columns,
    run_sweep,
    sweep_points,
)

REPO = Path(__file__).resolve().parents[1]

PITCHES = [round(1.2 + 0.1 * i, 10) for i in range(10)]
RADII = [4.0, 4.5, 5.0, 5.5, 6.0]  # 4.0 m: the 2.86 m lead link does not fit the tighter arc
STUDIES = ("turnaround", "max_speed")

SWEEP_TOML = f"""
name = "test-sweep"
[formation]
bodies = [
    {{ count = 1, length = 3.41, width = 0.30, hole = 0.275 }},
    {{ count = 30, length = 2.20, width = 0.30, hole = 0.275 }},
]
[limits]
speed_limit = 2.0
[sweep]
studies = ["turnaround", "max_speed"]
grid."turn.pitch" = {PITCHES!r}
grid."turn.radius" = {RADII!r}
heatmap = {{ x = "turn.pitch", y = "turn.radius", value = "max_speed.speed_mps" }}
"""


def _formation() -> Formation:
    return Formation([Body(3.41, 0.30, 0.275)] + [Body(2.20, 0.30, 0.275)] * 30)


@pytest.fixture(scope="module")
def scenario():
    return parse_scenario(SWEEP_TOML, "test-sweep")


@pytest.fixture(scope="module")
def expected(scenario) -> SweepResult:
    """The sweep table computed in this process, one point after another (no Dask)."""
    return SweepResult.from_rows(scenario, [evaluate_point(scenario, p, STUDIES) for p in sweep_points(scenario)])


def _cells_equal(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def _rows_equal(rows, other) -> bool:
    """Cell by cell, exactly, NaN equal to NaN."""
    rows, other = list(rows), list(other)
    return len(rows) == len(other) and all(
        len(r) == len(s) and all(_cells_equal(a, b) for a, b in zip(r, s, strict=True))
        for r, s in zip(rows, other, strict=True)
    )


# ---------------------------------------------------------------------------
# Points, rows and the table (no Dask)
# ---------------------------------------------------------------------------


def test_points_are_the_cartesian_product_in_a_stable_order(scenario):
    pts = sweep_points(scenario)
    assert len(pts) == 50
    assert pts == [{"turn.pitch": p, "turn.radius": r} for p in PITCHES for r in RADII]
    assert sweep_points(scenario) == pts


def test_row_schema_matches_the_study_summaries():
    """STUDY_COLUMNS are exactly the flattened summary() keys of each study."""
    f = _formation()
    assert list(flat_summary(turnaround_geometry(1.7, 4.5, 2.0).summary())) == list(STUDY_COLUMNS["turnaround"])
    ms = max_lead_speed(f, turn=turnaround_geometry(1.7, 4.5, 2.0), speed_limit=2.0)
    assert list(flat_summary(ms.summary())) == list(STUDY_COLUMNS["max_speed"])
    assert set(STUDY_COLUMNS) == set(SWEEP_STUDIES)
    cols = result_columns(["turn.pitch"], ["max_speed", "turnaround", "max_speed"])
    assert cols[0] == "turn.pitch" and cols[-1] == "error"
    assert cols[1:5] == tuple(f"max_speed.{c}" for c in STUDY_COLUMNS["max_speed"])


def test_other_studies_fill_their_columns():
    sc = parse_scenario(SWEEP_TOML)
    row = evaluate_point(sc.model_dump_json(), {"path.pitch": 0.55}, ["first_contact", "min_pitch", "trajectory"])
    assert row["error"] == ""
    for s in ("first_contact", "min_pitch", "trajectory"):
        assert all(math.isfinite(row[f"{s}.{c}"]) for c in STUDY_COLUMNS[s]), s
    assert row["first_contact.time_s"] == pytest.approx(412.473838, abs=1e-6)
    assert (row["first_contact.bodies.0"], row["first_contact.bodies.1"]) == (0.0, 8.0)


def test_failing_points_become_error_rows():
    sc = parse_scenario(SWEEP_TOML)
    # Infeasible geometry: the turnaround exists, the formation cannot traverse it.
    row = evaluate_point(sc, {"turn.pitch": 1.7, "turn.radius": 4.0}, STUDIES)
    with pytest.raises(InputError) as exc:
        max_lead_speed(_formation(), turn=turnaround_geometry(1.7, 4.0, 2.0), speed_limit=2.0)
    # The row names the scenario field behind the study's parameter.
    assert row["error"] == f"max_speed: {in_scenario_terms(exc.value, 'max_speed')}"
    assert "\n" not in row["error"]
    assert all(math.isnan(row[f"max_speed.{c}"]) for c in STUDY_COLUMNS["max_speed"])
    assert row["turnaround.length_m"] == turnaround_geometry(1.7, 4.0, 2.0).length
    # Values that do not make a valid scenario: every study NaN.
    row = evaluate_point(sc, {"turn.pitch": -1.0, "turn.radius": 4.5}, STUDIES)
    assert row["error"] == "scenario: turn.pitch: Input should be greater than 0"
    assert all(math.isnan(v) for k, v in row.items() if k.startswith(("turnaround.", "max_speed.")))


def test_unexpected_exceptions_are_marked(monkeypatch):
    real = runner.run_study

    def boom(sc, formation, name, state=None):
        if name == "turnaround":
            raise ZeroDivisionError("division by zero")
        return real(sc, formation, name, state)

    monkeypatch.setattr(runner, "run_study", boom)
    row = evaluate_point(parse_scenario(SWEEP_TOML), {"turn.pitch": 1.7, "turn.radius": 4.5}, STUDIES)
    assert row["error"] == "turnaround: unexpected ZeroDivisionError: division by zero"
    assert math.isfinite(row["max_speed.speed_mps"])


@pytest.mark.parametrize(
    ("grid", "message"),
    [
        ('grid."turn.radius" = []', "empty grid for 'turn.radius'"),
        ('grid."turn.colour" = [1.0]', "unknown parameter 'turn.colour'"),
        ('grid."turn" = [1.0]', "unknown parameter 'turn'"),
        ('grid."outputs.csv" = [1.0]', "unknown parameter 'outputs.csv'"),
    ],
)
def test_bad_grids_are_rejected(grid, message):
    with pytest.raises(ScenarioError) as exc:
        parse_scenario(f'[sweep]\nstudies = ["turnaround"]\n{grid}\n', "bad.toml")
    assert message in str(exc.value)
    assert exc.value.problems[0].startswith("bad.toml: sweep")


def test_run_sweep_rejects_what_it_cannot_run_before_starting_dask():
    with pytest.raises(CoilpathError, match=r"no \[sweep\] table"):
        run_sweep(parse_scenario("name = 'plain'"))
    with pytest.raises(CoilpathError, match="empty"):
        run_sweep(parse_scenario("[sweep]\nstudies = ['turnaround']"))
    bad_value = SWEEP_TOML.replace('value = "max_speed.speed_mps"', 'value = "max_speed.sped"')
    t0 = time.perf_counter()
    with pytest.raises(CoilpathError, match=r"heatmap value 'max_speed\.sped' is not a result"):
        run_sweep(parse_scenario(bad_value))
    assert time.perf_counter() - t0 < 1.0  # rejected before any cluster starts


def test_shipped_scenario_is_a_50_point_pitch_radius_sweep():
    sc = load_scenario(REPO / "scenarios" / "sweep_pitch_radius.toml")
    assert set(sc.sweep.grid) == {"turn.pitch", "turn.radius"}
    assert len(sweep_points(sc)) >= 50
    assert sc.sweep.studies == ["turnaround", "max_speed"]
    assert sc.sweep.heatmap.value == "max_speed.speed_mps"


def test_missing_dask_gives_a_one_line_hint(monkeypatch, scenario):
    monkeypatch.setitem(sys.modules, "dask", None)
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(CoilpathError) as exc:
        run_sweep(scenario)
    assert str(exc.value) == DASK_HINT


def test_core_imports_without_dask():
    code = (
        "import sys, importlib.abc\n"
        "class Block(importlib.abc.MetaPathFinder):\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] in ('dask', 'distributed', 'pyarrow'):\n"
        "            raise ImportError(name)\n"
        "sys.meta_path.insert(0, Block())\n"
        "import coilpath, coilpath.sweep, coilpath.parallel, coilpath.studies, coilpath.scenario\n"
        "from coilpath.errors import CoilpathError\n"
        'sc = coilpath.scenario.parse_scenario(\'[sweep]\\nstudies=["turnaround"]\\ngrid."turn.radius"=[4.5]\')\n'
        "row = coilpath.sweep.evaluate_point(sc, {'turn.radius': 4.5}, ['turnaround'])\n"
        "assert row['error'] == '', row\n"
        "try:\n"
        "    coilpath.sweep.run_sweep(sc)\n"
        "except CoilpathError as e:\n"
        "    print(e)\n"
        "assert not any(m.split('.')[0] in ('dask', 'distributed') for m in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == DASK_HINT


def test_parquet_without_pyarrow_is_a_clear_error(monkeypatch, expected, tmp_path):
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    monkeypatch.setitem(sys.modules, "pyarrow.parquet", None)
    with pytest.raises(CoilpathError, match="needs pyarrow"):
        expected.to_parquet(tmp_path / "t.parquet")


# ---------------------------------------------------------------------------
# A sweep on Dask
# ---------------------------------------------------------------------------


def test_local_cluster_sweep_matches_single_point_studies(scenario, expected, capfd):
    calls = []
    res = run_sweep(scenario, n_workers=2, progress=lambda done, total: calls.append((done, total)))
    out, err = capfd.readouterr()
    assert (out, err) == ("", "")  # nothing printed, workers included
    assert calls[0] == (0, 50) and calls[-1] == (50, 50)
    assert [d for d, _ in calls] == list(range(51))

    assert res.n_points == 50 and res.columns == expected.columns
    assert res == expected
    formation = _formation()
    i_err = res.columns.index("error")
    n_bad = 0
    for point, row in zip(sweep_points(scenario), res.records(), strict=True):
        p, r = point["turn.pitch"], point["turn.radius"]
        assert (row["turn.pitch"], row["turn.radius"]) == (p, r)
        turn = turnaround_geometry(pitch=p, turn_radius=r, ratio=2.0)
        for key, value in flat_summary(turn.summary()).items():
            assert row[f"turnaround.{key}"] == value, (p, r, key)  # exactly equal floats
        try:
            ms = max_lead_speed(formation, turn=turnaround_geometry(p, r, 2.0), speed_limit=2.0)
        except CoilpathError as e:
            n_bad += 1
            assert r == 4.0
            assert row["error"] == f"max_speed: {in_scenario_terms(e, 'max_speed')}"
            assert all(math.isnan(row[f"max_speed.{c}"]) for c in STUDY_COLUMNS["max_speed"])
        else:
            assert row["error"] == ""
            for key, value in ms.summary().items():
                assert row[f"max_speed.{key}"] == value, (p, r, key)
    assert n_bad == 10 == res.n_errors == sum(1 for row in res.rows if row[i_err])


# ---------------------------------------------------------------------------
# The table, its files and its heat-map grid
# ---------------------------------------------------------------------------


def test_csv_and_parquet_outputs_read_back_equal(expected, tmp_path):
    path = expected.to_csv(tmp_path / "sweep.csv")
    with path.open(newline="", encoding="utf-8") as fh:
        header, *body = list(csv.reader(fh))
    assert tuple(header) == expected.columns
    back = [
        tuple(v if c == "error" else (float(v) if v else math.nan) for c, v in zip(header, r, strict=True))
        for r in body
    ]
    assert len(back) == expected.n_points
    assert _rows_equal(back, expected.rows)

    import pyarrow.parquet as pq

    table = pq.read_table(expected.to_parquet(tmp_path / "sweep.parquet")).to_pydict()
    assert tuple(table) == expected.columns
    rows = list(zip(*table.values(), strict=True))
    assert _rows_equal(rows, expected.rows)


def test_value_grid_is_the_heat_map_of_one_result(expected):
    g = expected.value_grid()  # the scenario's [sweep.heatmap]
    assert (g.x, g.y, g.value, g.name) == ("turn.pitch", "turn.radius", "max_speed.speed_mps", "test-sweep")
    assert g.xs == tuple(PITCHES) and g.ys == tuple(RADII) and g.fixed == {}
    assert g.z.shape == (5, 10) and int(np.isnan(g.z).sum()) == 10  # R = 4.0 m: no admissible speed
    records = expected.records()
    for j, r in enumerate(RADII):
        for k, p in enumerate(PITCHES):
            row = records[k * len(RADII) + j]
            assert (row["turn.pitch"], row["turn.radius"]) == (p, r)
            assert _cells_equal(float(g.z[j, k]), row["max_speed.speed_mps"])
    assert np.isnan(g.z[0]).all() and np.isfinite(g.z[1:]).all()
    # Another result, axes swapped.
    h = expected.value_grid("turn.radius", "turn.pitch", "turnaround.length_m")
    assert h.z.shape == (10, 5) and float(h.z[5, 2]) == records[5 * 5 + 2]["turnaround.length_m"]
    with pytest.raises(InputError, match="heatmap x"):
        expected.value_grid(x="turn.arc_ratio")
    with pytest.raises(InputError, match="heatmap y"):
        expected.value_grid(y="turn.pitch")
    with pytest.raises(CoilpathError, match="heatmap value 'error' is not a result"):
        expected.value_grid(value="error")


def test_value_grid_of_three_parameters_fixes_the_others():
    sc = parse_scenario(
        '[sweep]\nstudies = ["turnaround"]\ngrid."turn.pitch" = [1.5, 1.7]\ngrid."turn.radius" = [4.5, 5.0]\n'
        'grid."turn.arc_ratio" = [2.0, 3.0]\n'
        'heatmap = { x = "turn.pitch", y = "turn.radius", value = "turnaround.length_m" }'
    )
    t = SweepResult.from_rows(sc, [evaluate_point(sc, p, ["turnaround"]) for p in sweep_points(sc)])
    first, other = t.value_grid(), t.value_grid(at={"turn.arc_ratio": 3.0})
    assert first.fixed == {"turn.arc_ratio": 2.0} and other.fixed == {"turn.arc_ratio": 3.0}
    assert float(first.z[1, 0]) == turnaround_geometry(1.5, 5.0, 2.0).length
    assert float(other.z[1, 0]) == turnaround_geometry(1.5, 5.0, 3.0).length
    with pytest.raises(CoilpathError, match="no heat-map axes"):
        SweepResult(t.columns, t.rows, t.parameters, t.axes, t.studies).value_grid()
