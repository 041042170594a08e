"""Tests for coilpath.forked: one call computed in a forked copy, its errors and its end."""

import multiprocessing
import os
import signal
import time

import numpy as np
import pytest

from coilpath import forked
from coilpath.errors import CoilpathError, InputError
from conftest import output_of_self_killed, process_ended, wait_until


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


# Standby: a forked copy asleep until told, which never outlives the process that made it.


def _standby_writing(out_w):
    return lambda: os.write(out_w, b"worked")


def test_a_standby_sleeps_until_told_then_works_and_its_error_is_raised_here():
    (go_r, go_w), (out_r, out_w) = os.pipe(), os.pipe()
    try:
        standby = forked.Standby(_standby_writing(out_w), go_r, (go_w,))
        time.sleep(0.2)
        os.set_blocking(out_r, False)
        with pytest.raises(BlockingIOError):  # asleep: nothing done yet
            os.read(out_r, 16)
        os.write(go_w, b".")
        standby.wait(30.0)
        assert os.read(out_r, 16) == b"worked" and standby.pid is None
        failing = forked.Standby(_fails, go_r, (go_w,))
        os.write(go_w, b".")
        with pytest.raises(InputError, match="pitch_lo") as err:
            failing.wait(30.0)
        assert err.value.field == "studies.min_pitch.pitch_lo"
        # Its pipe closed with no byte: it ends without working.
        idle = forked.Standby(_standby_writing(out_w), go_r, (go_w,))
        os.close(go_w)
        go_w = None
        idle.wait(30.0)
        with pytest.raises(BlockingIOError):
            os.read(out_r, 16)
    finally:
        for fd in (go_r, go_w, out_r, out_w):
            if fd is not None:
                os.close(fd)


def test_end_kills_a_standby_and_a_standby_dies_with_the_process_that_made_it(tmp_path):
    go_r, go_w = os.pipe()
    standby = forked.Standby(lambda: None, go_r, (go_w,))
    pid = standby.pid
    standby.end()
    assert standby.pid is None
    with pytest.raises(ChildProcessError):  # killed and waited for: no such child any more
        os.waitpid(pid, os.WNOHANG)
    os.close(go_r)
    os.close(go_w)
    # A process that makes a standby and is then killed outright: the standby goes too (parent-death signal).
    code = (
        "import os, signal\nfrom coilpath import forked\n"
        "go_r, go_w = os.pipe()\ns = forked.Standby(lambda: None, go_r)\n"
        "print(s.pid, flush=True)\nos.kill(os.getpid(), signal.SIGKILL)\n"
    )
    orphan = int(output_of_self_killed(code, 60))
    assert wait_until(lambda: process_ended(orphan), 10.0)
