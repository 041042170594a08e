"""The study stages of a run: each runs its study, writes its tables and adds its headlines.

A stage is a function of one :class:`Run` (the scenario, the staging folder, the report so
far, the results the figures will draw); :data:`STUDY_STAGES` lists them in run order.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property, partial
from pathlib import Path

import numpy as np

from .. import io
from ..errors import CoilpathError
from ..scenario import Scenario
from .plan import in_scenario_terms, in_window_terms, probability_motion, run_study, study_arguments, video_studies
from .route import ROUTE_STAGES
from .space import space_stage
from .writes import Writes

__all__ = ["EXPORT_MOTIONS", "REFERENCES", "STUDY_STAGES", "Run", "RunReport"]

# Published reference numbers (docs/validation.md#validation) shown beside ours for the contest geometry.
REFERENCES = {
    "lead300": "(4.420274, 2.320429)",
    "v1_300": "0.999709 m/s",
    "contact": "412.473838 s, bodies 0–8",
    "contact_xy": "(1.209931, 1.942784)",
    "min_pitch": "0.450337 m",
    "length": "13.621245 m",
    "radii": "3.005418 / 1.502709 m",
    "max_speed": "1.246266 m/s",
    "peak": "1.604793 at handle 3, t ≈ 14.48 s",
}


@dataclass
class RunReport:
    """What a run produced: the summary dict, the files written and headline rows for the terminal."""

    summary: dict = field(default_factory=dict)
    files: list[str] = field(default_factory=list)
    headlines: list[tuple[str, str, str]] = field(default_factory=list)  # (quantity, value, reference)


def _fmt_xy(p) -> str:
    return f"({p[0]:.6f}, {p[1]:.6f})"


@dataclass
class Run:
    """What the study stages of one run share: the scenario, the staging folder, the report so far."""

    sc: Scenario
    formation: object
    stage: Path
    report: RunReport
    results: dict = field(default_factory=dict)
    map_fn: object = None  # runs the chunked studies' time chunks as tasks (a DaskPool), or None: here
    rank: int = 0  # the running stage's place in STUDY_STAGES: the report's rows are put in that order
    forked: dict = field(default_factory=dict)  # study -> (ForkedCall, longest wait in s): computed meanwhile
    helpers: int = 0  # the run's other processes computing meanwhile (its figure process, forked studies)
    threads: int | None = None  # numba's thread count here before the forks changed it (restored by cancel)
    ranks: list[int] = field(default_factory=list)  # the rank of each headline
    writes: Writes = field(default_factory=Writes)  # the stages' files, written in threads meanwhile

    # Computed once per run: every stage asks, and the labels of a large formation are many.
    @cached_property
    def names(self) -> list[str]:
        return self.formation.labels()

    @cached_property
    def contest(self) -> bool:
        return self.sc.is_contest_geometry()

    @property
    def books(self) -> bool:
        wb = self.sc.outputs.workbooks
        return wb == "always" or (wb == "auto" and self.contest)

    def write(self, writer, name: str, *args) -> None:
        """``writer(stage / name, *args)`` (a writer of :mod:`coilpath.io`) in a thread while the run goes on.

        The run waits for its writes before it forks and before it publishes (:meth:`Writes.wait`).
        """
        self.writes.submit(writer, self.stage / name, *args)

    def ref(self, key: str) -> str:
        """The published reference for the contest geometry, else nothing."""
        return REFERENCES[key] if self.contest else ""

    def study(self, name: str):
        """Study ``name``'s result (computed here, or by the forked copy :meth:`fork` started), kept in results."""
        if name in self.forked:
            call, wait_s = self.forked.pop(name)
            res = call.result(wait_s)
        else:
            res = run_study(self.sc, self.formation, name, self.results.get("trajectory_state"), self.map_fn)
        self.results[name] = res
        return res

    def fork(self, name: str, cost_s: float) -> bool:
        """Start study ``name`` in a forked copy of this process, to be taken by :meth:`study` later.

        Only where that is safe with numba's parallel kernels (:func:`coilpath.forked.may_fork_compiled`)
        and the chunks are not a cluster's tasks; the copy computes what this process would (the
        same code on the same data). ``cost_s``: its estimate (s), which bounds the wait
        (20 times it, at least 10 minutes). Returns whether it was started.
        """
        from ..forked import ForkedCall, may_fork_compiled
        from ..studies.min_pitch import min_pitch_in_numpy, start_compiled

        if self.map_fn is not None:
            return False
        self.writes.wait()  # a fork copies only this thread: none may be in the middle of a write (may_fork)
        if not may_fork_compiled():
            return False
        numpy = name == "min_pitch" and min_pitch_in_numpy(self.formation, **study_arguments(self.sc, name))
        if not numpy:  # its scans compiled (a small formation's are in numpy: no numba at all)
            # numba started here once, for the copy and for this process's later compiled stages (the
            # maximum lead speed): each would pay its ~0.9 s of CPU otherwise. Serial: no thread starts.
            start_compiled()
        state = self.results.get("trajectory_state")
        work = partial(_one_thread, partial(run_study, self.sc, self.formation, name, state))
        call = ForkedCall(work, what=f"the {name} study's process")
        self.forked[name] = (call, max(600.0, 20.0 * cost_s))
        self.helpers += 1
        self._share_cores()
        return True

    def _share_cores(self) -> None:
        """numba's parallel kernels here on the cores the run's other processes leave (at least one).

        Called after the forks (it may start numba's threading layer, after which a forked child
        could not run its parallel kernels). On 2 cores beside a figure process and a forked study,
        a second thread only waits at the kernels' barriers (the default run: 0.3 s less CPU, 0.1-0.3 s
        less wall on one); each kernel's loop is over independent items, so the results are the same.
        """
        import sys

        if "numba" not in sys.modules:
            return
        import numba

        from ..budget import machine_cores

        if self.threads is None:
            self.threads = numba.get_num_threads()
        numba.set_num_threads(max(1, min(self.threads, machine_cores() - self.helpers)))

    def cancel(self) -> None:
        """End the forked studies not taken (a failed run) and wait for the writes; numba's threads as they were."""
        self.writes.close()
        for call, _ in self.forked.values():
            call.cancel()
        self.forked.clear()
        if self.threads is not None:
            import numba

            numba.set_num_threads(self.threads)
            self.threads = None

    def headline(self, quantity: str, value: str, reference: str = "") -> None:
        self.report.headlines.append((quantity, value, reference))
        self.ranks.append(self.rank)


