"""Tests for coilpath.figures and the result data its figures and videos draw: the paper's point sets at first
contact, the approach's clearance, the minimum-pitch search's steps, each against an independent computation."""

import numpy as np
import pytest
import shapely

from coilpath import plot
from coilpath.budget import machine_cores
from coilpath.collision import clearance_all_pairs, pointset_grid
from coilpath.errors import InputError
from coilpath.formation import Formation
from coilpath.studies import first_contact, min_pitch
from coilpath.studies.approach import approach, approach_cost
from conftest import output_of_self_killed, process_ended, wait_until

# The front of the paper's echelon: its first contact (412.473838 s, the lead against body 8) and its minimum pitch
# (0.450337 m, the lead against body 19) are the full echelon's (docs/validation.md).
FRONT = Formation.from_runs([(1, 3.41, 0.30, 0.275), (40, 2.20, 0.30, 0.275)])


@pytest.fixture(scope="module")
def contact():
    return first_contact(FRONT)


def test_the_point_sets_at_first_contact_are_the_papers_grids_on_the_two_rectangles(contact):
    fc = contact
    assert fc.found and fc.bodies == (0, 8) and round(fc.time_s, 6) == 412.473838
    corners, points, inside = fc.contact_corners, fc.contact_points, fc.contact_points_inside
    counts = pointset_grid(FRONT, fc.pointset_density).counts[list(fc.bodies)]
    assert points.shape == (2, counts.max(), 2) and inside.shape == points.shape[:2]
    rects = [shapely.Polygon(c) for c in corners]
    np.testing.assert_allclose(corners, plot.body_polygons(fc.state.xy[0], FRONT)[list(fc.bodies)])
    for k in range(2):
        pts = shapely.points(points[k, : counts[k]])
        # Every point on its own body, none on its edge (cell centres: half a cell inside), the grid's spacing.
        assert np.all(shapely.contains(rects[k], pts))
        assert np.min(shapely.distance(rects[k].exterior, pts)) == pytest.approx(0.5 / fc.pointset_density, rel=0.2)
        # "Inside the other" is shapely's covers, point by point.
        np.testing.assert_array_equal(inside[k, : counts[k]], shapely.covers(rects[1 - k], pts))
    # At the contact instant the rectangles touch (distance 0 to the root's 1e-10 s) but the point sets, half a
    # cell inside each edge, do not reach each other: the paper's model sees no contact yet.
    assert rects[0].distance(rects[1]) < 1e-9 and not inside.any()


def test_the_pointset_figure_draws_the_results_arrays(contact):
    fc = contact
    fig = plot.pointset_contact_figure(
        fc.contact_corners, fc.contact_points, fc.contact_points_inside, ("body 0", "body 8"), fc.time_s, 20.0
    )
    ax = fig.axes[0]
    drawn = np.concatenate([ln.get_xydata() for ln in ax.lines if ln.get_marker() == "."])
    np.testing.assert_array_equal(np.unique(drawn, axis=0), np.unique(fc.contact_points.reshape(-1, 2), axis=0))
    np.testing.assert_allclose(ax.patches[0].get_xy()[:4], fc.contact_corners[0])
    assert "0 points inside the other" in ax.get_title()


def test_the_approach_is_the_exact_clearance_of_the_last_stretch(contact):
    fc = contact
    a = approach(FRONT, t_end=fc.time_s, window=30.0, samples=16)
    assert a.t.size == 16 and a.t[-1] == pytest.approx(fc.time_s, abs=1e-9) and a.t[0] == pytest.approx(fc.time_s - 30)
    brute = clearance_all_pairs(a.state, FRONT)  # every pair, no broad phase
    np.testing.assert_allclose(a.clearance_m, np.minimum(brute.value, a.horizon_m), rtol=0, atol=1e-12)
    assert abs(a.clearance_m[-1]) < 1e-9 and tuple(a.pair[-1]) == fc.bodies  # it ends touching, the same pair
    assert np.all(a.clearance_m[:-1] > 0)  # clear before it
    cost = approach_cost(FRONT, t_end=fc.time_s, window=30.0, samples=16)
    assert cost.field == "samples" and 0 < cost.seconds < 1.0
    with pytest.raises(InputError, match="samples"):
        approach_cost(FRONT, t_end=fc.time_s, samples=1)


