"""The figures and the animation of a run or a design: which figure is drawn from which result object.

Every function here draws from result objects only (what the study stages of
:mod:`coilpath.runner` put in their ``results`` dict, or a design result): no placement,
no path is built or evaluated here.
"""

from __future__ import annotations

import os
import signal
import sys
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .budget import Cost, machine_cores
from .forked import Standby, child_main, collect, end_process, exit_now, may_fork, sent_error

if TYPE_CHECKING:  # the figures need matplotlib (imported on first drawing), the planner that imports this does not
    from .scenario import Scenario

__all__ = [
    "APPROACH_S",
    "VIDEO_FRAMES",
    "FigureDrawer",
    "design_figures",
    "draw_figures",
    "figure_jobs",
    "run_animation",
    "run_figures",
    "sweep_figures",
    "video_cost",
]

#: Frames of every video of ``--animate`` (at 25 frames per second: 6 s each).
VIDEO_FRAMES = 150
#: The approach video shows the last this many seconds before first contact.
APPROACH_S = 90.0


def design_figures(stage: Path, sc: Scenario, formation, res) -> None:
    """GA history, best curves of several generations (the paper's Fig. 8), the design at its tightest moment.

    Drawn from the design result only (the verified best carries the formation at its tightest moment).
    """
    from . import plot

    fmts = tuple(sc.outputs.figure_formats)
    radius = res.settings["turn_radius_m"]
    ylabel = (
        "fitness: admissible lead speed (m/s)"
        if res.settings.get("objective") == "speed"
        else "fitness: turnaround length (m)"
    )
    plot.save_figure(
        plot.ga_history_figure(res.history_best, res.history_mean, ylabel=ylabel), stage / "ga_history", fmts
    )
    gens = [g for g, _ in res.snapshots]
    curves = [c for _, c in res.snapshots]
    plot.save_figure(plot.ga_curves_figure(curves, gens, radius), stage / "ga_curves", fmts)
    best = res.best
    fig = plot.formation_figure(
        best.tightest_xy,
        best.tightest_speed,
        formation,
        path_xy=best.tightest_path_xy,
        turn_radius=radius,
        title=f"GA design at its tightest moment (clearance {best.min_clearance:.4f} m)",
    )
    plot.save_figure(fig, stage / "design_formation", fmts)


def sweep_figures(stage: Path, sc: Scenario, res) -> None:
    """The heat map of a sweep result, when its ``[sweep]`` table asks for one."""
    from . import plot

    if sc.sweep is not None and sc.sweep.heatmap is not None:
        plot.save_figure(plot.sweep_heatmap_figure(res), stage / "sweep_heatmap", tuple(sc.outputs.figure_formats))


@dataclass(frozen=True)
class _Figure:
    """A figure function of :mod:`coilpath.plot` by name: imported where it is called, not where a job is made."""

    name: str

    @property
    def __name__(self) -> str:  # draw_figures hands the formation's plan views out first, by name
        return self.name

    def __call__(self, *args, **kwargs):
        from . import plot

        return getattr(plot, self.name)(*args, **kwargs)


class _Plot:
    """``plot.some_figure`` as :class:`_Figure`: the jobs of :func:`figure_jobs` name their figure functions."""

    def __getattr__(self, name: str) -> _Figure:
        return _Figure(name)


_PLOT = _Plot()


def run_figures(stage: Path, sc: Scenario, formation, results: dict) -> None:
    """Every figure the results allow (:func:`figure_jobs`), PNG and/or SVG, into ``stage/figures``.

    Drawn in parallel (:func:`draw_figures`) from what the study stages put in ``results`` only.
    A run draws them while its studies go on instead (:class:`FigureDrawer`), with the same files.
    """
    draw_figures(stage / "figures", figure_jobs(sc, formation, results), tuple(sc.outputs.figure_formats))


