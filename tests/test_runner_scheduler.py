"""``coilpath run --scheduler``: the contact scans' time chunks as tasks on a real Dask cluster.

A real ``dask scheduler`` and ``dask worker`` processes (one thread each) on 127.0.0.1 with
OS-chosen ports, as subprocesses of their own process groups (ended by their id after). The
run's summary must be the one-process run's, bit for bit; a worker killed before its tasks
run loses them: one line, exit status 3 and no results folder.
"""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import pytest

pytest.importorskip("distributed")

from coilpath import cli, parallel
from dask_processes import dask_cluster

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
    with dask_cluster(tmp_path, n_workers=2) as (address, _, _):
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
    with dask_cluster(tmp_path, nanny=False) as (address, _, worker):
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
