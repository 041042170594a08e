"""Tests for coilpath.runner.run: a run's figures drawn while its studies go on, and what a failed figure does."""

import multiprocessing
import pickle
from typing import ClassVar

import pytest

from coilpath import figures
from coilpath.errors import InputError
from coilpath.runner import run_scenario
from coilpath.scenario import parse_scenario

# The front of the paper's echelon, with the studies whose figures come from different stages (trajectory, first
# contact, turnaround, maximum lead speed); the minimum pitch is left out to keep it short.
TINY_RUN = """
name = "tiny-figures"
[formation]
bodies = [
    { count = 1, length = 3.41, width = 0.30, hole = 0.275 },
    { count = 12, length = 2.20, width = 0.30, hole = 0.275 },
]
[studies.trajectory]
t_end = 20.0
[studies.min_pitch]
enabled = false
[outputs]
workbooks = "never"
csv = false
figure_formats = ["png"]
"""


class _Recorder:
    """A FigureDrawer that draws nothing: each submit's jobs, pickled as the figure process gets them."""

    submits: ClassVar[list[dict[str, bytes]]] = []

    def __init__(self, out, formats, **kw):
        _Recorder.submits = []

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return None

    def submit(self, jobs):
        self.submits.append({name: pickle.dumps(make) for name, make in jobs})

    def finish(self):
        pass


def test_each_figure_is_handed_on_as_soon_as_its_stage_has_run_with_its_final_arguments(tmp_path, monkeypatch):
    monkeypatch.setattr(figures, "FigureDrawer", _Recorder)
    steps = []
    run_scenario(parse_scenario(TINY_RUN), tmp_path / "out", step=steps.append)
    subs = _Recorder.submits
    assert len(subs) == len(steps) - 1  # one submit after each study stage ("figures" is the drawing's own step)
    final = subs[-1]
    first = {}
    for k, sub in enumerate(subs):
        for name in sub:
            first.setdefault(name, k)
    # Every figure of the run, each first listed by the stage whose result it draws ...
    assert set(final) == set(first) and len(final) == 10
    by_stage = {steps[k]: sorted(n for n, at in first.items() if at == k) for k in set(first.values())}
    assert by_stage == {
        "trajectory": ["formation", "paper_fig2_velocities", "speed_heatmap"],
        "first contact": ["clearance", "paper_fig4_pointsets", "paper_fig9_first_contact"],
        "turnaround": ["paper_fig7_turn_situations", "turnaround"],
        "maximum lead speed": ["paper_fig5_turning_space", "speed_ratio"],
    }
    # ... with the very arguments (pickled: the figure process's copy) it has once the run is over.
    for name, k in first.items():
        assert subs[k][name] == final[name], name


def _fails():
    raise InputError("speed", "finite values", "nan")


def test_a_figure_that_fails_in_the_figure_process_fails_the_run_and_publishes_nothing(tmp_path, monkeypatch):
    real = figures.figure_jobs
    monkeypatch.setattr(figures, "figure_jobs", lambda *a: [("bad", _fails), *real(*a)[:1]])
    with pytest.raises(InputError, match="speed") as err:
        run_scenario(parse_scenario(TINY_RUN), tmp_path / "out")
    assert err.value.field == "speed"
    assert list(tmp_path.iterdir()) == [] and multiprocessing.active_children() == []


# The minimum pitch computed in a forked copy of the run while the turn studies go on (FORKED_STUDIES).

MIN_PITCH_RUN = """
name = "forked-min-pitch"
[formation]
bodies = [
    { count = 1, length = 3.41, width = 0.30, hole = 0.275 },
    { count = 20, length = 2.20, width = 0.30, hole = 0.275 },
]
[studies.trajectory]
t_end = 20.0
[studies.min_pitch]
pitch_lo = 0.44
pitch_hi = 0.46
[outputs]
workbooks = "never"
csv = false
figures = false
"""