def figure_jobs(sc: Scenario, formation, results: dict) -> list[tuple[str, Callable]]:
    """The figures the results allow: ``(name, make)``, ``make()`` a Figure drawn from the results alone.

    Each ``make`` is a :func:`functools.partial` of a figure function of :mod:`coilpath.plot`
    and its arguments (arrays, labels, the formation): bound now (a lambda would see the loop's
    last values), picklable (a figure process draws it, :class:`FigureDrawer`), and no placement
    or path is built or evaluated here. A figure is listed as soon as every result it draws
    is in ``results``, with the arguments it has once the run is over (the stages only add
    results), so a run can draw each one as soon as its stage has run. Besides the study
    figures, the paper's (docs/model.md, "The paper's figures"): ``paper_fig2_velocities``,
    ``paper_fig4_pointsets``, ``paper_fig5_turning_space``, ``paper_fig7_turn_situations``,
    ``paper_fig9_first_contact``.
    """
    from .plot.bodies import body_polygons  # no matplotlib

    plot = _PLOT  # the figure functions by name: matplotlib loads where they draw (the figure process)

    later: list[tuple[str, Callable]] = []

    def save(make, name):
        later.append((name, make))

    traj = results.get("trajectory")
    if traj is not None:
        st = traj.state
        idx = np.unique(np.linspace(0, st.n_times - 1, min(4, st.n_times)).round().astype(int))
        on_route = "route_path_xy" in results  # [route]: the whole route, not the spiral around the lead
        path_xy = results["route_path_xy" if on_route else "trajectory_path_xy"]
        times = [float(st.t[i]) for i in idx]
        save(
            partial(
                plot.formation_figure, st.xy[idx], st.speed[idx], formation, path_xy=path_xy, times=times, ncols=2,
                title="formation on the route" if on_route else "formation on the inward spiral",
            ),
            "formation",
        )  # fmt: skip
        save(partial(plot.speed_heatmap, st.t, st.speed, title="speed of every handle"), "speed_heatmap")
        # Fig. 2: each handle's velocity, its speed along the path's tangent, at the same instants.
        save(
            partial(
                plot.formation_figure, st.xy[idx], st.speed[idx], formation, path_xy=path_xy, times=times, ncols=2,
                velocity=st.tangent[idx] * st.speed[idx, :, None], focus=12,
                title="velocity of every handle along the front of the formation (paper Fig. 2)",
            ),
            "paper_fig2_velocities",
        )  # fmt: skip
    rc = results.get("route_contact")
    if rc is not None:  # [route]: the bodies' clearance along it (saturated at its horizon) and the first contact
        save(
            partial(
                plot.clearance_figure, rc.scan_t, rc.clearance_m, rc.time_s if rc.found else None, None,
                horizon=rc.clearance_horizon_m,
            ),
            "route_clearance",
        )  # fmt: skip
    fc = results.get("first_contact")
    if fc is not None:
        inset = None
        if fc.found:
            i, j = fc.bodies
            rect = body_polygons(fc.state.xy[0], formation)
            inset = {"rect_a": rect[i], "rect_b": rect[j], "labels": (f"body {i}", f"body {j}")}
        save(
            partial(
                plot.clearance_figure, fc.scan_t, fc.scan_clearance, fc.time_s if fc.found else None, inset,
                horizon=fc.scan_horizon_m, inset_bounds=(0.3, 0.4, 0.38, 0.42),
            ),
            "clearance",
        )  # fmt: skip
        if fc.found:
            labels = (f"body {i}", f"body {j}")
            save(
                partial(
                    plot.pointset_contact_figure, fc.contact_corners, fc.contact_points, fc.contact_points_inside,
                    labels, fc.time_s, fc.pointset_density,
                ),
                "paper_fig4_pointsets",
            )  # fmt: skip
            title = f"the full formation at first contact, t = {fc.time_s:.3f} s:\n"
            title += f"bodies {i} and {j} touch (paper Fig. 9)"
            save(
                partial(
                    plot.formation_figure, fc.state.xy[0], fc.state.speed[0], formation,
                    path_xy=results.get("first_contact_path_xy"), highlight=(i, j), title=title,
                ),
                "paper_fig9_first_contact",
            )  # fmt: skip
    mp = results.get("min_pitch")
    if mp is not None:
        n = mp.scan_pitch_m.size
        probes = (mp.probe_pitch_m[n:], mp.probe_margin_m[n:]) if mp.probe_pitch_m.size > n else None
        save(
            partial(
                plot.pitch_margin_figure,
                mp.scan_pitch_m,
                mp.scan_margin_m,
                mp.pitch_m,
                horizon=mp.scan_horizon_m,
                probes=probes,
            ),
            "pitch_margin",
        )
    if "turnaround_polylines" in results:
        save(partial(plot.turnaround_figure, results["turnaround_polylines"]), "turnaround")
    tm = results.get("turn_motion")
    if tm is not None:
        save(
            _turn_situations(tm, results.get("turn_motion_path_xy"), sc.turn.radius, formation),
            "paper_fig7_turn_situations",
        )
    sp = results.get("speed_profile")
    if sp is not None:  # the schedule, the binding agents' limit curves, the constant-speed answer
        sch = sp.schedule
        limits = {"limit_speed": sp.limit_speed, "limit_agents": sp.limit_agents}
        if sc.route is not None:  # s = 0 where the lead starts the route
            limits |= {"title": "time-optimal lead speed along the route", "origin": "the route's start"}
        save(partial(plot.speed_profile_figure, sch.s, sch.v, sp.constant_speed_mps, **limits), "speed_profile")
    cp = results.get("collision_probability")
    if cp is not None:  # the bound over its window (log scale), the limit, the Monte Carlo at the peak
        mc = (cp.at_time_s, cp.mc_probability, cp.mc_ci95)
        fig = partial(plot.probability_figure, cp.t, cp.bound, *mc, p_max=cp.p_max, sigma_m=cp.sigma_m)
        save(fig, "collision_probability")
    spc = results.get("space_clearance")
    if spc is not None:  # the site under the formation at its first exit or tightest moment, the clearances
        save(partial(plot.space_clearance_figure, spc, formation, results.get("space_path_xy")), "space_clearance")
    ag = results.get("agility")
    if ag is not None:  # every agent's peak along the chain, one panel per quantity, with the limits
        p = ag.peaks
        fig = partial(
            plot.agility_figure,
            {k: q.value for k, q in p.items()},
            units={k: q.unit for k, q in p.items()},
            limits={k: q.limit for k, q in p.items()},
            overall={k: (q.peak, q.agent) for k, q in p.items()},
            title=f"peak of every agent over {ag.window_s[0]:g} … {ag.window_s[1]:g} s of the "
            + ("route" if sc.route is not None else "turn"),
        )
        save(fig, "agility")
    ms = results.get("max_lead_speed")
    if ms is not None and tm is not None:  # with the turnaround, as it always was
        # The study's fine profile of lead positions around the turn (the peaks are narrow); the x axis is the
        # lead's arc position, i.e. time at 1 m/s (the reference's convention).
        turn = ms.turn
        phases = {"arc 1": 0.0, "arc 2": turn.s_join, "out-spiral": turn.length}
        save(
            partial(
                plot.speed_ratio_figure,
                ms.profile_s,
                ms.profile_ratio,
                ms.at_time_s,
                ms.peak_ratio,
                ms.handle,
                phases=phases,
            ),
            "speed_ratio",
        )
        peak = results.get("turn_peak")
        if peak is not None:
            st = peak.state
            title = (
                f"the formation in the turning space at its peak speed ratio {ms.peak_ratio:.4f}\n"
                f"(handle {ms.handle}, t = {float(st.t[0]):.2f} s; paper Fig. 5)"
            )
            save(
                partial(
                    plot.formation_figure, st.xy[0], st.speed[0], formation, path_xy=results.get("turn_motion_path_xy"),
                    turn_radius=sc.turn.radius, focus=_inside(st.xy[0], sc.turn.radius), title=title,
                ),
                "paper_fig5_turning_space",
            )  # fmt: skip
    return later


