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
import json
import math
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from coilpath.errors import CoilpathError, InputError
from coilpath.formation import Body, Formation
from coilpath.runner import in_scenario_terms
from coilpath.scenario import SWEEP_STUDIES, ScenarioError, load_scenario, parse_scenario
from coilpath.studies import max_lead_speed, turnaround_geometry
from coilpath.sweep import (
    DASK_HINT,
    STUDY_COLUMNS,
    SweepResult,
    _assemble,
    _flatten,
    _local_cluster_options,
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
    """A LocalCluster (2 worker processes, 1 thread each, no fixed port) for the tests that reuse a running cluster."""
    from distributed import LocalCluster

    cluster = LocalCluster(n_workers=2, **_local_cluster_options())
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
    ms = max_lead_speed(f, pitch=1.7, turn_radius=4.5, ratio=2.0, speed_limit=2.0)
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
        max_lead_speed(_formation(), pitch=1.7, turn_radius=4.0, ratio=2.0, speed_limit=2.0)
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
            ms = max_lead_speed(formation, pitch=p, turn_radius=r, ratio=2.0, speed_limit=2.0)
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
        _end(proc)


def _end(proc: subprocess.Popen, signals=((signal.SIGTERM, 10), (signal.SIGKILL, 5))) -> None:
    for sig, wait in signals:
        if proc.poll() is not None:
            return
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, sig)
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.wait(wait)


@contextlib.contextmanager
def _dask_cluster(tmp_path: Path, *, nanny: bool = True):
    """A real ``dask scheduler`` and one ``dask worker`` (1 thread) on 127.0.0.1, every port chosen by the OS.

    Yields ``(address, scheduler, worker)``; the address is read back from the
    scheduler file. With ``nanny=False`` the worker process is the one that computes
    (no nanny to restart it when it is killed).
    """
    sched_file = tmp_path / "scheduler.json"
    sched_log, worker_log = tmp_path / "scheduler.log", tmp_path / "worker.log"
    sched_args = ["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard"]
    sched_args += ["--dashboard-address", "127.0.0.1:0", "--scheduler-file", str(sched_file)]
    with _dask_process(sched_args, sched_log) as sched:
        deadline = time.monotonic() + 60.0
        address = None
        while address is None:
            if sched.poll() is not None or time.monotonic() > deadline:
                pytest.fail(f"dask scheduler did not start:\n{sched_log.read_text(errors='replace')}")
            with contextlib.suppress(OSError, ValueError, KeyError):
                address = json.loads(sched_file.read_text())["address"]
            time.sleep(0.1)
        worker_args = ["worker", address, "--host", "127.0.0.1", "--nthreads", "1", "--no-dashboard"]
        worker_args += ["--local-directory", str(tmp_path / "worker-space")]
        worker_args += ["--nworkers", "1"] if nanny else ["--no-nanny"]
        with _dask_process(worker_args, worker_log) as worker:
            try:
                yield address, sched, worker
            except BaseException:
                print(sched_log.read_text(errors="replace"), worker_log.read_text(errors="replace"))
                raise


def test_real_dask_scheduler_and_worker(tmp_path):
    sc = parse_scenario(SMALL_TOML, "small")
    want = _assemble(sc, [evaluate_point(sc, p, STUDIES) for p in sweep_points(sc)])
    with _dask_cluster(tmp_path) as (address, _, worker):
        assert address.startswith("tcp://127.0.0.1:")
        res = run_sweep(sc, scheduler=address)  # waits for the worker to register
        assert worker.poll() is None
    assert res == want
    assert res.n_points == 6 and res.n_errors == 2 and res.n_lost == 0


# A sweep whose points take ~0.5 s each on one worker thread (the minimum pitch of a
# 31-body echelon): a worker killed after the second point is in the middle of it.
SLOW_TOML = """
name = "slow-sweep"
[formation]
bodies = [
    { count = 1, length = 3.41, width = 0.30, hole = 0.275 },
    { count = 30, length = 2.20, width = 0.30, hole = 0.275 },
]
[sweep]
studies = ["min_pitch"]
grid."path.pitch" = [0.5, 0.55, 0.6, 0.65, 0.7, 0.75, 0.8, 0.85]
"""


