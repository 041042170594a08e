"""coilpath.runner.writes: a run's files written in threads, waited for before a fork and before publishing."""

import json
import subprocess
import sys
import threading

import pytest

from coilpath import io
from coilpath.runner import run_scenario
from coilpath.runner.writes import Writes
from coilpath.scenario import parse_scenario
from test_runner_run import MIN_PITCH_RUN


def _writer_threads() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name == "coilpath-write"]


def test_two_writes_run_at_once_and_a_third_waits_for_a_slot():
    w, lock = Writes(threads=2), threading.Lock()
    both, gate = threading.Barrier(2, timeout=10), threading.Event()
    now, most = [0], [0]

    def write(first_two: bool):
        with lock:
            now[0] += 1
            most[0] = max(most[0], now[0])
        if first_two:
            both.wait()  # a BrokenBarrierError (then raised by wait()) if the two did not run at the same time
            gate.wait(10)
        with lock:
            now[0] -= 1

    w.submit(write, True)
    w.submit(write, True)
    threading.Timer(0.2, gate.set).start()  # the third submit blocks until then: two slots, both taken
    w.submit(write, False)
    assert gate.is_set()
    w.wait()
    assert most[0] == 2 and w.pending == 0 and not _writer_threads()


def test_wait_raises_the_first_failed_write_in_submission_order_and_close_drops_it():
    w, failed = Writes(), []
    second_failed = threading.Event()

    def first():
        second_failed.wait(10)  # fails after the second one
        failed.append("first")
        raise OSError("first")

    def second():
        failed.append("second")
        second_failed.set()
        raise ValueError("second")

    w.submit(first)
    w.submit(second)
    with pytest.raises(OSError, match="first"):
        w.wait()
    assert failed == ["second", "first"] and w.pending == 0 and not _writer_threads()
    w.submit(second)
    w.close()  # waited for, its error dropped
    assert failed[-1] == "second" and w.pending == 0 and not _writer_threads()


def test_a_write_that_fails_fails_the_run_and_publishes_nothing(tmp_path, monkeypatch):
    def full(path, *args):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(io, "write_state_csv", full)
    sc = parse_scenario("[outputs]\nfigures = false\nworkbooks = 'never'\n").with_switches_off(
        [f"studies.{s}.enabled" for s in ("first_contact", "min_pitch", "turnaround", "max_speed")]
    )
    with pytest.raises(OSError, match="No space left"):
        run_scenario(sc, tmp_path / "out")
    assert list(tmp_path.iterdir()) == []  # no folder published, no staging folder left
    assert not _writer_threads()


# In a fresh interpreter (nothing started yet, so the run may fork): the trajectory's writes are slowed so that
# they are still going when the minimum pitch's copy is forked after first contact. The run waits for them
# first: no writer thread alive at the fork, and the copy forked all the same.
_FORK = """
import json, sys, threading, time
from coilpath import io
from coilpath.forked import ForkedCall
from coilpath.runner import run_scenario, stages
from coilpath.scenario import parse_scenario

real_csv = io.write_state_csv
def slow(*args):
    time.sleep(0.5)
    real_csv(*args)
io.write_state_csv = slow
alive, forked, real_init = [], [], ForkedCall.__init__
def init(self, *a, **k):
    alive.append(sorted(t.name for t in threading.enumerate() if t.name == "coilpath-write"))
    real_init(self, *a, **k)
ForkedCall.__init__ = init
real_fork = stages.Run.fork
stages.Run.fork = lambda self, name, cost: forked.append(real_fork(self, name, cost)) or forked[-1]
sc = parse_scenario(sys.argv[1])
report = run_scenario(sc, sys.argv[2])
print(json.dumps({"alive": alive, "forked": forked, "files": report.files}))
"""

# The forked-min-pitch run of tests/test_runner_run.py, with its CSVs written.
_SCENARIO = MIN_PITCH_RUN.replace("csv = false\n", "")
assert _SCENARIO != MIN_PITCH_RUN


def test_the_run_waits_for_its_writes_before_it_forks(tmp_path):
    done = subprocess.run(
        [sys.executable, "-c", _FORK, _SCENARIO, str(tmp_path / "out")],
        capture_output=True, text=True, timeout=300, check=True,
    )  # fmt: skip
    got = json.loads(done.stdout.splitlines()[-1])
    assert got["forked"] == [True] and got["alive"] == [[]]
    assert "trajectory.csv" in got["files"]
    assert (tmp_path / "out" / "trajectory.csv").read_text(encoding="utf-8").startswith("t_s,handle,label")
