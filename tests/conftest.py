"""Shared test helpers."""

import math
import os
import subprocess
import sys

import numpy as np
import openpyxl
import pytest

from coilpath import forked
from coilpath.formation import Body, Formation

#: Set in the fresh interpreter that runs a ``fresh_process`` test (so it runs there, once).
_FRESH = "COILPATH_TEST_FRESH_PROCESS"


def pytest_configure(config):
    config.addinivalue_line(
        "markers",
        "fresh_process: the test forks, so it needs a process with no other thread and numba's threads not "
        "started; where earlier tests left one (Dask's offload thread, numba's OpenMP pool) it runs in a fresh "
        "interpreter instead, and its result there is the test's",
    )


@pytest.hookimpl(tryfirst=True)
def pytest_pyfunc_call(pyfuncitem):
    """Run a ``fresh_process`` test in a fresh ``python -m pytest`` of its own where this process may not fork.

    A test that forks (the figure process, the forked minimum pitch) cannot run in a process that
    other tests left with a thread: the run would then (rightly) not fork, and the test would test
    the fallback instead. It runs in a new interpreter, whose failure is this test's failure.
    """
    if pyfuncitem.get_closest_marker("fresh_process") is None or os.environ.get(_FRESH):
        return None
    if forked.may_fork_compiled():
        return None  # this process is as good as a fresh one
    env = {**os.environ, _FRESH: "1"}
    cmd = [sys.executable, "-m", "pytest", pyfuncitem.nodeid, "-q", "-p", "no:cacheprovider", "--no-header"]
    done = subprocess.run(
        cmd, cwd=pyfuncitem.config.rootpath, env=env, capture_output=True, text=True, timeout=600, check=False
    )
    if done.returncode != 0 or " passed" not in done.stdout:
        pytest.fail(f"{pyfuncitem.nodeid} failed in a fresh process:\n{done.stdout[-4000:]}{done.stderr[-2000:]}")
    return True


def process_ended(pid: int) -> bool:
    """Whether process ``pid`` has ended: gone, or a zombie not yet reaped by whoever adopted it (Linux's /proc)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] == "Z"
    except FileNotFoundError:
        return True


def wait_until(condition, timeout_s: float, every_s: float = 0.05) -> bool:
    """Poll ``condition()`` every ``every_s`` until it holds or ``timeout_s`` has passed; its last value."""
    import time

    deadline = time.monotonic() + timeout_s
    while not condition() and time.monotonic() < deadline:
        time.sleep(every_s)
    return bool(condition())


def output_of_self_killed(code: str, timeout_s: float) -> str:
    """The stdout of ``python -c code``, a script that ends by SIGKILL-ing itself (asserted)."""
    import signal

    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout_s, check=False)
    assert done.returncode == -signal.SIGKILL, done.stderr
    return done.stdout.strip()


def read_sheets(path):
    """All sheets of a workbook as ``{name: [row tuples]}``, closing the file."""
    wb = openpyxl.load_workbook(path, read_only=True)
    try:
        return {ws.title: list(ws.iter_rows(values_only=True)) for ws in wb.worksheets}
    finally:
        wb.close()


def u_turn(gap_y, width=0.3, length=2.2, hole=0.275, shift=0.0):
    """Three bodies: 0 and 2 parallel face to face (centres ``gap_y`` apart, m), 1 joins them.

    Returns the formation and its handle positions, shape (1, 4, 2); ``shift`` moves body
    2's rear handle along x (m). The collision tests' standard near-contact geometry.
    """
    f = Formation([Body(length, width, hole), Body(length, width, hole), Body(length, width, hole)])
    L = length - 2 * hole
    h1 = np.array([0.0, 0.0])
    h2 = np.array([-math.sqrt(L * L - gap_y * gap_y), gap_y])  # body 1 has chord L
    return f, np.array([[h1 + np.array([L, 0.0]), h1, h2, h2 + np.array([L + shift, 0.0])]])
