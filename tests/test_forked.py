"""Tests for coilpath.forked: one call computed in a forked copy, its errors and its end."""

import multiprocessing
import os
import signal
import time

import numpy as np
import pytest

from coilpath import forked
from coilpath.errors import CoilpathError, InputError


def _fails():
    raise InputError("studies.min_pitch.pitch_lo", "> 0.4 m", 0.44)


def test_a_forked_call_returns_what_this_process_computes():
    data = np.random.default_rng(7).normal(size=(200, 3))  # the child's copy of this process's data: not pickled
    call = forked.ForkedCall(lambda: (data @ data.T).sum(axis=0))
    np.testing.assert_array_equal(call.result(30.0), (data @ data.T).sum(axis=0))
    assert multiprocessing.active_children() == []
    big = forked.ForkedCall(lambda: np.arange(1_000_000.0))  # 8 MB: more than a pipe holds, read as it comes
    assert big.result(30.0).sum() == np.arange(1_000_000.0).sum()


def test_its_error_is_raised_here_with_its_field_and_a_dead_or_silent_child_is_a_coilpath_error():
    with pytest.raises(InputError, match="pitch_lo") as err:
        forked.ForkedCall(_fails).result(30.0)
    assert err.value.field == "studies.min_pitch.pitch_lo"
    call = forked.ForkedCall(lambda: time.sleep(30.0), what="the test's process")
    os.kill(call.pid, signal.SIGKILL)
    with pytest.raises(CoilpathError, match="status -9"):
        call.result(30.0)
    t0 = time.monotonic()
    with pytest.raises(CoilpathError, match=r"the test's process sent nothing for 0\.3 s"):
        forked.ForkedCall(lambda: time.sleep(30.0), what="the test's process").result(0.3)
    assert time.monotonic() - t0 < 10.0 and multiprocessing.active_children() == []


@pytest.mark.fresh_process
def test_forking_is_refused_with_another_thread_or_once_numbas_threads_run(monkeypatch):
    import threading

    stop = threading.Event()
    t = threading.Thread(target=stop.wait)
    t.start()
    try:
        assert not forked.may_fork() and not forked.may_fork_compiled()
    finally:
        stop.set()
        t.join()
    import numba

    monkeypatch.setattr(numba, "threading_layer", lambda: "omp")  # started: a child using it would be ended
    assert forked.may_fork() and not forked.may_fork_compiled()
    monkeypatch.setattr(numba, "threading_layer", lambda: (_ for _ in ()).throw(ValueError("not initialized")))
    assert forked.may_fork_compiled()