def draw_figures(out: Path, jobs: list[tuple[str, Callable]], formats: tuple[str, ...], workers: int = 0) -> None:
    """Draw every job ``(name, make)`` — ``make()`` returns a Figure — into ``out/<name>.<format>``.

    The jobs are shared among this process and up to ``workers - 1`` forked copies of it
    (``0``: one process per core), each taking the next job not yet taken, so a run's figures take
    about as long as the largest share rather than their sum. One job after another in this process
    instead where forking is not safe (not Linux, or other threads running: a Dask worker, a GUI) or
    not worth it (one job, one core). The first error of a job is raised here, as if it had been drawn here.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from coilpath.plot.base import single_axes
    >>> def job():  # a figure with one (empty) axes
    ...     return single_axes(None, (2.0, 1.5))[0]
    >>> out = pathlib.Path(tempfile.mkdtemp())
    >>> draw_figures(out, [("a", job), ("b", job)], ("png",))
    >>> draw_figures(out, [("c", job)], ("png",), workers=1)  # one after another, in this process
    >>> sorted(p.name for p in out.iterdir())
    ['a.png', 'b.png', 'c.png']
    """
    from . import plot

    def draw(k: int) -> None:
        name, make = jobs[k]
        plot.save_figure(make(), out / name, formats)

    n = min(len(jobs), workers or machine_cores())
    if n <= 1 or not may_fork():
        for k in range(len(jobs)):
            draw(k)
        return
    # The plan views of the formation take 2–3 times the other figures: handed out first, so that
    # no process is left with one of them while the others have finished.
    heavy = [getattr(make, "func", make).__name__ in _HEAVY for _, make in jobs]
    _draw_forked(draw, sorted(range(len(jobs)), key=lambda k: not heavy[k]), n)