def _kill_at(monkeypatch, n_done: int, proc: subprocess.Popen, seen: list) -> None:
    """Make the next ``run_sweep`` SIGKILL ``proc`` (its process group) once ``n_done`` points are done.

    Only the trigger is added: the real ``run_sweep`` runs on the real cluster.
    """
    from coilpath import sweep

    real = sweep.run_sweep

    def run_sweep_and_kill(*args, progress=None, **kwargs):
        def hook(done, total):
            seen.append((done, total))
            if done == n_done and proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
            if progress is not None:
                progress(done, total)

        return real(*args, progress=hook, **kwargs)

    monkeypatch.setattr(sweep, "run_sweep", run_sweep_and_kill)


def test_a_sweep_whose_worker_is_killed_exits_3_with_one_line(tmp_path, monkeypatch, capfd):
    """SIGKILL the only worker mid-sweep: the computed rows are written, the lost ones counted, exit status 3."""
    from coilpath import cli, sweep

    sc_path = tmp_path / "slow.toml"
    sc_path.write_text(SLOW_TOML, encoding="utf-8")
    sc = load_scenario(sc_path)
    points = sweep_points(sc)
    assert len(points) == 8
    monkeypatch.setattr(sweep, "WORKER_LOSS_WAIT", 2.0)  # no worker for 2 s: give up (10 s by default)
    seen: list = []
    out = tmp_path / "out"
    with _dask_cluster(tmp_path, nanny=False) as (address, sched, worker):
        _kill_at(monkeypatch, 2, worker, seen)
        t0 = time.perf_counter()
        code = cli.main(["sweep", str(sc_path), "--scheduler", address, "--out", str(out), "--quiet"])
        elapsed = time.perf_counter() - t0
        assert worker.poll() is not None and sched.poll() is None  # the worker was killed, not the scheduler
    captured = capfd.readouterr()  # file descriptors: Dask's own log handlers included
    assert code == 3, captured.err
    lines = captured.err.splitlines()
    assert len(lines) == 1 and "Traceback" not in captured.err, captured.err
    m = re.fullmatch(r"coilpath: error: (\d+) of 8 sweep points were lost: (.*)", lines[0])
    assert m, lines[0]
    n_lost = int(m.group(1))
    assert 1 <= n_lost <= 6
    assert "every Dask worker died and none came back within 2 s" in m.group(2)
    assert seen[0] == (0, 8) and seen[-1] == (8, 8)
    assert elapsed < 30.0

    with (out / "sweep.csv").open(newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["path.pitch"]) for r in rows] == [p["path.pitch"] for p in points]
    lost = [r for r in rows if r["error"].startswith("lost: ")]
    assert len(lost) == n_lost
    assert all(r["min_pitch.pitch_m"] == "" for r in lost)
    computed = [(p, r) for p, r in zip(points, rows, strict=True) if not r["error"]]
    assert len(computed) == 8 - n_lost >= 2
    for p, r in computed:  # the rows it has are the right ones
        want = evaluate_point(sc, p, ["min_pitch"])
        assert float(r["min_pitch.pitch_m"]) == want["min_pitch.pitch_m"]  # CSV floats are exact (repr)


