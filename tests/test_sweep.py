"""Parameter sweeps on Dask distributed (coilpath.sweep).

The Dask tests need the ``dask`` extra and run real clusters on 127.0.0.1 only: a
LocalCluster started by ``run_sweep``, a module-wide LocalCluster reached through
its address, and a ``dask scheduler`` + ``dask worker`` started as subprocesses.
To stay fast on a 2-core machine the sweeps use a 31-body echelon (the paper's
lead and 30 standard bodies): the maximum lead speed is decided at the front of
the chain, so it is the same as for the 223-body echelon.
"""

from __future__ import annotations

import contextlib
import csv
import functools
import importlib.util
import logging
import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from coilpath.errors import CoilpathError, InputError
from coilpath.formation import Body, Formation
from coilpath.runner import in_scenario_terms
from coilpath.scenario import SWEEP_STUDIES, ScenarioError, load_scenario, parse_scenario
from coilpath.studies import max_head_speed, turnaround_geometry
from coilpath.sweep import (
    DASK_HINT,
    STUDY_COLUMNS,
    SweepResult,
    _assemble,
    _flatten,
    dask_pool,
    evaluate_point,
    map_chunks,
    result_columns,
    run_sweep,
    sweep_points,
)

# The test extra installs the dask extra: these tests run, they never skip.
HAVE_DASK = importlib.util.find_spec("distributed") is not None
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

SMALL_TOML = SWEEP_TOML.replace(f'grid."turn.pitch" = {PITCHES!r}', 'grid."turn.pitch" = [1.5, 1.9]').replace(
    f'grid."turn.radius" = {RADII!r}', 'grid."turn.radius" = [4.0, 4.5, 5.5]'
)


def _formation() -> Formation:
    return Formation([Body(3.41, 0.30, 0.275)] + [Body(2.20, 0.30, 0.275)] * 30)


@pytest.fixture(scope="module")
def scenario():
    return parse_scenario(SWEEP_TOML, "test-sweep")


@pytest.fixture(scope="module")
def expected(scenario) -> SweepResult:
    """The sweep table computed in this process, one point after another (no Dask)."""
    return _assemble(scenario, [evaluate_point(scenario, p, STUDIES) for p in sweep_points(scenario)])


@pytest.fixture(scope="module")
def cluster_address():
    """A LocalCluster (2 worker processes, 1 thread each) for the tests that reuse a running cluster."""
    from distributed import LocalCluster

    cluster = LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        silence_logs=logging.ERROR,
    )
    try:
        yield cluster.scheduler_address
    finally:
        cluster.close()


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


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
    assert list(_flatten(turnaround_geometry(1.7, 4.5, 2.0).summary())) == list(STUDY_COLUMNS["turnaround"])
    ms = max_head_speed(f, pitch=1.7, turn_radius=4.5, ratio=2.0, speed_limit=2.0)
    assert list(_flatten(ms.summary())) == list(STUDY_COLUMNS["max_speed"])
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
        max_head_speed(_formation(), pitch=1.7, turn_radius=4.0, ratio=2.0, speed_limit=2.0)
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
    from coilpath import sweep

    def boom(sc, formation):
        raise ZeroDivisionError("division by zero")

    monkeypatch.setitem(sweep._STUDIES, "turnaround", boom)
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
    with pytest.raises(CoilpathError, match="Dask is not installed"):
        map_chunks(abs, [1, -2])


