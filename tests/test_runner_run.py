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