def test_the_min_pitch_search_records_its_steps_and_horizons():
    mp = min_pitch(FRONT, pitch_lo=0.44, pitch_hi=0.46, n_scan=3, tol=1e-3)
    n = mp.scan_pitch_m.size
    np.testing.assert_array_equal(mp.probe_pitch_m[:n], mp.scan_pitch_m)  # the grid first, then the search
    np.testing.assert_array_equal(mp.probe_margin_m[:n], mp.scan_margin_m)
    assert mp.probe_pitch_m.size > n and np.all((mp.probe_pitch_m >= 0.44) & (mp.probe_pitch_m <= 0.46))
    assert mp.scan_horizon_m.shape == (n,) and np.all(mp.scan_margin_m <= mp.scan_horizon_m)
    # The last feasible step is the answer's bracket end: within tol of the minimum pitch.
    assert np.min(np.abs(mp.probe_pitch_m - mp.pitch_m)) <= 1e-3


def test_a_run_with_videos_states_their_cost_first_and_refuses_what_will_not_fit():
    from coilpath import figures
    from coilpath.budget import BudgetError, limit
    from coilpath.runner import preflight
    from coilpath.scenario import Scenario

    sc = Scenario()
    formation = sc.build_formation()
    plan = dict(preflight(sc, formation, animate=True))
    drawing = figures.video_cost(formation)
    # Drawing the five videos is most of it; their motions (turn, approach, coil-in at pitch_hi) are placed on top.
    assert drawing.seconds < plan["animation"].seconds < drawing.seconds + 1.0
    assert "animation" not in dict(preflight(sc, formation, animate=False))
    with limit(max_seconds=10.0), pytest.raises(BudgetError) as err:
        preflight(sc, formation, animate=True)
    assert err.value.field == "formation.bodies" and "5 videos of 150 frames × 223 bodies" in str(err.value)


# draw_figures: a run's figures shared among this process and forked copies of it.


def _tiny(label):
    from coilpath.plot.base import new_figure

    def make():
        fig = new_figure((2.0, 1.5))
        fig.add_subplot().plot([0, 1], [0, 1], label=label)
        return fig

    return make


@pytest.mark.fresh_process
def test_forked_figures_are_the_same_files_as_drawn_here(tmp_path):
    from coilpath import figures

    jobs = [(f"f{k}", _tiny(str(k))) for k in range(5)]
    figures.draw_figures(tmp_path / "one", jobs, ("png", "svg"), workers=1)
    figures.draw_figures(tmp_path / "three", jobs, ("png", "svg"), workers=3)
    names = sorted(p.name for p in (tmp_path / "one").iterdir())
    assert names == sorted(f"f{k}.{x}" for k in range(5) for x in ("png", "svg"))
    for n in names:
        assert (tmp_path / "three" / n).read_bytes() == (tmp_path / "one" / n).read_bytes()


@pytest.mark.fresh_process
def test_an_error_in_a_forked_figure_is_raised_here_once(tmp_path):
    import os

    from coilpath import figures

    def bad():
        raise InputError("speed", "finite values", "nan")

    log = tmp_path / "exits.txt"

    class Cleanup:  # a caller's context manager: a child must not run it (it leaves by os._exit)
        def __enter__(self):
            return self

        def __exit__(self, *exc):
            with open(log, "a") as fh:
                fh.write(f"{os.getpid()}\n")

    jobs = [("ok0", _tiny("a")), ("bad", bad), ("ok1", _tiny("b")), ("ok2", _tiny("c"))]
    with pytest.raises(InputError, match="speed") as err, Cleanup():
        figures.draw_figures(tmp_path / "figs", jobs, ("png",), workers=2)
    assert err.value.field == "speed"
    assert log.read_text().split() == [str(os.getpid())]  # the caller's clean-up ran once, here


def test_figures_are_drawn_here_while_other_threads_run(tmp_path, monkeypatch):
    import os
    import threading

    from coilpath import figures

    def no_fork():
        raise AssertionError("forked with another thread running")

    monkeypatch.setattr(os, "fork", no_fork)
    stop = threading.Event()
    t = threading.Thread(target=stop.wait)
    t.start()
    try:
        figures.draw_figures(tmp_path, [("a", _tiny("a")), ("b", _tiny("b"))], ("png",), workers=2)
    finally:
        stop.set()
        t.join()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png", "b.png"]


def test_the_formation_views_are_handed_out_first(tmp_path, monkeypatch):
    from functools import partial

    from coilpath import figures

    seen = []
    monkeypatch.setattr(figures, "_draw_forked", lambda draw, order, n: seen.append(order))
    monkeypatch.setattr(figures, "may_fork", lambda: True)
    jobs = [
        ("a", _tiny("a")),
        ("f", partial(plot.formation_figure)),
        ("b", _tiny("b")),
        ("g", partial(plot.formation_figure)),
    ]
    figures.draw_figures(tmp_path, jobs, ("png",), workers=2)
    assert seen == [[1, 3, 0, 2]]  # the two formation figures, then the rest in their order


# FigureDrawer: a run's figures drawn in a forked process while its studies go on.