def _one_thread(fn):
    """``fn()`` with numba's parallel kernels on one thread: in a forked study, beside this run and its figures.

    On 2 cores shared with the run's process and the figure process a second thread only waits
    at the kernels' barriers (the default minimum pitch: 2.6 s CPU and wall on one thread, 3.0 s
    on two, at load 4); the kernels' loops are over independent items, so the results are the same.
    """
    import sys

    if "numba" in sys.modules:
        import numba

        numba.set_num_threads(1)
    return fn()


def _trajectory(r: Run) -> None:
    traj = r.study("trajectory")
    r.results["trajectory_state"] = traj.state
    r.report.summary["trajectory"] = traj.summary()
    if r.sc.outputs.csv:
        r.write(io.write_state_csv, "trajectory.csv", traj.state, r.names)
    if r.books:
        r.write(io.write_table_workbook, "result1.xlsx", traj.state, r.names)
    w = r.sc.studies.trajectory
    default_window = (w.t_start, w.t_end, w.dt) == (0.0, 300.0, 1.0)
    t_end = traj.t[-1]
    r.headline(f"lead (x, y) at {t_end:g} s", _fmt_xy(traj.state.xy[-1, 0]), r.ref("lead300") * default_window)
    r.headline(
        f"speed of handle 1 at {t_end:g} s", f"{traj.state.speed[-1, 1]:.6f} m/s", r.ref("v1_300") * default_window
    )
    if r.sc.outputs.figures:
        r.results["trajectory_path_xy"] = _spiral_xy(traj.path, traj.state.s[-1, 0])


