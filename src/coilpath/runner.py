"""The ``coilpath run`` pipeline: run every study of a scenario and write its outputs.

Interface layer: it calls the studies, then the writers in :mod:`coilpath.io` and
the figures in :mod:`coilpath.plot`, into a staging folder that
:func:`coilpath.io.staged_output` publishes only when everything succeeded.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import io
from .budget import BudgetError
from .errors import CoilpathError, InputError
from .scenario import Scenario

__all__ = ["STAGES", "RunReport", "run_default", "run_scenario"]

# Published reference numbers (DESIGN.md §4) shown beside ours for the contest geometry.
REFERENCES = {
    "head300": "(4.420274, 2.320429)",
    "v1_300": "0.999709 m/s",
    "contact": "412.473838 s, bodies 0–8",
    "contact_xy": "(1.209931, 1.942784)",
    "min_pitch": "0.450337 m",
    "length": "13.621245 m",
    "radii": "3.005418 / 1.502709 m",
    "max_speed": "1.246266 m/s",
    "peak": "1.604793 at handle 3, t ≈ 14.48 s",
}

#: Stages of a run, for progress displays.
STAGES = ("trajectory", "first contact", "minimum pitch", "turnaround", "maximum lead speed", "figures")


@dataclass
class RunReport:
    """What a run produced: the summary dict, the files written and headline rows for the terminal."""

    summary: dict = field(default_factory=dict)
    files: list[str] = field(default_factory=list)
    headlines: list[tuple[str, str, str]] = field(default_factory=list)  # (quantity, value, reference)


#: For each study, its parameters and the scenario field each one comes from. The one
#: place where scenario fields become study arguments (``run``, ``validate`` and
#: ``sweep`` all go through :func:`study_arguments`), and so also the place that turns
#: an error naming a study parameter back into the scenario field that caused it.
STUDY_FIELDS: dict[str, dict[str, str]] = {
    "trajectory": {
        "pitch": "path.pitch",
        "head_speed": "motion.head_speed",
        "theta_head": "path.start_turns",
        "t_start": "studies.trajectory.t_start",
        "t_end": "studies.trajectory.t_end",
        "dt": "studies.trajectory.dt",
        "clockwise": "path.clockwise",
    },
    "first_contact": {
        "pitch": "path.pitch",
        "head_speed": "motion.head_speed",
        "theta_head": "path.start_turns",
        "t_max": "studies.first_contact.t_max",
        "clockwise": "path.clockwise",
    },
    "min_pitch": {
        "turn_radius": "turn.radius",
        "pitch_lo": "studies.min_pitch.pitch_lo",
        "pitch_hi": "studies.min_pitch.pitch_hi",
        "head_speed": "motion.head_speed",
        "theta_head": "path.start_turns",
    },
    "turnaround": {
        "pitch": "turn.pitch",
        "turn_radius": "turn.radius",
        "ratio": "turn.arc_ratio",
        "entry_radius": "turn.entry_radius",
    },
    "turn_motion": {
        "pitch": "turn.pitch",
        "turn_radius": "turn.radius",
        "ratio": "turn.arc_ratio",
        "entry_radius": "turn.entry_radius",
        "head_speed": "motion.head_speed",
        "t_start": "studies.turnaround.t_start",
        "t_end": "studies.turnaround.t_end",
        "dt": "studies.turnaround.dt",
    },
    "max_speed": {
        "pitch": "turn.pitch",
        "turn_radius": "turn.radius",
        "ratio": "turn.arc_ratio",
        "entry_radius": "turn.entry_radius",
        "speed_limit": "limits.speed_limit",
    },
}


def study_arguments(sc: Scenario, name: str) -> dict:
    """The keyword arguments of study ``name`` (besides the formation), read from the scenario.

    Every key is a parameter listed in :data:`STUDY_FIELDS` for that study.
    """
    if name not in STUDY_FIELDS:
        raise ValueError(f"unknown study {name!r}")
    w = sc.studies
    values = {
        "path.pitch": sc.path.pitch,
        "path.start_turns": sc.theta_head,  # the studies take the angle in rad
        "path.clockwise": sc.path.clockwise,
        "motion.head_speed": sc.motion.head_speed,
        "turn.pitch": sc.turn.pitch,
        "turn.radius": sc.turn.radius,
        "turn.arc_ratio": sc.turn.arc_ratio,
        "turn.entry_radius": sc.turn.entry_radius,
        "limits.speed_limit": sc.limits.speed_limit,
        "studies.trajectory.t_start": w.trajectory.t_start,
        "studies.trajectory.t_end": w.trajectory.t_end,
        "studies.trajectory.dt": w.trajectory.dt,
        "studies.first_contact.t_max": w.first_contact.t_max,
        "studies.min_pitch.pitch_lo": w.min_pitch.pitch_lo,
        "studies.min_pitch.pitch_hi": w.min_pitch.pitch_hi,
        "studies.turnaround.t_start": w.turnaround.t_start,
        "studies.turnaround.t_end": w.turnaround.t_end,
        "studies.turnaround.dt": w.turnaround.dt,
    }
    return {param: values[field] for param, field in STUDY_FIELDS[name].items()}


def scenario_field(name: str, param: str) -> str:
    """The scenario field behind parameter ``param`` of study ``name`` (``param`` itself if none)."""
    if param in ("formation", "n_bodies"):
        return "formation.bodies"
    field = STUDY_FIELDS.get(name, {}).get(param)
    if field == "path.start_turns":
        return "path.start_turns (θ = 2π·turns, rad)"
    return field or param


def in_scenario_terms(err: CoilpathError, name: str) -> CoilpathError:
    """``err`` raised by study ``name``, restated to name the scenario field instead of the parameter.

    An :class:`~coilpath.errors.InputError` or :class:`~coilpath.budget.BudgetError`
    whose field is a study parameter gets the scenario path; any other error is
    prefixed with the study's name so that the user knows which part failed.
    """
    field = getattr(err, "field", None)
    if isinstance(err, InputError) and field is not None:
        new = InputError(scenario_field(name, field), err.allowed, err.value)
    elif isinstance(err, BudgetError):
        new = err.with_field(scenario_field(name, err.field))
    else:
        new = copy.copy(err)
        new.args = (f"studies.{name}: {err}",)
    return new


def run_study(sc: Scenario, formation, name: str):
    """Run one study with its parameters taken from the scenario; returns the study's result object.

    ``name`` is one of ``"trajectory"``, ``"first_contact"``, ``"min_pitch"``,
    ``"turnaround"`` (the S-curve geometry), ``"turn_motion"`` and ``"max_speed"``.
    Errors name the scenario field that caused them (:func:`in_scenario_terms`).
    """
    from . import studies

    study = {
        "trajectory": studies.trajectory,
        "first_contact": studies.first_contact,
        "min_pitch": studies.min_pitch,
        "turnaround": lambda _formation, **kw: studies.turnaround_geometry(**kw),
        "turn_motion": studies.turn_motion,
        "max_speed": studies.max_head_speed,
    }
    if name not in study:
        raise ValueError(f"unknown study {name!r}")
    kwargs = study_arguments(sc, name)
    try:
        return study[name](formation, **kwargs)
    except CoilpathError as e:
        raise in_scenario_terms(e, name) from None


def run_default(out_dir: Path | str, *, step: Callable[[str], None] | None = None) -> RunReport:
    """Run the default scenario (the paper's 223-agent echelon) into ``out_dir``."""
    return run_scenario(Scenario(), out_dir, step=step)


def _fmt_xy(p) -> str:
    return f"({p[0]:.6f}, {p[1]:.6f})"


def run_scenario(
    scenario: Scenario,
    out_dir: Path | str,
    *,
    step: Callable[[str], None] | None = None,
    animate: bool | None = None,
) -> RunReport:
    """Run every enabled study of ``scenario`` and publish the outputs into ``out_dir``.

    Parameters
    ----------
    scenario : Scenario
    out_dir : path
        Replaced as a whole once every file has been written; untouched on failure.
    step : callable, optional
        Called with the name of each stage before it runs (progress display).
    animate : bool, optional
        Write the animation; default ``scenario.outputs.animation``.
    """
    from .studies import contact

    step = step or (lambda _msg: None)
    report = RunReport()
    sc = scenario
    formation = sc.build_formation()
    names = formation.labels()
    contest = sc.is_contest_geometry()
    books = sc.outputs.workbooks == "always" or (sc.outputs.workbooks == "auto" and contest)
    want = sc.studies
    ref = (lambda key: REFERENCES[key]) if contest else (lambda key: "")
    results: dict[str, object] = {}
    with io.staged_output(out_dir, command="run") as stage:
        if want.trajectory.enabled:
            step("trajectory")
            w = want.trajectory
            traj = run_study(sc, formation, "trajectory")
            results["trajectory"] = traj
            report.summary["trajectory"] = traj.summary()
            if sc.outputs.csv:
                io.write_state_csv(stage / "trajectory.csv", traj.state, names)
            if books:
                io.write_table_workbook(stage / "result1.xlsx", traj.state, names)
            default_window = (w.t_start, w.t_end, w.dt) == (0.0, 300.0, 1.0)
            head = traj.state.xy[-1, 0]
            t_end = traj.t[-1]
            report.headlines.append(
                (f"lead (x, y) at {t_end:g} s", _fmt_xy(head), ref("head300") if default_window else "")
            )
            report.headlines.append(
                (
                    f"speed of handle 1 at {t_end:g} s",
                    f"{traj.state.speed[-1, 1]:.6f} m/s",
                    ref("v1_300") if default_window else "",
                )
            )
            if sc.uncertainty.sigma > 0 and want.collision_probability.enabled:
                u = sc.uncertainty
                peak = contact.collision_probability_peak(
                    traj.state, formation, u.sigma, n_samples=u.samples, seed=u.seed
                )
                report.summary["collision_probability"] = peak.summary()

        if want.first_contact.enabled:
            step("first contact")
            fc = run_study(sc, formation, "first_contact")
            results["first_contact"] = fc
            report.summary["first_contact"] = fc.summary()
            if fc.found:
                if books:
                    io.write_snapshot_workbook(stage / "result2.xlsx", fc.state, names)
                if sc.outputs.csv:
                    io.write_state_csv(stage / "first_contact.csv", fc.state, names)
                i, j = fc.bodies
                report.headlines.append(
                    (f"first contact (pitch {sc.path.pitch:g} m)", f"{fc.time_s:.6f} s, bodies {i}–{j}", ref("contact"))
                )
                report.headlines.append(("lead (x, y) at first contact", _fmt_xy(fc.head_xy_m), ref("contact_xy")))
            else:
                lo, hi = fc.t_window_s
                report.headlines.append(("first contact", f"none in {lo:g}–{hi:g} s", ""))

        if want.min_pitch.enabled:
            step("minimum pitch")
            mp = run_study(sc, formation, "min_pitch")
            results["min_pitch"] = mp
            report.summary["min_pitch"] = mp.summary()
            report.headlines.append(
                (f"minimum pitch to reach R = {sc.turn.radius:g} m", f"{mp.pitch_m:.6f} m", ref("min_pitch"))
            )

        if want.turnaround.enabled:
            step("turnaround")
            geo = run_study(sc, formation, "turnaround")
            tm = run_study(sc, formation, "turn_motion")
            results["turnaround"] = geo
            results["turn_motion"] = tm
            summ = geo.summary()
            report.summary["turnaround"] = summ
            if sc.outputs.csv:
                io.write_state_csv(stage / "turnaround.csv", tm.state, names)
            if books:
                io.write_table_workbook(stage / "result4.xlsx", tm.state, names)
            report.headlines.append(("turnaround length", f"{geo.length:.6f} m", ref("length")))
            report.headlines.append(
                ("turnaround arc radii", f"{geo.radii[0]:.6f} / {geo.radii[1]:.6f} m", ref("radii"))
            )

        if want.max_speed.enabled:
            step("maximum lead speed")
            ms = run_study(sc, formation, "max_speed")
            results["max_head_speed"] = ms
            report.summary["max_head_speed"] = ms.summary()
            report.headlines.append(
                (
                    f"maximum lead speed (limit {sc.limits.speed_limit:g} m/s)",
                    f"{ms.speed_mps:.6f} m/s",
                    ref("max_speed"),
                )
            )
            report.headlines.append(
                (
                    "peak speed ratio",
                    f"{ms.peak_ratio:.6f} at handle {ms.handle}, t ≈ {ms.at_time_s:.2f} s",
                    ref("peak"),
                )
            )

        if sc.outputs.figures:
            step("figures")
            _figures(stage, sc, formation, results)
        if animate if animate is not None else sc.outputs.animation:
            step("animation")
            _animation(stage, sc, formation, results)

        io.write_summary(stage / "summary.json", report.summary)
        report.files = sorted(str(p.relative_to(stage)) for p in stage.rglob("*") if p.is_file())
    return report


def _figures(stage: Path, sc: Scenario, formation, results: dict) -> None:
    """Every figure the results allow, PNG and/or SVG, into ``stage/figures``."""
    from . import plot
    from .collision import body_corners

    out = stage / "figures"
    fmts = tuple(sc.outputs.figure_formats)

    def save(fig, name):
        plot.save_figure(fig, out / name, fmts)

    traj = results.get("trajectory")
    if traj is not None:
        st = traj.state
        idx = np.unique(np.linspace(0, st.n_times - 1, min(4, st.n_times)).round().astype(int))
        path_xy = traj.path.point(np.linspace(max(traj.path.s_min, -60.0), min(traj.path.s_max, st.s[-1, 0] + 5), 2000))
        save(
            plot.formation_figure(
                [st.xy[i] for i in idx],
                [st.speed[i] for i in idx],
                formation,
                path_xy=path_xy,
                times=[float(st.t[i]) for i in idx],
                ncols=2,
                title="formation on the inward spiral",
            ),
            "formation",
        )
        save(plot.speed_heatmap(st.t, st.speed, title="speed of every handle"), "speed_heatmap")
    fc = results.get("first_contact")
    if fc is not None:
        inset = None
        if fc.found:
            i, j = fc.bodies
            rect = body_corners(fc.state, formation)[0]
            inset = {"rect_a": rect[i], "rect_b": rect[j], "labels": (f"body {i}", f"body {j}")}
        save(
            plot.clearance_figure(
                fc.scan_t, fc.scan_clearance, fc.time_s if fc.found else None, inset, inset_bounds=(0.3, 0.1, 0.4, 0.42)
            ),
            "clearance",
        )
    mp = results.get("min_pitch")
    if mp is not None:
        save(plot.pitch_margin_figure(mp.scan_pitch_m, mp.scan_margin_m, mp.pitch_m), "pitch_margin")
    geo = results.get("turnaround")
    if geo is not None:
        save(plot.turnaround_figure(_geometry_dict(geo, sc)), "turnaround")
    tm, ms = results.get("turn_motion"), results.get("max_head_speed")
    if tm is not None and ms is not None:
        from .kinematics import place_chain

        st = tm.state
        # A fine grid of lead positions around the turn: the peaks are narrow.
        lo = max(-0.25 * geo.length, float(st.s[0, 0]))
        hi = min(3.0 * geo.length, float(st.s[-1, 0]))
        s = np.linspace(lo, hi, 1200)
        ratio = place_chain(tm.path, formation, s).speed
        # The x axis is the lead's arc position, i.e. time at 1 m/s (the reference's convention).
        phases = {"arc 1": 0.0, "arc 2": geo.s_join, "out-spiral": geo.length}
        save(
            plot.speed_ratio_figure(s, ratio, ms.at_time_s, ms.peak_ratio, ms.handle, phases=phases),
            "speed_ratio",
        )


def _geometry_dict(geo, sc: Scenario) -> dict:
    """Plain geometry for :func:`coilpath.plot.turnaround_figure`."""
    from .turnaround import turnaround_path

    path = turnaround_path(geo, 30.0, 30.0)
    j = path.joints  # entry (0), join, exit
    arc1 = path.point(np.linspace(j[0], j[1], 200))
    arc2 = path.point(np.linspace(j[1], j[2], 200))
    return {
        "turn_radius": sc.turn.radius,
        "entry": np.asarray(geo.entry),
        "exit": np.asarray(geo.exit),
        "centres": np.asarray(geo.centres),
        "radii": np.asarray(geo.radii),
        "join": np.asarray(geo.join),
        "arc1_xy": arc1,
        "arc2_xy": arc2,
        "in_spiral_xy": path.point(np.linspace(path.s_min, j[0], 400)),
        "out_spiral_xy": path.point(np.linspace(j[2], path.s_max, 400)),
        "length": geo.length,
    }


def _animation(stage: Path, sc: Scenario, formation, results: dict) -> None:
    """GIF (and MP4 where ffmpeg exists) of the formation coiling in, turning and coiling out."""
    from . import plot
    from .studies import turn_motion

    w = sc.studies.turnaround
    span = max(abs(w.t_start), abs(w.t_end), 60.0)
    tm = turn_motion(
        formation,
        pitch=sc.turn.pitch,
        head_speed=sc.motion.head_speed,
        turn_radius=sc.turn.radius,
        ratio=sc.turn.arc_ratio,
        entry_radius=sc.turn.entry_radius,
        t_start=-span,
        t_end=span,
        dt=2 * span / 119,
    )
    st = tm.state
    geo = results.get("turnaround")
    path_xy = tm.path.point(np.linspace(tm.path.s_min, tm.path.s_max, 3000))
    plot.write_animation(
        stage / "animation",
        st.xy,
        st.speed,
        st.t,
        formation,
        path_xy=path_xy,
        turn_radius=sc.turn.radius if geo is None else geo.turn_radius,
    )