def test_a_killed_worker_is_replaced_and_its_points_retried(tmp_path):
    """SIGKILL the worker process under its nanny mid-sweep: the nanny starts a new one, no point is lost."""
    from distributed import Client

    sc = parse_scenario(SLOW_TOML.replace("0.5, 0.55, 0.6, 0.65, 0.7, 0.75, 0.8, 0.85", "0.5, 0.6, 0.7, 0.8"), "retry")
    want = _assemble(sc, [evaluate_point(sc, p, ["min_pitch"]) for p in sweep_points(sc)])
    with _dask_cluster(tmp_path) as (address, _, _):
        with Client(address, set_as_default=False) as c:
            c.wait_for_workers(1, timeout=30)
            (pid,) = c.run(os.getpid).values()

        def kill_worker(done, total):
            if done == 1:
                os.kill(pid, signal.SIGKILL)  # the worker process only; its nanny lives on

        res = run_sweep(sc, scheduler=address, progress=kill_worker)
        with Client(address, set_as_default=False) as c:
            (new_pid,) = c.run(os.getpid).values()
    assert new_pid != pid
    assert res.n_lost == 0 and res.n_errors == 0
    assert res == want


def test_a_sweep_whose_scheduler_dies_raises_sweep_incomplete(tmp_path, capfd):
    from coilpath.sweep import SweepIncomplete

    sc = parse_scenario(SLOW_TOML, "slow")
    seen = []
    with _dask_cluster(tmp_path) as (address, sched, _):

        def kill_scheduler(done, total):
            seen.append(done)
            if done == 2:
                os.killpg(sched.pid, signal.SIGKILL)

        t0 = time.perf_counter()
        with pytest.raises(SweepIncomplete) as exc:
            run_sweep(sc, scheduler=address, progress=kill_scheduler)
        assert time.perf_counter() - t0 < 30.0
    assert capfd.readouterr() == ("", "")  # no Dask log lines, no tracebacks
    e = exc.value
    assert e.n_total == 8 and 1 <= e.n_lost <= 6 and e.result.n_lost == e.n_lost
    assert str(e) == f"{e.n_lost} of 8 sweep points were lost: the connection to the Dask scheduler was lost"
    assert e.result.n_points == 8 and e.result.n_errors == e.n_lost  # no study failed
    errors = e.result.column("error")
    assert sum(1 for x in errors if x == "lost: the connection to the Dask scheduler was lost") == e.n_lost


def test_tasks_that_kill_their_worker_are_lost_not_rows_of_errors():
    """A task whose worker dies (KilledWorker once Dask gives up on it) is lost: WorkersLost, never a silent row."""
    import dask

    from coilpath.sweep import WorkersLost

    # Dask reschedules a task whose worker died up to allowed-failures times; 0 makes the first death final.
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}), pytest.raises(WorkersLost) as exc:
        map_chunks(os._exit, [3], n_workers=1)  # the worker process exits with status 3
    assert exc.value.n_lost == 1 and exc.value.n_total == 1
    assert str(exc.value) == "1 of 1 tasks were lost: their Dask workers died while computing them (out of memory?)"


def test_a_local_cluster_starts_while_port_8787_is_taken():
    """Hold the dashboard's default port (or find it held): the cluster starts without a warning, on other ports.

    pytest turns warnings into errors here, so distributed's "Port 8787 is already in
    use" warning would fail the test.
    """
    holder = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    try:
        with contextlib.suppress(OSError):  # taken already: the condition under test holds anyway
            holder.bind(("127.0.0.1", 8787))
            holder.listen(1)
        with dask_pool(n_workers=1) as pool:
            assert pool.map(abs, [-2]) == [2]
            host, port = pool.address.removeprefix("tcp://").rsplit(":", 1)
            assert host == "127.0.0.1" and int(port) not in (8786, 8787)
            http = pool._client.scheduler_info()["services"]
            assert http and all(p != 8787 for p in http.values())
    finally:
        holder.close()


