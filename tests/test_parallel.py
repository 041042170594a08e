"""The one Dask layer (coilpath.parallel): clusters, ordered maps, lost tasks, scheduler-address checks.

These tests need the ``dask`` extra (the test extra installs it: they run, they never
skip) and run real clusters on 127.0.0.1 only: a module-wide LocalCluster reached
through its address, LocalClusters started by the pool, and a ``dask scheduler`` +
``dask worker`` started as subprocesses, which are killed to lose tasks. Sweeps and
the designer serve as the work, with a 31-body echelon to stay fast on 2 cores.
"""

from __future__ import annotations

import contextlib
import csv
import functools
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

from coilpath import parallel
from coilpath.errors import CoilpathError, InputError
from coilpath.parallel import (
    CONNECT_TIMEOUT,
    DASK_HINT,
    Failed,
    SchedulerAddressError,
    WorkersLost,
    dask_pool,
    local_cluster_options,
    map_chunks,
)
from coilpath.scenario import load_scenario, parse_scenario
from coilpath.sweep import SweepIncomplete, SweepResult, evaluate_point, run_sweep, sweep_points
from conftest import wait_until
from dask_processes import dask_cluster

STUDIES = ("turnaround", "max_speed")
#: This checkout's source, for the ``dask`` subprocesses.

# Six points, two of which fail (R = 4.0 m: the 2.86 m lead link does not fit the tighter arc).
SMALL_TOML = """
name = "small"
[formation]
bodies = [
    { count = 1, length = 3.41, width = 0.30, hole = 0.275 },
    { count = 30, length = 2.20, width = 0.30, hole = 0.275 },
]
[limits]
speed_limit = 2.0
[sweep]
studies = ["turnaround", "max_speed"]
grid."turn.pitch" = [1.5, 1.9]
grid."turn.radius" = [4.0, 4.5, 5.5]
"""


def _in_process(sc, studies=STUDIES) -> SweepResult:
    """The sweep table computed in this process, one point after another (no Dask)."""
    return SweepResult.from_rows(sc, [evaluate_point(sc, p, studies) for p in sweep_points(sc)])


@pytest.fixture(scope="module")
def small():
    return parse_scenario(SMALL_TOML, "small")


@pytest.fixture(scope="module")
def cluster_address():
    """A LocalCluster (2 worker processes, 1 thread each, no fixed port) for the tests that reuse a running cluster."""
    from distributed import LocalCluster

    cluster = LocalCluster(n_workers=2, **local_cluster_options())
    try:
        yield cluster.scheduler_address
    finally:
        cluster.close()


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# ---------------------------------------------------------------------------
# Without a cluster
# ---------------------------------------------------------------------------


def test_missing_dask_gives_a_one_line_hint(monkeypatch):
    monkeypatch.setitem(sys.modules, "dask", None)
    monkeypatch.setitem(sys.modules, "distributed", None)
    for call in (lambda: map_chunks(abs, [1, -2]), lambda: map_chunks(abs, []), lambda: dask_pool().__enter__()):
        with pytest.raises(CoilpathError) as exc:
            call()
        assert str(exc.value) == DASK_HINT