#: The figure functions handed out first by :func:`draw_figures` (the slowest to draw).
_HEAVY = frozenset({"formation_figure"})


def _draw_forked(draw: Callable[[int], None], order: list[int], n_procs: int) -> None:
    """``draw(k)`` for every k of ``order``, in that order, over this process and ``n_procs - 1`` forked children.

    The job numbers wait in a pipe; each process reads the next one (a read of 4 bytes from a pipe is
    atomic, so no job is taken twice) until the pipe is empty. The children are multiprocessing's
    "fork" processes: they never return into the caller's stack (no context manager of the caller
    runs twice), and each sends its exception, if any, through its own pipe.
    """
    import multiprocessing

    tokens_r, tokens_w = os.pipe()
    os.write(tokens_w, b"".join(k.to_bytes(4, "little") for k in order))  # ~100 B: fits the pipe
    os.close(tokens_w)

    def take_all() -> None:
        while len(b := os.read(tokens_r, 4)) == 4:
            draw(int.from_bytes(b, "little"))

    children = []  # (process, read end of its error pipe)
    try:
        ctx = multiprocessing.get_context("fork")
        for _ in range(n_procs - 1):
            err_r, err_w = os.pipe()
            child = ctx.Process(target=child_main, args=(take_all, err_r, err_w), daemon=True)
            child.start()
            os.close(err_w)
            children.append((child, err_r))
        take_all()
    except BaseException:
        for child, _ in children:
            child.terminate()
        raise
    finally:
        os.close(tokens_r)
        failure = None
        for child, err_r in children:
            with os.fdopen(err_r, "rb") as fh:
                sent = fh.read()
            child.join()
            if failure is None and (sent or child.exitcode != 0):
                failure = sent_error(sent, child.exitcode)
    if failure is not None:
        raise failure


