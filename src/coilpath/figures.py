"""The figures and the animation of a run or a design: which figure is drawn from which result object.

Every function here draws from result objects only (what the study stages of
:mod:`coilpath.runner` put in their ``results`` dict, or a design result): no placement,
no path is built or evaluated here.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import plot
from .scenario import Scenario

__all__ = ["design_figures", "run_animation", "run_figures"]


def design_figures(stage: Path, sc: Scenario, formation, res) -> None:
    """GA history, best curves of several generations (the paper's Fig. 8), the design at its tightest moment.

    Drawn from the design result only (the verified best carries the formation at its tightest moment).
    """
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


def run_figures(stage: Path, sc: Scenario, formation, results: dict) -> None:
    """Every figure the results allow, PNG and/or SVG, into ``stage/figures``.

    Drawn from what the study stages put in ``results`` only: no placement, no path
    is built or evaluated here.
    """
    out = stage / "figures"
    fmts = tuple(sc.outputs.figure_formats)

    def save(fig, name):
        plot.save_figure(fig, out / name, fmts)

    traj = results.get("trajectory")
    if traj is not None:
        st = traj.state
        idx = np.unique(np.linspace(0, st.n_times - 1, min(4, st.n_times)).round().astype(int))
        save(
            plot.formation_figure(
                [st.xy[i] for i in idx],
                [st.speed[i] for i in idx],
                formation,
                path_xy=results["trajectory_path_xy"],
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
            rect = plot.body_polygons(fc.state.xy[0], formation)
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
    if "turnaround_polylines" in results:
        save(plot.turnaround_figure(results["turnaround_polylines"]), "turnaround")
    ms = results.get("max_lead_speed")
    if ms is not None and "turn_motion" in results:  # with the turnaround, as it always was
        # The study's fine profile of lead positions around the turn (the peaks are narrow); the x axis is the
        # lead's arc position, i.e. time at 1 m/s (the reference's convention).
        turn = ms.turn
        phases = {"arc 1": 0.0, "arc 2": turn.s_join, "out-spiral": turn.length}
        save(
            plot.speed_ratio_figure(
                ms.profile_s, ms.profile_ratio, ms.at_time_s, ms.peak_ratio, ms.handle, phases=phases
            ),
            "speed_ratio",
        )


def run_animation(stage: Path, sc: Scenario, formation, results: dict) -> None:
    """GIF (and MP4 where ffmpeg exists) of the formation coiling in, turning and coiling out.

    Draws the turn motion the ``"animation"`` stage computed (:func:`_animation_motion`).
    """
    tm = results["animation"]
    st = tm.state
    geo = results.get("turnaround")
    plot.write_animation(
        stage / "animation",
        st.xy,
        st.speed,
        st.t,
        formation,
        path_xy=results["animation_path_xy"],
        turn_radius=sc.turn.radius if geo is None else geo.turn_radius,
    )