def _heatmap(k):
    from functools import partial

    return partial(plot.speed_heatmap, np.arange(4.0), np.arange(12.0).reshape(4, 3) + k)  # k: the colour bar's ticks


def _fails():  # picklable (by name): the figure process loads this module as the forked copy of this one
    raise InputError("speed", "finite values", "nan")


def _sleeps():
    import time

    time.sleep(30.0)


def _children(pid: int) -> list[int]:
    """The processes ``pid`` has forked (Linux's /proc), [] once it has ended."""
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as fh:
            return [int(p) for p in fh.read().split()]
    except FileNotFoundError:
        return []


def _drawer_leftovers():
    import multiprocessing

    return multiprocessing.active_children()


@pytest.mark.fresh_process
def test_the_drawer_writes_what_draw_figures_writes_whenever_jobs_come(tmp_path):
    from coilpath import figures

    jobs = [(f"f{k}", _heatmap(k)) for k in range(5)]
    figures.draw_figures(tmp_path / "all", jobs, ("png",), workers=1)
    with figures.FigureDrawer(tmp_path / "drawn", ("png",)) as drawer:
        assert drawer.pid is not None  # this test forks: no other thread runs here
        drawer.submit(jobs[:2])
        drawer.submit(jobs[:4])  # f0 and f1 again: drawn once
        drawer.submit([("f4", _heatmap(99)), jobs[4]])  # the first job of a name is the one drawn ...
        drawer.finish()
    names = sorted(p.name for p in (tmp_path / "all").iterdir())
    assert sorted(p.name for p in (tmp_path / "drawn").iterdir()) == names
    for n in names:
        same = (tmp_path / "drawn" / n).read_bytes() == (tmp_path / "all" / n).read_bytes()
        assert same == (not n.startswith("f4")), n  # ... so f4 is job 99's picture
    assert _drawer_leftovers() == [] and drawer.pid is None


# In a fresh interpreter without matplotlib (so the run's process never draws beside them): which process drew
# each job, the figure process's children, and whether the second drawer is gone at the end.
_TWO_DRAWERS = """
import json, os, sys, time
from functools import partial
from coilpath import figures

def records(path, delay):  # a figure job that notes which process drew it
    time.sleep(delay)
    with open(path, "a") as fh:
        fh.write(f"{os.getpid()}\\n")
    from coilpath.plot.base import single_axes
    return single_axes(None, (2.0, 1.5))[0]

def children(pid):
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as fh:
            return [int(p) for p in fh.read().split()]
    except FileNotFoundError:
        return []

out, pids = sys.argv[1], sys.argv[1] + ".pids"
with figures.FigureDrawer(out, ("png",)) as drawer:
    primary = drawer.pid
    for _ in range(400):  # forked once matplotlib is loaded there
        if standby := children(primary):
            break
        time.sleep(0.025)
    drawer.submit([("slow", partial(records, pids, 1.0)), ("quick", partial(records, pids, 0.0))])
    drawer.finish()  # the figure process sleeps in "slow": the woken drawer takes "quick"
drew = [int(p) for p in open(pids).read().split()]
print(json.dumps({"drew": drew, "primary": primary, "standby": standby, "files": sorted(os.listdir(out)),
                  "matplotlib": "matplotlib" in sys.modules}))
"""


@pytest.mark.skipif(machine_cores() < 2, reason="the second drawer is made on more than one core")
def test_finish_wakes_a_second_drawer_that_takes_jobs_beside_the_figure_process(tmp_path):
    import json
    import subprocess
    import sys

    done = subprocess.run(
        [sys.executable, "-c", _TWO_DRAWERS, str(tmp_path / "drawn")],
        capture_output=True, text=True, timeout=120, check=True,
    )  # fmt: skip
    got = json.loads(done.stdout.splitlines()[-1])
    assert not got["matplotlib"] and len(got["standby"]) == 1  # the run's process never loaded it
    assert sorted(got["drew"]) == sorted([got["primary"], got["standby"][0]])  # one job each
    assert got["files"] == ["quick.png", "slow.png"] and all(process_ended(p) for p in got["standby"])


@pytest.mark.fresh_process
def test_on_one_core_the_figure_process_draws_alone(tmp_path, monkeypatch):
    import time

    from coilpath import figures

    monkeypatch.setattr(figures, "machine_cores", lambda: 1)  # the figure process (a fork) sees one core too
    with figures.FigureDrawer(tmp_path, ("png",)) as drawer:
        drawer.submit([(f"f{k}", _heatmap(k)) for k in range(2)])
        for _ in range(400):  # both taken: matplotlib is loaded there (where a second drawer would be forked)
            if drawer.waiting == 0:
                break
            time.sleep(0.025)
        standby = _children(drawer.pid)
        drawer.finish()  # nobody to wake: no error
    assert standby == [] and sorted(p.name for p in tmp_path.iterdir()) == ["f0.png", "f1.png"]