class FigureDrawer:
    """A run's figures drawn while its studies go on, in a forked figure process.

    Made before the first study (a fork of this process, with no study thread or pool yet):
    the figure process loads matplotlib while this one computes, then draws each job
    :meth:`submit` hands it (pickled into a private temporary folder, its number through a
    pipe) as soon as it comes. On more than one core it forks a second drawer once matplotlib is
    loaded, asleep until :meth:`finish` (this process's studies done, a core free) wakes it to
    take jobs beside it; :meth:`finish` then waits for both (and draws here only what could not be
    handed over, or beside them if matplotlib is loaded here). The first error of a job, there or
    here, is raised by :meth:`finish` (or by a later :meth:`submit`) as if it had been drawn here,
    and a process that ends otherwise, or draws nothing for ``stall_s`` seconds, is an error too.
    Leaving the ``with`` block ends the figure process (and its second drawer, which never outlives
    it) and removes its folder in any case, so nothing is written into the run's staging folder
    once it is left (a failed run publishes nothing).
    Without a figure process (not Linux, other threads running, ``fork=False``) the jobs wait
    and :meth:`finish` draws them all (:func:`draw_figures`): the same files.

    Parameters
    ----------
    out : Path
        The figures' folder (``stage/figures``).
    formats : tuple of str
        As :func:`coilpath.plot.save_figure`'s.
    fork : bool, optional
        Use a figure process; default where forking is safe (:func:`draw_figures`).
    stall_s : float, default 600
        The longest wait for the figure process's next figure (s).

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from functools import partial
    >>> from coilpath.plot.studies import speed_heatmap
    >>> out = pathlib.Path(tempfile.mkdtemp())
    >>> job = partial(speed_heatmap, np.arange(3.0), np.ones((3, 2)))
    >>> with FigureDrawer(out, ("png",)) as drawer:
    ...     drawer.submit([("a", job)])  # drawn from here on, while this process goes on
    ...     drawer.submit([("a", job), ("b", job)])  # "a" is there already
    ...     drawer.finish()
    >>> sorted(p.name for p in out.iterdir())
    ['a.png', 'b.png']
    """

    def __init__(self, out: Path, formats: tuple[str, ...], *, fork: bool | None = None, stall_s: float = 600.0):
        self.out, self.formats, self.stall_s = Path(out), tuple(formats), float(stall_s)
        self._names: set[str] = set()
        self._here: list[tuple[str, Callable]] = []  # drawn by finish(), in this process
        self._jobs = 0  # jobs handed to the figure process
        self._child = None
        if may_fork() if fork is None else fork:
            self._start()

    @property
    def waiting(self) -> int:
        """Jobs handed to the figure process and not taken by it yet (0 without one)."""
        return 0 if self._child is None else _waiting(self._tokens_r)

    @property
    def pid(self) -> int | None:
        """The figure process's id, None without one (or once it has ended here)."""
        return None if self._child is None else self._child.pid

    def __enter__(self) -> FigureDrawer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _start(self) -> None:
        import multiprocessing
        import tempfile

        self._dir = Path(tempfile.mkdtemp(prefix="coilpath-figures-"))
        self._tokens_r, self._tokens_w = os.pipe()
        self._done_r, done_w = os.pipe()
        self._err_r, err_w = os.pipe()
        go_r, self._go_w = os.pipe()  # a byte: the standby drawer joins in (finish)
        ours = (self._tokens_w, self._done_r, self._go_w)  # the child closes this process's ends (child_main: errors)

        parent = os.getpid()

        def take_all() -> None:
            try:
                for fd in ours:
                    os.close(fd)
                _warm_up()  # while the first study runs: matplotlib, the figure modules, a font
                drawn = partial(os.write, done_w, b".")
                # A second drawer forked now (matplotlib loaded, shared), asleep until this process's
                # studies are done and a core is free: the figures' tail is then drawn on both cores.
                standby = Standby(partial(self._draw_each, drawn), go_r) if machine_cores() > 1 else None
                os.close(go_r)
                if standby is not None:  # ended (killed and waited for) with this process, by close()
                    signal.signal(signal.SIGTERM, lambda *_: (standby.end(), exit_now(128 + signal.SIGTERM)))
                self._draw_each(drawn)
                if standby is not None:
                    standby.wait(self.stall_s)
            finally:  # a run killed outright (SIGKILL) cannot remove the jobs' folder: its figure process does
                if os.getppid() != parent:
                    import shutil

                    shutil.rmtree(self._dir, ignore_errors=True)

        ctx = multiprocessing.get_context("fork")
        self._child = ctx.Process(target=child_main, args=(take_all, self._err_r, err_w), daemon=True)
        try:
            self._child.start()
        finally:
            os.close(done_w)
            os.close(err_w)
            os.close(go_r)

    def _draw_each(self, drawn: Callable[[], object]) -> None:
        """Draw the job of each number read from the pipe until it is closed and empty."""
        import pickle

        from . import plot

        while len(b := os.read(self._tokens_r, 4)) == 4:
            with open(self._dir / f"{int.from_bytes(b, 'little')}.pickle", "rb") as fh:
                name, make = pickle.load(fh)  # written by this object's submit
            plot.save_figure(make(), self.out / name, self.formats)
            drawn()

    def submit(self, jobs: list[tuple[str, Callable]]) -> None:
        """Draw every job ``(name, make)`` whose name is new (the formation's plan views first)."""
        import pickle

        self._check()
        new = []
        for name, make in jobs:  # the first job of a name is drawn, once
            if name not in self._names:
                self._names.add(name)
                new.append((name, make))
        new.sort(key=lambda job: getattr(job[1], "func", job[1]).__name__ not in _HEAVY)
        for job in new:
            if self._child is None:
                self._here.append(job)
                continue
            try:
                blob = pickle.dumps(job, protocol=pickle.HIGHEST_PROTOCOL)
            except Exception:  # not picklable (a caller's closure): drawn here by finish()
                self._here.append(job)
                continue
            (self._dir / f"{self._jobs}.pickle").write_bytes(blob)
            os.write(self._tokens_w, self._jobs.to_bytes(4, "little"))  # 4 B: far below the pipe's 64 KiB
            self._jobs += 1

    def _check(self) -> None:
        """Raise the figure process's error now if it has ended with one."""
        if self._child is not None and self._child.exitcode not in (None, 0):
            self._collect()

    def release(self) -> None:
        """Wake the second drawer (this process is about to wait: a core is free); once, and again harmless."""
        if self._child is not None and self._go_w is not None:
            try:
                os.write(self._go_w, b".")
            except BrokenPipeError:  # no second drawer reads it (one core, or it has ended): nothing to wake
                pass
            os.close(self._go_w)
            self._go_w = None

    def finish(self) -> None:
        """Draw what is left (here and there), wait for the figure process and raise its first error."""
        if self._child is None:
            jobs, self._here = self._here, []
            draw_figures(self.out, jobs, self.formats)
            return
        self.release()  # this process is done with its studies: the second drawer joins in
        os.close(self._tokens_w)
        self._tokens_w = None
        try:
            if self._here or "matplotlib" in sys.modules:
                self._draw_each(lambda: None)  # the jobs not taken yet, beside the figure process
            for name, make in self._here:
                from . import plot

                plot.save_figure(make(), self.out / name, self.formats)
            self._here = []
        except BaseException:
            self.close()
            raise
        self._collect()

    def _collect(self) -> None:
        """Wait (bounded) for the figure process to end; raise its error, or how it ended if not 0.

        Its pipes are read as it writes (a figure drawn: a byte; an error larger than a pipe would
        otherwise block it); both closed, it is ending.
        """
        try:
            collect(self._child, [self._done_r, self._err_r], self._err_r, self.stall_s, "a figure process")
        finally:
            self.close()

    def close(self) -> None:
        """End the figure process (if still running) and remove its folder; nothing is drawn after this."""
        import shutil

        child, self._child = self._child, None
        if child is None:
            return
        end_process(child)
        for name in ("_tokens_w", "_go_w", "_tokens_r", "_done_r", "_err_r"):
            fd = getattr(self, name)
            if fd is not None:
                os.close(fd)
                setattr(self, name, None)
        shutil.rmtree(self._dir, ignore_errors=True)