def test_import_needs_no_dask():
    code = (
        "import sys, importlib.abc\n"
        "class Block(importlib.abc.MetaPathFinder):\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] in ('dask', 'distributed'):\n"
        "            raise ImportError(name)\n"
        "sys.meta_path.insert(0, Block())\n"
        "import coilpath.parallel as p\n"
        "try:\n"
        "    p.map_chunks(abs, [1])\n"
        "except p.CoilpathError as e:\n"
        "    print(e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == DASK_HINT


def test_errors_and_outcomes_read_in_one_line():
    assert parallel.error_line(CoilpathError("a\n  b")) == "a b"
    assert parallel.error_line(KeyError("x")) == "unexpected KeyError: 'x'"
    e = WorkersLost(2, 5, ["their Dask workers died", "the scheduler went away"])
    assert (e.n_lost, e.n_total, e.reasons) == (2, 5, ("their Dask workers died", "the scheduler went away"))
    assert str(e) == "2 of 5 tasks were lost: their Dask workers died; the scheduler went away"
    assert isinstance(e, CoilpathError) and issubclass(SchedulerAddressError, CoilpathError)
    outcomes = [1, parallel.Lost("b"), Failed(ValueError("v")), parallel.Lost("a"), parallel.Lost("b")]
    assert parallel.lost_reasons(outcomes) == ["b", "a"]
    opts = local_cluster_options()
    assert opts["host"] == "127.0.0.1" and opts["scheduler_port"] == 0 and opts["dashboard_address"] is None
    assert opts["scheduler_kwargs"] == {"dashboard_address": "127.0.0.1:0"}  # no fixed HTTP port either


# ---------------------------------------------------------------------------
# Pools and maps
# ---------------------------------------------------------------------------


def test_map_chunks_returns_what_a_plain_loop_returns(cluster_address, small):
    rng = np.random.default_rng(7)
    chunks = [rng.normal(size=(int(n), 10)) for n in rng.integers(1, 40, size=9)]
    norm = functools.partial(np.linalg.norm, axis=1)
    seen = []
    got = map_chunks(norm, chunks, scheduler=cluster_address, progress=lambda d, t: seen.append((d, t)))
    want = [norm(c) for c in chunks]
    assert len(got) == len(want) and all(np.array_equal(a, b) for a, b in zip(got, want, strict=True))
    assert seen[0] == (0, 9) and seen[-1] == (9, 9)

    fn = functools.partial(evaluate_point, small.model_dump_json(), studies=STUDIES)
    points = sweep_points(small)
    rows = map_chunks(fn, points, scheduler=cluster_address)
    assert SweepResult.from_rows(small, rows) == _in_process(small)

    with dask_pool(scheduler=cluster_address) as pool:  # one client for many maps (GA generations)
        assert pool.n_workers == 2 and pool.address == cluster_address
        assert [pool.map(abs, [-1, 2, -3]) for _ in range(3)] == [[1, 2, 3]] * 3
        assert pool(abs, [-4]) == [4]  # a pool is a map_fn(func, chunks)

    assert map_chunks(abs, [], scheduler=cluster_address) == []
    with pytest.raises(ValueError, match="math domain error"):
        map_chunks(math.sqrt, [4.0, -1.0], scheduler=cluster_address)
    with pytest.raises(InputError, match="n_workers"):
        map_chunks(abs, [1], scheduler=cluster_address, n_workers=2)


def test_run_returns_every_outcome_in_order(cluster_address):
    calls = []
    with dask_pool(scheduler=cluster_address) as pool:
        out = pool.run(math.pow, [(2.0, 3.0), (-8.0, 0.5), (3.0, 2.0)], progress=lambda d, t: calls.append((d, t)))
    assert out[0] == 8.0 and out[2] == 9.0
    assert isinstance(out[1], Failed) and isinstance(out[1].error, ValueError)  # raised by the function: not lost
    assert calls[0] == (0, 3) and calls[-1] == (3, 3)


def test_rerun_on_an_existing_cluster_gives_the_same_table(small, cluster_address):
    want = _in_process(small)
    assert run_sweep(small, scheduler=cluster_address) == want
    assert run_sweep(small, scheduler=cluster_address) == want
    assert want.n_points == 6 and want.n_errors == 2


def test_tasks_that_kill_their_worker_are_lost_not_rows_of_errors():
    """A task whose worker dies (KilledWorker once Dask gives up on it) is lost: WorkersLost, never a silent row."""
    import dask
    import distributed  # noqa: F401  (its config defaults first: leaving dask.config.set would drop them otherwise)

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
            http = pool.client.scheduler_info()["services"]
            assert http and all(p != 8787 for p in http.values())
    finally:
        holder.close()


# ---------------------------------------------------------------------------
# Clusters whose workers or scheduler die
# ---------------------------------------------------------------------------


def test_real_dask_scheduler_and_worker(tmp_path):
    sc = parse_scenario(SMALL_TOML, "small")
    want = _in_process(sc)
    with dask_cluster(tmp_path) as (address, _, worker):
        assert address.startswith("tcp://127.0.0.1:")
        res = run_sweep(sc, scheduler=address)  # waits for the worker to register
        assert worker.poll() is None
    assert res == want
    assert res.n_points == 6 and res.n_errors == 2 and res.n_lost == 0


def test_clearance_chunks_on_a_real_scheduler_and_two_workers_are_the_one_process_result(tmp_path):
    from coilpath.collision import clearance_chunked
    from coilpath.formation import Body, Formation
    from coilpath.studies.trajectory import default_spiral_path

    f = Formation([Body(3.41, 0.3, 0.275)] + [Body(2.2, 0.3, 0.275)] * 1499)  # the echelon, 1,500 long
    path = default_spiral_path(f, 0.55)
    t = np.linspace(300.0, 430.0, 48)  # 6 chunks of 8; the lead meets the next turn out at ~412 s
    want = clearance_chunked(path, f, t, chunk=8)
    assert want.contact.any() and not want.contact.all()
    with dask_cluster(tmp_path, n_workers=2) as (address, _, _), dask_pool(scheduler=address) as pool:
        assert wait_until(lambda: pool.n_workers == 2, 60.0, every_s=0.2)  # both workers registered
        from distributed import get_task_stream

        with get_task_stream(client=pool.client) as stream:
            got = clearance_chunked(path, f, t, chunk=8, map_fn=pool)
        ran_on = {task["worker"] for task in stream.data}
    np.testing.assert_array_equal(got.value, want.value)
    np.testing.assert_array_equal(got.pair, want.pair)
    assert len(ran_on) == 2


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
    from coilpath import cli

    sc_path = tmp_path / "slow.toml"
    sc_path.write_text(SLOW_TOML, encoding="utf-8")
    sc = load_scenario(sc_path)
    points = sweep_points(sc)
    assert len(points) == 8
    monkeypatch.setattr(parallel, "WORKER_LOSS_WAIT", 2.0)  # no worker for 2 s: give up (10 s by default)
    seen: list = []
    out = tmp_path / "out"
    with dask_cluster(tmp_path, nanny=False) as (address, sched, worker):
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
    want = _in_process(sc, ["min_pitch"])
    with dask_cluster(tmp_path) as (address, _, _):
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
    sc = parse_scenario(SLOW_TOML, "slow")
    seen = []
    with dask_cluster(tmp_path) as (address, sched, _):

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


# ---------------------------------------------------------------------------
# Scheduler addresses
# ---------------------------------------------------------------------------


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
    # .invalid never resolves (RFC 2606); a machine without a name service may take the whole lookup timeout.
    msg = _one_line_exit_2("tcp://no-such-host.invalid:8786", capfd, tmp_path, within=CONNECT_TIMEOUT + 3.0)
    assert msg.startswith("cannot find the host 'no-such-host.invalid' of the Dask scheduler address")


# ---------------------------------------------------------------------------
# coilpath design on Dask
# ---------------------------------------------------------------------------


def test_design_with_lost_workers_exits_3_with_one_line(monkeypatch, capfd, tmp_path):
    """The designer's population chunks on a real LocalCluster whose worker dies: one line, exit 3, nothing written."""
    import dask
    import distributed  # noqa: F401  (its config defaults first: leaving dask.config.set would drop them otherwise)

    from coilpath import cli
    from coilpath.turn import design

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
    from coilpath import cli
    from coilpath.turn import design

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


def test_a_local_cluster_of_too_many_workers_is_refused_before_it_starts():
    import time

    t0 = time.perf_counter()
    with pytest.raises(InputError) as err:
        map_chunks(abs, [1], n_workers=10**5)
    assert err.value.field == "n_workers" and time.perf_counter() - t0 < 2.0  # nothing was started
