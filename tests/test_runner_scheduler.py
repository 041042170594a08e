"""``coilpath run --scheduler``: the contact scans' time chunks as tasks on a real Dask cluster.

A real ``dask scheduler`` and ``dask worker`` processes (one thread each) on 127.0.0.1 with
OS-chosen ports, as subprocesses of their own process groups (ended by their id after). The
run's summary must be the one-process run's, bit for bit; a worker killed before its tasks
run loses them: one line, exit status 3 and no results folder.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("distributed")

from coilpath import cli, parallel

SRC = Path(__file__).resolve().parents[1] / "src"

# Only the chunked studies (first contact, minimum pitch), on a short echelon: a few seconds.
SMALL_TOML = """
name = "chunked"
[formation]
bodies = [
    { count = 1, length = 3.41, width = 0.30, hole = 0.275 },
    { count = 40, length = 2.20, width = 0.30, hole = 0.275 },
]
[studies.trajectory]
enabled = false
[studies.first_contact]
enabled = true
[studies.min_pitch]
enabled = true
pitch_lo = 0.44
pitch_hi = 0.46
[studies.turnaround]
enabled = false
[studies.max_speed]
enabled = false
[outputs]
csv = false
workbooks = "never"
figures = false
"""


@contextlib.contextmanager
def _process(args: list[str], log: Path):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(SRC), os.environ.get("PYTHONPATH")]))}
    with log.open("wb") as fh:
        proc = subprocess.Popen(
            [sys.executable, "-m", "dask", *args], stdout=fh, stderr=subprocess.STDOUT, start_new_session=True, env=env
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


@contextlib.contextmanager
def _cluster(tmp_path: Path, *, nanny: bool = True, n_workers: int = 2):
    """``(address, worker process)`` of a real scheduler + workers on OS-chosen ports."""
    sched_file = tmp_path / "scheduler.json"
    args = ["scheduler", "--host", "127.0.0.1", "--port", "0", "--dashboard-address", "127.0.0.1:0"]
    with _process([*args, "--scheduler-file", str(sched_file)], tmp_path / "scheduler.log") as sched:
        deadline, address = time.monotonic() + 60.0, None
        while address is None:
            if sched.poll() is not None or time.monotonic() > deadline:
                pytest.fail((tmp_path / "scheduler.log").read_text(errors="replace"))
            with contextlib.suppress(OSError, ValueError, KeyError):
                address = json.loads(sched_file.read_text())["address"]
            time.sleep(0.1)
        worker = ["worker", address, "--host", "127.0.0.1", "--nthreads", "1", "--no-dashboard"]
        worker += ["--local-directory", str(tmp_path / "workers")]
        worker += ["--nworkers", str(n_workers)] if nanny else ["--no-nanny"]
        with _process(worker, tmp_path / "workers.log") as w:
            from distributed import Client

            with Client(address, set_as_default=False) as c:
                c.wait_for_workers(n_workers if nanny else 1, timeout=60)
            yield address, w


def _summary(folder: Path) -> dict:
    return json.loads((folder / "summary.json").read_text(encoding="utf-8"))


def test_run_on_a_real_scheduler_and_two_workers_is_the_one_process_run(tmp_path, monkeypatch):
    sc = tmp_path / "chunked.toml"
    sc.write_text(SMALL_TOML, encoding="utf-8")
    assert cli.main(["run", str(sc), "--out", str(tmp_path / "here"), "--quiet"]) == 0
    seen: list[int] = []
    real = parallel.DaskPool.run

    def counted(self, fn, args, **kw):
        seen.append(len(args))
        return real(self, fn, args, **kw)

    monkeypatch.setattr(parallel.DaskPool, "run", counted)
    with _cluster(tmp_path) as (address, _):
        code = cli.main(["run", str(sc), "--out", str(tmp_path / "there"), "--quiet", "--scheduler", address])
    assert code == 0
    assert seen and sum(seen) >= 3  # the chunks went to the cluster (first contact, the grid, the probes)
    here, there = _summary(tmp_path / "here"), _summary(tmp_path / "there")
    assert here == there  # JSON floats are exact (repr): the same numbers bit for bit
    assert there["min_pitch"]["pitch_m"] == pytest.approx(0.450337, abs=1e-3)


def test_lost_chunks_exit_3_with_one_line_and_publish_nothing(tmp_path, monkeypatch, capfd):
    sc = tmp_path / "chunked.toml"
    sc.write_text(SMALL_TOML, encoding="utf-8")
    monkeypatch.setattr(parallel, "WORKER_LOSS_WAIT", 2.0)  # no worker for 2 s: give up
    out = tmp_path / "out"
    with _cluster(tmp_path, nanny=False) as (address, worker):
        real = parallel.DaskPool.run

        def kill_first(self, fn, args, **kw):  # the only worker dies as the first chunks are sent
            if worker.poll() is None:
                os.killpg(worker.pid, signal.SIGKILL)
                worker.wait(10)
            return real(self, fn, args, **kw)

        monkeypatch.setattr(parallel.DaskPool, "run", kill_first)
        code = cli.main(["run", str(sc), "--out", str(out), "--quiet", "--scheduler", address])
    err = capfd.readouterr().err
    assert code == 3, err
    lines = err.splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("coilpath: error: ") and "were lost" in lines[0] and "nothing was written" in lines[0]
    assert not out.exists()