def test_without_a_figure_process_the_drawer_draws_everything_at_the_end(tmp_path, monkeypatch):
    import os

    from coilpath import figures

    monkeypatch.setattr(os, "fork", lambda: pytest.fail("forked"))
    jobs = [(f"f{k}", _heatmap(k)) for k in range(3)]
    with figures.FigureDrawer(tmp_path, ("png",), fork=False) as drawer:
        drawer.submit(jobs)
        assert list(tmp_path.iterdir()) == []  # nothing yet: drawn by finish, here
        monkeypatch.setattr(figures, "may_fork", lambda: False)  # draw_figures: one after another, here
        drawer.finish()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f0.png", "f1.png", "f2.png"]


@pytest.mark.fresh_process
def test_a_figure_that_fails_in_the_figure_process_is_raised_here_with_its_field(tmp_path):
    import time

    from coilpath import figures

    waited = []
    with pytest.raises(InputError, match="speed") as err, figures.FigureDrawer(tmp_path, ("png",)) as drawer:
        drawer.submit([("bad", _fails)])
        for _ in range(400):  # the figure process takes it and ends with its error: seen by the next submit
            time.sleep(0.025)
            drawer.submit([])
        waited.append(True)
        drawer.finish()
    assert err.value.field == "speed" and waited == []  # raised by a submit: the figure process's error
    assert _drawer_leftovers() == []


@pytest.mark.fresh_process
def test_a_figure_process_that_dies_fails_the_run_and_one_that_hangs_is_ended(tmp_path):
    import os
    import signal
    import time

    from coilpath import figures
    from coilpath.errors import CoilpathError

    with pytest.raises(CoilpathError, match="ended with status -9"), figures.FigureDrawer(tmp_path, ("png",)) as d:
        os.kill(d.pid, signal.SIGKILL)
        time.sleep(0.5)
        d.submit([("late", _heatmap(0))])  # the death is seen here (or, at the latest, by finish)
        d.finish()
    assert _drawer_leftovers() == []
    t0 = time.monotonic()
    with pytest.raises(CoilpathError, match=r"sent nothing for 0\.5 s"):
        with figures.FigureDrawer(tmp_path, ("png",), stall_s=0.5) as d:
            d.submit([("slow", _sleeps)])
            for _ in range(400):  # taken by the figure process (not left for finish to draw here)
                if d.waiting == 0:
                    break
                time.sleep(0.025)
            d.finish()
    assert time.monotonic() - t0 < 10.0 and _drawer_leftovers() == []


@pytest.mark.fresh_process
def test_leaving_the_drawer_on_an_error_ends_its_process_and_draws_nothing_more(tmp_path):
    import time

    from coilpath import figures

    with pytest.raises(KeyboardInterrupt), figures.FigureDrawer(tmp_path / "figs", ("png",)) as drawer:
        folder = drawer._dir
        drawer.submit([("slow", _sleeps), ("never", _heatmap(0))])
        for _ in range(400):  # its second drawer (on more than one core), forked once matplotlib is loaded
            if (standby := _children(drawer.pid)) or machine_cores() < 2:
                break
            time.sleep(0.025)
        assert standby or machine_cores() < 2
        raise KeyboardInterrupt  # a study failed (or ^C) while the figure process draws
    assert _drawer_leftovers() == [] and not folder.exists()
    assert all(process_ended(p) for p in standby)  # the second drawer ended with it, before the folder was removed
    time.sleep(0.3)
    assert not (tmp_path / "figs").exists()  # nothing written into a staging folder about to be removed


def test_a_run_killed_outright_leaves_no_figure_jobs_behind(tmp_path):
    # A run's process killed by SIGKILL removes nothing itself: its figure process, seeing the jobs'
    # pipe closed by a parent that is gone, removes the jobs' private folder before it ends.
    from pathlib import Path

    script = (
        "import os, signal, sys, time\n"
        "from functools import partial\n"
        "import numpy as np\n"
        "from coilpath import figures\n"
        "from coilpath.plot.studies import speed_heatmap\n"
        f"d = figures.FigureDrawer({str(tmp_path / 'figs')!r}, ('png',))\n"
        "d.submit([('a', partial(speed_heatmap, np.arange(3.0), np.ones((3, 2))))])\n"
        "print(d._dir, flush=True)\n"
        "os.kill(os.getpid(), signal.SIGKILL)\n"
    )
    jobs = Path(output_of_self_killed(script, 120))
    assert jobs.name.startswith("coilpath-figures-")
    assert wait_until(lambda: not jobs.exists(), 60.0, every_s=0.1)