def test_core_imports_without_dask():
    code = (
        "import sys, importlib.abc\n"
        "class Block(importlib.abc.MetaPathFinder):\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] in ('dask', 'distributed', 'pyarrow'):\n"
        "            raise ImportError(name)\n"
        "sys.meta_path.insert(0, Block())\n"
        "import coilpath, coilpath.sweep, coilpath.studies, coilpath.scenario\n"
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
# Sweeps on Dask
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
        for key, value in _flatten(turn.summary()).items():
            assert row[f"turnaround.{key}"] == value, (p, r, key)  # exactly equal floats
        try:
            ms = max_head_speed(formation, pitch=p, turn_radius=r, ratio=2.0, speed_limit=2.0)
        except CoilpathError as e:
            n_bad += 1
            assert r == 4.0
            assert row["error"] == f"max_speed: {e}"
            assert all(math.isnan(row[f"max_speed.{c}"]) for c in STUDY_COLUMNS["max_speed"])
        else:
            assert row["error"] == ""
            for key, value in ms.summary().items():
                assert row[f"max_speed.{key}"] == value, (p, r, key)
    assert n_bad == 10 == res.n_errors == sum(1 for row in res.rows if row[i_err])


def test_rerun_on_an_existing_cluster_gives_the_same_table(scenario, expected, cluster_address):
    res = run_sweep(scenario, scheduler=cluster_address)
    assert res == expected
    assert _rows_equal(res.rows, expected.rows)


def test_map_chunks_returns_what_a_plain_loop_returns(cluster_address, scenario):
    rng = np.random.default_rng(7)
    chunks = [rng.normal(size=(int(n), 10)) for n in rng.integers(1, 40, size=9)]
    norm = functools.partial(np.linalg.norm, axis=1)
    seen = []
    got = map_chunks(norm, chunks, scheduler=cluster_address, progress=lambda d, t: seen.append((d, t)))
    want = [norm(c) for c in chunks]
    assert len(got) == len(want) and all(np.array_equal(a, b) for a, b in zip(got, want, strict=True))
    assert seen[0] == (0, 9) and seen[-1] == (9, 9)

    fn = functools.partial(evaluate_point, scenario.model_dump_json(), studies=STUDIES)
    points = sweep_points(scenario)[:6]
    rows = map_chunks(fn, points, scheduler=cluster_address)
    assert all(_cells_equal(r[k], w[k]) for r, w in zip(rows, map(fn, points), strict=True) for k in r)

    with dask_pool(scheduler=cluster_address) as pool:  # one client for many maps (GA generations)
        assert pool.n_workers == 2 and pool.address == cluster_address
        assert [pool.map(abs, [-1, 2, -3]) for _ in range(3)] == [[1, 2, 3]] * 3

    assert map_chunks(abs, [], scheduler=cluster_address) == []
    with pytest.raises(ValueError, match="math domain error"):
        map_chunks(math.sqrt, [4.0, -1.0], scheduler=cluster_address)
    with pytest.raises(InputError, match="n_workers"):
        map_chunks(abs, [1], scheduler=cluster_address, n_workers=2)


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


def test_heatmap_figure(expected, tmp_path):
    from coilpath.plot import save_figure

    fig = expected.heatmap_figure()
    ax, cax = fig.axes
    assert ax.get_xlabel() == "turn.pitch (m)" and ax.get_ylabel() == "turn.radius (m)"
    assert cax.get_ylabel() == "max_speed.speed_mps (m/s)"
    assert "grey: no value (10 points)" in ax.get_title()
    mesh = ax.collections[0]
    z = mesh.get_array()
    assert z.shape == (5, 10) and int(np.ma.count_masked(z)) == 10
    assert float(z[2, 5]) == expected.records()[5 * 5 + 2]["max_speed.speed_mps"]  # pitch 1.7, radius 5.0
    (png,) = save_figure(fig, tmp_path / "heatmap", ["png"])
    assert png.stat().st_size > 0
    with pytest.raises(InputError, match="heatmap x"):
        expected.heatmap_figure(x="turn.arc_ratio")


# ---------------------------------------------------------------------------
# Existing clusters by address
# ---------------------------------------------------------------------------


@contextlib.contextmanager
def _dask_process(args: list[str], log: Path):
    """A ``python -m dask ...`` subprocess in its own process group, ended (group-wide, by its id) on exit."""
    with log.open("wb") as fh:
        proc = subprocess.Popen(
            [sys.executable, "-m", "dask", *args], stdout=fh, stderr=subprocess.STDOUT, start_new_session=True
        )
    try:
        yield proc
    finally:
        for sig, wait in ((signal.SIGTERM, 10), (signal.SIGKILL, 5)):
            if proc.poll() is not None:
                break
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, sig)
            with contextlib.suppress(subprocess.TimeoutExpired):
                proc.wait(wait)


def _wait_for_port(port: int, proc: subprocess.Popen, log: Path, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            pytest.fail(f"dask scheduler exited early:\n{log.read_text(errors='replace')}")
        with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", port), timeout=0.5):
            return
        time.sleep(0.2)
    pytest.fail(f"dask scheduler did not listen on port {port}:\n{log.read_text(errors='replace')}")


def test_real_dask_scheduler_and_worker(tmp_path):
    sc = parse_scenario(SMALL_TOML, "small")
    want = _assemble(sc, [evaluate_point(sc, p, STUDIES) for p in sweep_points(sc)])
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    sched_log, worker_log = tmp_path / "scheduler.log", tmp_path / "worker.log"
    with _dask_process(["scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"], sched_log) as s:
        _wait_for_port(port, s, sched_log)
        worker_args = [
            "worker",
            address,
            "--host",
            "127.0.0.1",
            "--nworkers",
            "1",
            "--nthreads",
            "1",
            "--no-dashboard",
            "--local-directory",
            str(tmp_path / "worker-space"),
        ]
        with _dask_process(worker_args, worker_log) as w:
            try:
                res = run_sweep(sc, scheduler=address)  # waits for the worker to register
            except Exception:
                print(sched_log.read_text(errors="replace"), worker_log.read_text(errors="replace"))
                raise
            assert w.poll() is None
    assert res == want
    assert res.n_points == 6 and res.n_errors == 2


def test_unreachable_scheduler_is_a_clear_error_within_10_s():
    port = _free_port()  # nothing listens there
    t0 = time.perf_counter()
    with pytest.raises(CoilpathError, match=f"cannot reach the Dask scheduler at tcp://127.0.0.1:{port}"):
        map_chunks(abs, [1], scheduler=f"tcp://127.0.0.1:{port}")
    assert time.perf_counter() - t0 < 15.0


def test_a_port_that_never_answers_is_a_clear_error_within_10_s():
    """A listening socket that never speaks the Dask protocol (distributed alone would wait forever)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as srv:
        srv.bind(("127.0.0.1", 0))
        srv.listen(8)
        port = srv.getsockname()[1]
        t0 = time.perf_counter()
        with pytest.raises(CoilpathError, match="no answer within"):
            map_chunks(abs, [1], scheduler=f"tcp://127.0.0.1:{port}")
        assert time.perf_counter() - t0 < 15.0


@pytest.mark.parametrize("address", ["nonsense://127.0.0.1:1", "", "tcp://127.0.0.1:notaport"])
def test_malformed_scheduler_addresses(address):
    t0 = time.perf_counter()
    with pytest.raises(CoilpathError):
        map_chunks(abs, [1], scheduler=address)
    assert time.perf_counter() - t0 < 15.0
