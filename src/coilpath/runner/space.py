"""The run's space-clearance stage: the scenario's ``[space]`` checked over the motion the run computed.

With a ``[space]`` table, :func:`space_stage` runs
:func:`coilpath.studies.space.space_clearance` over the motion that ``space.motion``
names (``auto``: the route when the scenario has one, else the trajectory, else the
turnaround), on the states that motion's study already placed, and writes
``space_clearance.csv``, the ``"space_clearance"`` entry of summary.json and its
headlines. :func:`space_cost` is its pre-flight estimate.
"""

from __future__ import annotations

import numpy as np

from .. import io
from ..budget import Cost
from ..errors import InputError
from ..scenario import Scenario
from .plan import window_size

__all__ = ["SPACE_MOTION_RESULTS", "space_cost", "space_motion", "space_stage"]

#: For each ``space.motion``, the study (and result key) whose states are checked: a route's motion
#: is the trajectory study's on the route (coilpath.runner.route).
SPACE_MOTION_RESULTS = {"trajectory": "trajectory", "turnaround": "turn_motion", "route": "trajectory"}


def space_motion(sc: Scenario, planned) -> tuple[str, str]:
    """The motion ``space.motion`` names, ``auto`` resolved: ``(its name, the result key of its study)``.

    ``planned`` holds the run's planned studies (:func:`coilpath.runner.plan.planned_studies`) or
    its results so far. With a ``[route]`` the trajectory is the route's motion. Raises an
    InputError naming ``space.motion`` if the run does not compute that motion.
    """
    has_route = getattr(sc, "route", None) is not None
    have = [m for m in ("route", "trajectory", "turnaround") if SPACE_MOTION_RESULTS[m] in planned]
    have = [m for m in have if (m == "route") == has_route or m == "turnaround"]
    motion = sc.space.motion
    if motion == "auto":
        motion = have[0] if have else "route" if has_route else "trajectory"
    elif motion == "trajectory" and has_route:
        motion = "route"  # the trajectory follows the route
    if motion not in have:
        raise InputError("space.motion", f"a motion this run computes ({', '.join(have) or 'none enabled'})", motion)
    return motion, SPACE_MOTION_RESULTS[motion]


def _window(sc: Scenario, motion: str):
    return sc.studies.turnaround if motion == "turnaround" else sc.studies.trajectory


def space_cost(sc: Scenario, formation, planned: list[str]) -> Cost:
    """The pre-flight estimate of the stage: the clearance over the motion's window (its states are given)."""
    from ..studies.space import space_clearance_estimate

    try:
        space = sc.space.build()
    except InputError as e:
        raise InputError(f"space.{e.field}", e.allowed, e.value) from None
    motion, _ = space_motion(sc, planned)
    cost = space_clearance_estimate(window_size(_window(sc, motion)), formation, space, simulated=False)
    times = "studies.turnaround.dt" if motion == "turnaround" else "studies.trajectory.dt"
    return Cost(cost.bytes, cost.seconds, cost.what, times if cost.field == "t" else "formation.bodies")


def _lead_motion(res) -> dict:
    """The lead's motion of a motion result, as keywords of :func:`coilpath.kinematics.simulate`."""
    schedule = getattr(res, "schedule", None)
    if schedule is not None:
        return {"schedule": schedule}
    return {"lead_speed": res.lead_speed, "s0": getattr(res, "s0", 0.0)}


def space_stage(r) -> None:
    """Run the space clearance of ``r`` (a :class:`coilpath.runner.stages.Run`) and report it."""
    from ..studies import space_clearance

    sc = r.sc
    motion, key = space_motion(sc, list(r.results))
    res = r.results[key]
    st = res.state
    out = space_clearance(
        r.formation,
        sc.space.build(),
        res.path,
        st.t,
        state=st,
        motion=motion,
        **_lead_motion(res),
    )
    r.results["space_clearance"] = out
    r.report.summary["space_clearance"] = s = out.summary()
    if sc.outputs.csv:
        r.write(io.write_rows_csv, "space_clearance.csv", out.rows())
    if s["boundary"] is not None:
        b = s["boundary"]
        r.headline(
            f"smallest boundary clearance ({motion})",
            f"{b['min_clearance_m']:.6f} m at t = {b['at_time_s']:g} s, body {b['body']}",
        )
    for o in s["obstacles"]:
        r.headline(
            f"smallest clearance to obstacle {o['obstacle']}",
            f"{o['min_clearance_m']:.6f} m at t = {o['at_time_s']:g} s, body {o['body']}",
        )
    if out.exit_time_s is not None:
        when = "out at the start" if out.exit_at_start else "first exit from the boundary"
        r.headline(when, f"{out.exit_time_s:.6f} s, body {out.exit_body}")
    if out.contact_time_s is not None:
        when = "on an obstacle at the start" if out.contact_at_start else "first obstacle contact"
        r.headline(when, f"{out.contact_time_s:.6f} s, body {out.contact_body}, obstacle {out.contact_obstacle}")
    r.headline(f"{motion} in the space", "feasible" if out.feasible else "infeasible")
    if sc.outputs.figures:
        r.results["space_path_xy"] = res.path.point(np.linspace(float(st.s.min()), float(st.s.max()), 3000))