def _warm_up() -> None:
    """Load what the first figure would (matplotlib, the run's figure modules, a font's glyphs), drawing nothing."""
    from .plot import base, formation, paper, studies  # noqa: F401

    fig = base.new_figure((1.0, 1.0), layout=None)
    fig.text(0.5, 0.5, "0.5 m/s")
    fig.canvas.draw()  # on its Agg canvas, in memory


def _waiting(fd: int) -> int:
    """How many job numbers (4 B each) wait in the pipe ``fd``."""
    import array
    import fcntl
    import termios

    n = array.array("i", [0])
    fcntl.ioctl(fd, termios.FIONREAD, n, True)
    return n[0] // 4


#: The paper's four motion situations of the turn (its Fig. 7): the lead on each segment of the turn's path.
_SITUATIONS = ("lead on the in-spiral", "lead on arc 1", "lead on arc 2", "lead on the out-spiral")


def _turn_situations(tm, path_xy, radius: float, formation) -> partial:
    """Fig. 7: one panel per situation, at the sample nearest the middle of the lead's time on that segment.

    On the spirals, which the window may show for long, the middle of the last (in-spiral) or first
    (out-spiral) stretch as long as the two arcs together. The figure's job: the picked instants only.
    """
    plot = _PLOT
    t, seg = tm.t, tm.state.segment[:, 0]
    arcs = t[(seg == 1) | (seg == 2)]
    span = float(arcs[-1] - arcs[0]) if arcs.size > 1 else 10.0
    picks, labels = [], []
    for k, name in enumerate(_SITUATIONS):
        on = np.flatnonzero(seg == k)
        if on.size == 0:
            continue
        lo, hi = float(t[on[0]]), float(t[on[-1]])
        mid = {0: max(lo, hi - span / 2), 3: min(hi, lo + span / 2)}.get(k, 0.5 * (lo + hi))
        i = int(on[np.argmin(np.abs(t[on] - mid))])
        picks.append(i)
        labels.append(f"{name}, t = {float(t[i]):g} s")
    st = tm.state
    view = 1.8 * radius
    return partial(
        plot.formation_figure, st.xy[picks], st.speed[picks], formation, path_xy=path_xy, times=labels, ncols=2,
        turn_radius=radius, window=(-view, view, -view, view),
        title="the four motion situations through the turn (paper Fig. 7)",
    )  # fmt: skip


def _inside(xy: np.ndarray, radius: float) -> int:
    """How many bodies from the lead have both handles within 1.5 × ``radius`` of the origin (at least 1)."""
    far = np.flatnonzero(np.hypot(*xy.T) > 1.5 * radius)
    return max(1, int(far[0]) - 1 if far.size else xy.shape[0] - 1)