class _Listener:
    """A TCP server on 127.0.0.1 with an OS-chosen port that greets each connection with ``greeting``.

    ``greeting=None`` accepts and says nothing (as an HTTP server waiting for a
    request); ``close=True`` closes each connection at once.
    """

    def __init__(self, greeting: bytes | None = None, close: bool = False) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(8)
        self.port = self.sock.getsockname()[1]
        self.greeting, self.close_at_once = greeting, close
        self.conns: list[socket.socket] = []
        self.stop = threading.Event()
        self.sock.settimeout(0.05)  # closing a socket does not wake a blocked accept(): poll the stop flag
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self) -> None:
        while not self.stop.is_set():
            try:
                conn, _ = self.sock.accept()
            except TimeoutError:
                continue
            except OSError:
                return
            if self.greeting is not None:
                with contextlib.suppress(OSError):
                    conn.sendall(self.greeting)
            if self.close_at_once:
                conn.close()
            else:
                self.conns.append(conn)

    def __enter__(self) -> str:
        return f"tcp://127.0.0.1:{self.port}"

    def __exit__(self, *exc) -> None:
        self.stop.set()
        self.thread.join(5)
        self.sock.close()
        for c in self.conns:
            c.close()


@contextlib.contextmanager
def _http_server():
    """A real HTTP server (the standard library's) on 127.0.0.1, port chosen by the OS."""
    import http.server

    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args):
            pass

    srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Quiet)
    th = threading.Thread(target=srv.serve_forever, daemon=True)
    th.start()
    try:
        yield f"tcp://127.0.0.1:{srv.server_address[1]}"
    finally:
        srv.shutdown()
        srv.server_close()
        th.join(5)


def _one_line_exit_2(address: str, capfd, tmp_path: Path, within: float = 5.0) -> str:
    """Run ``coilpath sweep --scheduler address`` in-process; assert exit 2, one line, ``within`` s; the message."""
    from coilpath import cli

    sc_path = tmp_path / "small.toml"
    sc_path.write_text(SMALL_TOML, encoding="utf-8")
    t0 = time.perf_counter()
    code = cli.main(["sweep", str(sc_path), "--scheduler", address, "--out", str(tmp_path / "out"), "--quiet"])
    elapsed = time.perf_counter() - t0
    captured = capfd.readouterr()
    lines = captured.err.splitlines()
    assert code == 2 and len(lines) == 1 and captured.out == "", captured
    assert lines[0].startswith("coilpath: error: ")
    assert elapsed < within, (address, elapsed)
    assert not (tmp_path / "out").exists()
    return lines[0].removeprefix("coilpath: error: ")


def test_a_port_outside_1_65535_is_a_bad_port_at_once(capfd, tmp_path):
    for port in (99999, 0, 65536):
        t0 = time.perf_counter()
        msg = _one_line_exit_2(f"tcp://127.0.0.1:{port}", capfd, tmp_path)
        assert msg == f"bad Dask scheduler address 'tcp://127.0.0.1:{port}': bad port {port}, allowed 1–65535"
        assert time.perf_counter() - t0 < 2.0  # parsed, not a connection attempt that times out


def test_an_http_server_is_not_a_dask_scheduler(capfd, tmp_path):
    with _http_server() as address:
        msg = _one_line_exit_2(address, capfd, tmp_path)
    assert msg.startswith(f"{address} is not a Dask scheduler: it accepts connections but sent no Dask handshake")


@pytest.mark.parametrize(
    ("greeting", "close", "message"),
    [
        (b"HTTP/1.0 400 Bad Request\r\n\r\n", False, "it greets in another protocol ('HTTP/1.0'…)"),
        (b"SSH-2.0-OpenSSH_9.6\r\n", False, "it greets in another protocol ('SSH-2.0-'…)"),
        (None, True, "it closed the connection at once"),
        (None, False, "sent no Dask handshake within 2 s"),
    ],
)
def test_servers_that_are_not_dask_schedulers(greeting, close, message, capfd, tmp_path):
    with _Listener(greeting, close) as address:
        msg = _one_line_exit_2(address, capfd, tmp_path)
    assert msg.startswith(f"{address} is not a Dask scheduler: ") and message in msg, msg


def test_nothing_listening_is_named(capfd, tmp_path):
    port = _free_port()  # nothing listens there
    msg = _one_line_exit_2(f"tcp://127.0.0.1:{port}", capfd, tmp_path)
    assert (
        msg == f"nothing listens at tcp://127.0.0.1:{port} (connection refused): is the Dask scheduler running there?"
    )