def _spiral_xy(path, s_end: float):
    """A figure's polyline of the spiral ``path``: 60 m before the lead's start to 5 m past ``s_end`` (m)."""
    return path.point(np.linspace(max(path.s_min, -60.0), min(path.s_max, s_end + 5), 2000))


def _collision_probability(r: Run) -> None:
    name, study, _, kw = probability_motion(r.sc)
    try:
        state = study(r.formation, **kw).state
    except CoilpathError as e:
        raise in_window_terms(e, name) from None
    peak = run_study(r.sc, r.formation, "collision_probability", state)
    r.results["collision_probability"] = peak
    r.report.summary["collision_probability"] = peak.summary()
    if r.sc.outputs.csv:
        r.write(io.write_probability_csv, "collision_probability.csv", peak.rows())
    (i, j), (lo, hi) = peak.bodies, peak.mc_ci95
    r.headline(
        f"peak collision probability bound (σ = {peak.sigma_m:g} m)",
        f"{peak.peak_bound:.3e} at t = {peak.at_time_s:g} s, bodies {i}–{j} "
        f"(Monte Carlo {peak.mc_probability:.3e}, 95 % CI {lo:.1e}–{hi:.1e})",
    )


def _first_contact(r: Run) -> None:
    fc = r.study("first_contact")
    r.report.summary["first_contact"] = fc.summary()
    if fc.found:
        if r.books:
            r.write(io.write_snapshot_workbook, "result2.xlsx", fc.state, r.names)
        if r.sc.outputs.csv:
            r.write(io.write_state_csv, "first_contact.csv", fc.state, r.names)
        i, j = fc.bodies
        r.headline(
            f"first contact (pitch {r.sc.path.pitch:g} m)", f"{fc.time_s:.6f} s, bodies {i}–{j}", r.ref("contact")
        )
        r.headline("lead (x, y) at first contact", _fmt_xy(fc.lead_xy_m), r.ref("contact_xy"))
        if r.sc.outputs.figures:  # the full formation at first contact (the paper's Fig. 9) on its spiral
            from ..studies import default_spiral_path

            path = default_spiral_path(r.formation, fc.pitch, fc.theta_lead, clockwise=r.sc.path.clockwise)
            r.results["first_contact_path_xy"] = _spiral_xy(path, fc.state.s[0, 0])
    else:
        lo, hi = fc.t_window_s
        r.headline("first contact", f"none in {lo:g}–{hi:g} s")


def _min_pitch(r: Run) -> None:
    mp = r.study("min_pitch")
    r.report.summary["min_pitch"] = mp.summary()
    r.headline(f"minimum pitch to reach R = {r.sc.turn.radius:g} m", f"{mp.pitch_m:.6f} m", r.ref("min_pitch"))


def _turnaround(r: Run) -> None:
    geo = r.study("turnaround")
    tm = r.study("turn_motion")
    r.report.summary["turnaround"] = geo.summary()
    if r.sc.outputs.csv:
        r.write(io.write_state_csv, "turnaround.csv", tm.state, r.names)
    if r.books:
        r.write(io.write_table_workbook, "result4.xlsx", tm.state, r.names)
    r.headline("turnaround length", f"{geo.length:.6f} m", r.ref("length"))
    r.headline("turnaround arc radii", f"{geo.radii[0]:.6f} / {geo.radii[1]:.6f} m", r.ref("radii"))
    if r.sc.outputs.figures:
        from ..turn import turn_polylines

        r.results["turnaround_polylines"] = turn_polylines(geo, 30.0, 30.0)
        r.results["turn_motion_path_xy"] = tm.path.point(np.linspace(tm.path.s_min, tm.path.s_max, 3000))