def video_cost(formation) -> Cost:
    """What drawing and encoding the five videos of :func:`run_animation` costs (measured, not computed).

    :data:`VIDEO_FRAMES` frames a video at about ``0.02 + 5e-5 N`` s a frame for ``N`` bodies
    (15 ms of figure and encoder, the rest the PolyCollection; 31 ms for the 223-agent
    echelon measured on the machine of docs/performance.md); the polygons of one video
    in memory. ``field`` is ``"formation"``.

    Examples
    --------
    >>> from coilpath.formation import bench_dragon
    >>> c = video_cost(bench_dragon())
    >>> round(c.seconds, 1), c.field
    (23.4, 'formation')
    """
    n = formation.n_bodies
    return Cost(
        bytes=VIDEO_FRAMES * n * 4 * 2 * 8 * 3 + 50e6,
        seconds=5 * VIDEO_FRAMES * (0.02 + 5e-5 * n),
        what=f"5 videos of {VIDEO_FRAMES} frames × {n:,} bodies",
        field="formation",
    )


def run_animation(stage: Path, sc: Scenario, formation, results: dict) -> list[Path]:
    """The videos of a run, into ``stage/videos``: MP4 (GIF only when imageio-ffmpeg cannot run).

    ``coil_in`` (the trajectory study's window, 0–300 s by default), ``approach`` (the last
    :data:`APPROACH_S` s before first contact with the live clearance), ``min_pitch_coil_in``
    (the way in to the turning circle at the minimum pitch), ``turn`` (the turn over the
    turnaround study's window, −100–100 s by default) and ``speeds`` (the turn's speed
    distribution along the formation with the live maximum speed), each of what the study
    stages put in ``results`` (the animation stage of :mod:`coilpath.runner`) and only where
    its study ran. Returns the files written.
    """
    from . import plot
    from .plot.base import fmt_number as fmt

    out = stage / "videos"
    geo = results.get("turnaround")
    radius = sc.turn.radius if geo is None else geo.turn_radius
    written = []

    def video(name, st, title, **kw):
        written.append(plot.write_video(out / name, st, formation, title, n_frames=VIDEO_FRAMES, **kw))

    traj = results.get("trajectory")
    if traj is not None:
        t0, t1 = traj.t[0], traj.t[-1]
        video(
            "coil_in",
            traj.state,
            f"coil-in, {t0:g}–{t1:g} s (pitch {traj.pitch:g} m)",
            path_xy=results["trajectory_path_xy"],
        )
    ap, fc = results.get("approach"), results.get("first_contact")
    if ap is not None:
        i, j = fc.bodies
        capped = bool(np.any(ap.clearance_m >= ap.horizon_m))
        curve = plot.LiveCurve(
            ap.clearance_m,
            "clearance (m)",
            level=0.0,
            level_label="contact",
            note=f"capped at {ap.horizon_m:g} m" if capped else f"true clearance (below the {ap.horizon_m:g} m cap)",
        )
        title = f"approach to first contact: t = {fc.time_s:.3f} s, bodies {i}–{j}"
        video("approach", ap.state, title, path_xy=results["approach_path_xy"], panels=[curve])
    mp = results.get("min_pitch_coil_in")
    if mp is not None:
        title = f"coil-in at the minimum pitch {mp.pitch:.6f} m, to the turning circle R = {fmt(radius)} m"
        video("min_pitch_coil_in", mp.state, title, path_xy=results["min_pitch_coil_in_path_xy"], turn_radius=radius)
    tm = results["animation"]
    t0, t1 = tm.t[0], tm.t[-1]
    turn_kw = {"path_xy": results["animation_path_xy"], "turn_radius": radius}
    video("turn", tm.state, f"the turnaround, {t0:g}–{t1:g} s (entry at 0 s)", **turn_kw)
    limit = sc.limits.speed_limit
    panels = [
        plot.SpeedProfile(tm.state.speed, level=limit, level_label=f"limit {limit:g} m/s"),
        plot.LiveCurve(np.nanmax(tm.state.speed, axis=1), "maximum speed (m/s)", level=limit, level_label="limit"),
    ]
    title = f"speeds through the turn at lead speed {tm.lead_speed:g} m/s"
    video("speeds", tm.state, title, panels=panels, **turn_kw)
    return written