def test_a_dask_worker_is_not_a_scheduler(cluster_address, capfd, tmp_path):
    from distributed import Client

    with Client(cluster_address, set_as_default=False) as c:
        worker = next(iter(c.scheduler_info()["workers"]))
    msg = _one_line_exit_2(worker, capfd, tmp_path)
    assert msg == f"{worker} is not a Dask scheduler (it answered as 'Worker')"


@pytest.mark.parametrize(
    ("address", "message"),
    [
        ("nonsense://127.0.0.1:1", "unknown scheme 'nonsense'; use tcp://HOST:PORT"),
        ("http://127.0.0.1:8787", "http:// is a web address (a dashboard?)"),
        ("tcp://127.0.0.1:notaport", "the port 'notaport' is not a number"),
        ("tcp://127.0.0.1", "no port; use tcp://HOST:PORT"),
        ("tcp://:8786", "no host"),
        ("  ", "scheduler = '  ' is out of range"),
    ],
)
def test_malformed_scheduler_addresses(address, message, capfd, tmp_path):
    t0 = time.perf_counter()
    with pytest.raises(CoilpathError) as exc:
        map_chunks(abs, [1], scheduler=address)
    assert message in str(exc.value)
    assert time.perf_counter() - t0 < 2.0
    assert message in _one_line_exit_2(address, capfd, tmp_path)


def test_an_unresolvable_host_is_named(capfd, tmp_path):
    from coilpath.sweep import CONNECT_TIMEOUT

    # .invalid never resolves (RFC 2606); a machine without a name service may take the whole lookup timeout.
    msg = _one_line_exit_2("tcp://no-such-host.invalid:8786", capfd, tmp_path, within=CONNECT_TIMEOUT + 3.0)
    assert msg.startswith("cannot find the host 'no-such-host.invalid' of the Dask scheduler address")


# ---------------------------------------------------------------------------
# coilpath design on Dask
# ---------------------------------------------------------------------------


def test_design_with_lost_workers_exits_3_with_one_line(monkeypatch, capfd, tmp_path):
    """The designer's population chunks on a real LocalCluster whose worker dies: one line, exit 3, nothing written."""
    import dask

    from coilpath import cli, design

    def design_that_kills_its_worker(formation, *, map_fn=None, **kwargs):
        assert map_fn is not None  # --workers 2: evaluated on Dask
        return map_fn(os._exit, [3])  # the worker process exits while computing the chunk

    monkeypatch.setattr(design, "design_turnaround", design_that_kills_its_worker)
    out = tmp_path / "design"
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        code = cli.main(["design", "--workers", "2", "--quiet", "--out", str(out)])
    captured = capfd.readouterr()
    assert code == 3, captured.err
    assert captured.err.splitlines() == [
        "coilpath: error: 1 of 1 tasks were lost: their Dask workers died while computing them (out of memory?); "
        "no design was written"
    ]
    assert not out.exists()


def test_design_without_dask_evaluates_in_this_process(monkeypatch, capfd, tmp_path):
    from coilpath import cli, design

    seen = []

    def fake_design(formation, *, map_fn=None, **kwargs):
        seen.append(map_fn)
        raise CoilpathError("stop here")

    monkeypatch.setitem(sys.modules, "dask", None)
    monkeypatch.setitem(sys.modules, "distributed", None)
    monkeypatch.setattr(design, "design_turnaround", fake_design)
    out = str(tmp_path / "design")
    assert cli.main(["design", "--quiet", "--out", out]) == 2  # default --workers: Dask if installed, else this process
    assert seen == [None]
    assert capfd.readouterr().err == "coilpath: error: stop here\n"
    assert cli.main(["design", "--quiet", "--out", out, "--scheduler", "tcp://127.0.0.1:1"]) == 2  # Dask needed
    assert capfd.readouterr().err == f"coilpath: error: {DASK_HINT}\n"
