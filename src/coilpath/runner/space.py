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

#: For each ``space.motion``, the study (and result key) whose states are checked.
SPACE_MOTION_RESULTS = {"trajectory": "trajectory", "turnaround": "turn_motion", "route": "route"}


def space_motion(sc: Scenario, planned: list[str]) -> str:
    """The motion ``space.motion`` names, ``auto`` resolved; an InputError if the run does not compute it.

    ``planned`` is the run's planned studies (:func:`coilpath.runner.plan.planned_studies`).
    """
    motion = sc.space.motion
    if motion == "auto":
        has_route = getattr(sc, "route", None) is not None
        order = (["route"] if has_route else []) + ["trajectory", "turnaround"]
        motion = next((m for m in order if SPACE_MOTION_RESULTS[m] in planned), order[0])
    if SPACE_MOTION_RESULTS[motion] not in planned:
        have = [m for m, key in SPACE_MOTION_RESULTS.items() if key in planned]
        raise InputError("space.motion", f"a motion this run computes ({', '.join(have) or 'none enabled'})", motion)
    return motion


def _window(sc: Scenario, motion: str):
    w = sc.studies
    if motion == "turnaround":
        return w.turnaround
    return getattr(w, "route", None) if motion == "route" and hasattr(w, "route") else w.trajectory


def space_cost(sc: Scenario, formation, planned: list[str]) -> Cost:
    """The pre-flight estimate of the stage: the clearance over the motion's window (its states are given)."""
    from ..studies import space_clearance_cost

    try:
        space = sc.space.build()
    except InputError as e:
        raise InputError(f"space.{e.field}", e.allowed, e.value) from None
    motion = space_motion(sc, planned)
    cost = space_clearance_cost(window_size(_window(sc, motion)), formation, space, simulated=False)
    times = {"trajectory": "studies.trajectory.dt", "turnaround": "studies.turnaround.dt"}.get(motion, "space.motion")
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
    motion = space_motion(sc, [key for key in SPACE_MOTION_RESULTS.values() if key in r.results])
    res = r.results[SPACE_MOTION_RESULTS[motion]]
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
    r.report.summary["space_clearance"] = out.summary()
    if sc.outputs.csv:
        io.write_rows_csv(r.stage / "space_clearance.csv", out.rows())
    s = out.summary()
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
        r.headline("first exit from the boundary", f"{out.exit_time_s:.6f} s, body {out.exit_body}")
    if out.contact_time_s is not None:
        r.headline(
            "first obstacle contact",
            f"{out.contact_time_s:.6f} s, body {out.contact_body}, obstacle {out.contact_obstacle}",
        )
    r.headline(f"{motion} in the space", "feasible" if out.feasible else "infeasible")
    if sc.outputs.figures:
        r.results["space_path_xy"] = res.path.point(np.linspace(float(st.s.min()), float(st.s.max()), 3000))