def _max_speed(r: Run) -> None:
    ms = r.study("max_speed")
    r.results["max_lead_speed"] = ms
    r.report.summary["max_lead_speed"] = ms.summary()
    others = len(ms.caps) > 1 or not ms.feasible  # vehicle limits besides the speed limit: no published reference
    what = "every limit" if others else f"limit {r.sc.limits.speed_limit:g} m/s"
    r.headline(f"maximum lead speed ({what})", f"{ms.speed_mps:.6f} m/s", "" if others else r.ref("max_speed"))
    r.headline(
        "peak speed ratio", f"{ms.peak_ratio:.6f} at handle {ms.handle}, t ≈ {ms.at_time_s:.2f} s", r.ref("peak")
    )
    if others:  # which limit binds, and where
        top = min(ms.caps, key=lambda c: c.speed_mps)
        where = f"{top.name} of agent {top.agent} at lead s = {top.at_lead_s_m:.3f} m"
        r.headline("binding limit", where if ms.feasible else f"path radius {ms.min_radius_m:.6f} m < min_turn_radius")
    if r.sc.outputs.figures and "turn_motion" in r.results:  # the formation at the peak (the paper's Fig. 5)
        from ..studies import turn_motion

        t = ms.at_lead_s_m / r.sc.motion.lead_speed
        kw = {**study_arguments(r.sc, "turn_motion"), "t_start": t, "t_end": t, "dt": 1.0}
        try:
            r.results["turn_peak"] = turn_motion(r.formation, **kw)
        except CoilpathError as e:
            raise in_scenario_terms(e, "turn_motion") from None


def _entry_radius(r: Run) -> None:
    study = r.study("entry_radius")
    summary = study.summary()
    r.report.summary["entry_radius_study"] = summary
    if r.sc.outputs.csv:
        r.write(io.write_rows_csv, "entry_radius.csv", summary["rows"])
    for row in study.rows:
        clear = "—" if not np.isfinite(row.min_clearance) else f"{row.min_clearance:.6f} m"
        verdict = "feasible" if row.feasible else "infeasible"
        r.headline(
            f"turn from R' = {row.entry_radius:.6f} m", f"length {row.length:.6f} m, clearance {clear}, {verdict}"
        )
    if study.shortest is not None:
        r.headline(
            "shortest collision-free turn",
            f"R' = {study.shortest.entry_radius:.6f} m, length {study.shortest.length:.6f} m",
        )


def _speed_profile(r: Run) -> None:
    sp = r.study("speed_profile")
    r.report.summary["speed_profile"] = sp.summary()
    if r.sc.outputs.csv:
        r.write(io.write_rows_csv, "speed_profile.csv", sp.rows())
        if sp.state is not None:  # every agent along the schedule, in the trajectory's tidy format
            r.write(io.write_state_csv, "speed_profile_motion.csv", sp.state, r.names)
    const = f"{sp.constant_speed_time_s:.6f} s at the constant {sp.constant_speed_mps:.6f} m/s"
    r.headline("time-optimal traversal", f"{sp.time_s:.6f} s ({const}: {sp.saving_pct:.2f} % less)")
    top = ", ".join(f"{b['constraint']} of handle {b['agent']}" for b in sp.binding_lengths()[:3])
    r.headline("binding limits (longest first)", top)


def _agility(r: Run) -> None:
    ag = r.study("agility")
    r.report.summary["agility"] = ag.summary()
    if r.sc.outputs.csv:
        r.write(io.write_rows_csv, "agility.csv", ag.rows())
    for name, p in ag.peaks.items():
        verdict = "" if p.holds is None else f" (limit {p.limit:g}: {'holds' if p.holds else 'exceeded'})"
        r.headline(
            f"peak {name.replace('_', ' ')}",
            f"{p.peak:.6f} {p.unit}, {p.of} {p.agent} at t = {p.overall[2]:.2f} s{verdict}",
        )