# In a fresh interpreter (numba's threads not started, so the run forks): the run's minimum pitch against the
# study computed here afterwards, the report's order and whether it forked; the figures' jobs are made (not drawn)
# and this process loads no matplotlib for them. As it is (a small formation: the minimum pitch in numpy), or
# with its scans compiled (argv[3]: numba started here before the fork, shared with the copy).
_FORKED = """
import json, sys
import numpy as np
from coilpath import figures
from coilpath.runner import run_scenario, stages
from coilpath.runner.plan import run_study
from coilpath.scenario import parse_scenario

class Jobs:
    names = set()
    def __init__(self, *a, **k): pass
    def __enter__(self): return self
    def __exit__(self, *e): pass
    def submit(self, jobs): Jobs.names |= {n for n, _ in jobs}
    def finish(self): pass

figures.FigureDrawer = Jobs
forked, shared = [], []
real = stages.Run.fork

def fork(self, name, cost):  # whether it forked, with numba started here (shared) and no thread of it started
    import os
    threads = len(os.listdir("/proc/self/task"))
    done = real(self, name, cost)
    new_threads = max(0, len(os.listdir("/proc/self/task")) - threads)  # native ones too (OpenMP's)
    forked.append((name, done, "numba" in sys.modules, at_fork[-1], new_threads))
    if "numba" in sys.modules:
        import numba
        from coilpath.budget import machine_cores
        shared.append((numba.get_num_threads(), max(1, machine_cores() - 1)))  # the cores the forked study leaves
    return done

stages.Run.fork = fork
at_fork, real_share = [], stages.Run._share_cores

def share(self):  # called just after the fork: whether the copy was forked before numba's threads started
    from coilpath.forked import may_fork_compiled
    at_fork.append(may_fork_compiled())
    real_share(self)

stages.Run._share_cores = share
if sys.argv[3] == "compiled":
    import importlib
    importlib.import_module("coilpath.studies.min_pitch").NUMPY_PITCH_HANDLES = 0
sc = parse_scenario(sys.argv[1]).with_overrides({"outputs.figures": True})
got = {}
real_study = stages.Run.study
stages.Run.study = lambda self, name: got.setdefault(name, real_study(self, name))
report = run_scenario(sc, sys.argv[2])
import numba
restored = numba.get_num_threads() == numba.config.NUMBA_NUM_THREADS  # (asking before would start its threads)
mp, here = got["min_pitch"], run_study(sc, sc.build_formation(), "min_pitch", None, None)
same = all(np.array_equal(getattr(mp, k), getattr(here, k)) for k in vars(here))
print(json.dumps({"forked": forked, "same": same, "pitch": mp.pitch_m, "summary": list(report.summary),
                  "headlines": [h[0] for h in report.headlines], "jobs": len(Jobs.names),
                  "matplotlib": "matplotlib" in sys.modules, "shared": shared, "restored": restored,
}))
"""


def _report_order(report) -> tuple[list[str], list[str]]:
    return list(report.summary), [h[0] for h in report.headlines]


@pytest.mark.parametrize("scans", ["numpy", "compiled"])
def test_the_minimum_pitch_of_a_forked_copy_is_the_one_computed_here_and_reported_in_its_place(scans, tmp_path):
    import json
    import subprocess
    import sys

    done = subprocess.run(
        [sys.executable, "-c", _FORKED, MIN_PITCH_RUN, str(tmp_path / "out"), scans],
        capture_output=True, text=True, timeout=300, check=True,
    )  # fmt: skip
    got = json.loads(done.stdout.splitlines()[-1])
    # Forked before numba's threads started here, no thread started by the fork. In numpy numba is never
    # loaded; compiled, it is started here first (the copy inherits it: one start for both), and meanwhile
    # numba's kernels here ran on the cores the copy left (at least one), and as before once it was done.
    compiled = scans == "compiled"
    assert got["forked"] == [["min_pitch", True, compiled, True, 0]] and got["same"]
    assert [a == b for a, b in got["shared"]] == [True] * compiled and got["restored"]
    assert got["jobs"] == 11 and not got["matplotlib"]  # every figure's job made here, matplotlib left to their process
    assert round(got["pitch"], 6) == 0.450337  # the front's minimum pitch is the echelon's (docs/validation.md)
    # The stages' order, not the order they ran in: the minimum pitch's rows between first contact's and the turn's.
    assert got["summary"][:4] == ["trajectory", "first_contact", "min_pitch", "turnaround"]
    assert got["headlines"][3:5] == ["lead (x, y) at first contact", "minimum pitch to reach R = 4.5 m"]


def test_where_forking_is_unsafe_the_deferred_stage_runs_here_with_the_same_report(tmp_path, monkeypatch):
    import json

    from coilpath import forked

    monkeypatch.setattr(forked, "may_fork_compiled", lambda: False)
    steps = []
    report = run_scenario(parse_scenario(MIN_PITCH_RUN), tmp_path / "out", step=steps.append)
    assert steps.index("minimum pitch") > steps.index("maximum lead speed")  # run after the turn studies ...
    summary, headlines = _report_order(report)
    assert summary[:4] == ["trajectory", "first_contact", "min_pitch", "turnaround"]  # ... reported in its place
    assert headlines[3:5] == ["lead (x, y) at first contact", "minimum pitch to reach R = 4.5 m"]
    saved = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert list(saved) == summary and round(saved["min_pitch"]["pitch_m"], 6) == 0.450337


def test_on_plan_gets_each_planned_studys_estimate_before_the_first_stage(tmp_path):
    from coilpath.runner import preflight

    sc = parse_scenario(MIN_PITCH_RUN).with_switches_off(["studies.min_pitch.enabled", "studies.max_speed.enabled"])
    events = []
    run_scenario(sc, tmp_path / "out", step=lambda name: events.append(("step", name)), on_plan=events.append)
    expected = {name: cost.seconds for name, cost in preflight(sc, sc.build_formation())}
    assert events[0] == expected and all(e[0] == "step" for e in events[1:]) and len(events) > 1
