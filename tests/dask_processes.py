"""A real ``dask scheduler`` and ``dask worker`` processes on this machine, for the tests (and benchmarks/large.py).

Every port is chosen by the OS (8787 may be taken); the processes import coilpath from this
checkout's ``src`` and are ended, group-wide, on exit.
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

SRC = Path(__file__).resolve().parents[1] / "src"


@contextlib.contextmanager
def dask_process(args: list[str], log: Path, **env: str):
    """A ``python -m dask ...`` subprocess in its own process group (output to ``log``), ended on exit."""
    path = os.pathsep.join(filter(None, [str(SRC), os.environ.get("PYTHONPATH")]))
    with log.open("wb") as fh:
        proc = subprocess.Popen(
            [sys.executable, "-m", "dask", *args],
            stdout=fh,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            env={**os.environ, "PYTHONPATH": path, **env},
        )
    try:
        yield proc
    finally:
        end_process(proc)


def end_process(proc: subprocess.Popen, signals=((signal.SIGTERM, 10), (signal.SIGKILL, 5))) -> None:
    """End ``proc``'s process group: each signal in turn until it has exited."""
    for sig, wait in signals:
        if proc.poll() is not None:
            return
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, sig)
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.wait(wait)


@contextlib.contextmanager
def dask_cluster(folder: Path, *, nanny: bool = True, n_workers: int = 1, worker_args=(), **env: str):
    """A scheduler and ``n_workers`` workers (one thread each) on 127.0.0.1; yields ``(address, scheduler, worker)``.

    The address is read back from the scheduler file; the block starts once the workers have
    registered. With ``nanny=False`` the worker process is the one that computes (no nanny
    restarts it when it is killed). ``worker_args`` and ``env`` go to the worker command.
    """
    sched_file = folder / "scheduler.json"
    sched_log, worker_log = folder / "scheduler.log", folder / "worker.log"
    sched_args = ["scheduler", "--host", "127.0.0.1", "--port", "0", "--dashboard-address", "127.0.0.1:0"]
    with dask_process([*sched_args, "--scheduler-file", str(sched_file)], sched_log) as sched:
        deadline, address = time.monotonic() + 60.0, None
        while address is None:
            if sched.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"dask scheduler did not start:\n{sched_log.read_text(errors='replace')}")
            with contextlib.suppress(OSError, ValueError, KeyError):
                address = json.loads(sched_file.read_text())["address"]
            time.sleep(0.1)
        worker = ["worker", address, "--host", "127.0.0.1", "--nthreads", "1", "--no-dashboard"]
        worker += ["--local-directory", str(folder / "worker-space"), *worker_args]
        worker += ["--nworkers", str(n_workers)] if nanny else ["--no-nanny"]
        with dask_process(worker, worker_log, **env) as w:
            from distributed import Client

            try:
                with Client(address, set_as_default=False) as c:
                    c.wait_for_workers(n_workers if nanny else 1, timeout=60)
                yield address, sched, w
            except BaseException:
                print(sched_log.read_text(errors="replace"), worker_log.read_text(errors="replace"))
                raise