def _animation_motion(r: Run) -> None:
    """The motions the videos show (:func:`video_studies`, after the studies they start from) and their paths."""
    fc, mp = r.results.get("first_contact"), r.results.get("min_pitch")
    contact = fc.time_s if fc is not None and fc.found else None
    for key, name, study, _, kw in video_studies(r.sc, contact_s=contact, pitch=None if mp is None else mp.pitch_m):
        if key == "approach" and contact is None:
            continue  # no contact: no approach to show
        try:
            res = study(r.formation, **kw)
        except CoilpathError as e:
            raise in_scenario_terms(e, name) from None
        r.results[key] = res
        path = res.path
        whole = key == "animation"  # the turn's path whole; a spiral's around the lead
        r.results[f"{key}_path_xy"] = (
            path.point(np.linspace(path.s_min, path.s_max, 3000)) if whole else _spiral_xy(path, res.state.s[-1, 0])
        )
    traj = r.results.get("trajectory")
    if traj is not None and "trajectory_path_xy" not in r.results:  # the coil-in video's, also without figures
        r.results["trajectory_path_xy"] = _spiral_xy(traj.path, traj.state.s[-1, 0])


def _viewer(r: Run) -> None:
    """viewer.html: the coil-in to the first contact and the turn, frame by frame (:mod:`coilpath.viewer`)."""
    from .. import viewer

    res, sc, f = r.results, r.sc, r.formation
    kw = {"trajectory": res.get("trajectory"), "first_contact": res.get("first_contact"), "title": sc.name}
    turn = res.get("turn_motion", res.get("animation"))
    space = None if sc.space is None else sc.space.build()
    radius = sc.turn.radius if sc.route is None else None if space is None else space.circle  # no turn on a route
    site = [] if space is None else [o for o in (space.boundary, *space.obstacles) if o is not None]
    kw |= {"route": sc.route is not None, "outlines": site, "turn_radius": radius}
    data = viewer.viewer_data(f, f.labels("en"), **kw, turn=turn)  # labels in the page's language
    viewer.write_viewer(r.stage / viewer.VIEWER_FILE, data)


#: The motions an export writes: (file name, result key).
EXPORT_MOTIONS = (("trajectory", "trajectory"), ("turnaround", "turn_motion"))


def _export(r: Run) -> None:
    """export/: the exact motion of every handle (the store ``coilpath export`` reads) and ``[outputs] export``."""
    from .. import export

    labels, g = r.formation.labels("en"), r.sc.geodetic  # ASCII labels for vehicle and GIS tools
    found = [(name, r.results[key]) for name, key in EXPORT_MOTIONS if key in r.results]
    handles = [export.handle_motion(name, res.path, res.state, labels) for name, res in found]
    frame = None if g is None else export.GeoFrame(**g.model_dump())
    o = r.sc.outputs
    r.report.summary["export"] = export.write_run_exports(r.stage, handles, o.export, of=o.export_of, frame=frame)
    motions = ", ".join(h.name for h in handles)
    r.headline("exports in export/", f"{', '.join(o.export)} of the {o.export_of} ({motions})")


#: The study stages of a run, in order: (planned study, progress stage, stage function).
STUDY_STAGES = (
    ROUTE_STAGES[0],  # with [route]: its geometry first
    ("trajectory", "trajectory", _trajectory),
    ("collision_probability", "collision probability", _collision_probability),
    ("first_contact", "first contact", _first_contact),
    ("min_pitch", "minimum pitch", _min_pitch),
    ("turnaround", "turnaround", _turnaround),
    ("max_speed", "maximum lead speed", _max_speed),
    *ROUTE_STAGES[1:],  # first contact and the maximum lead speed along a route
    ("entry_radius", "entry radii", _entry_radius),
    ("speed_profile", "speed profile", _speed_profile),
    ("agility", "agility", _agility),
    ("space_clearance", "space clearance", space_stage),
    ("animation", "animation", _animation_motion),
    ("viewer", "viewer", _viewer),
    ("export", "export", _export),
)
