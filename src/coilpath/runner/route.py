"""A run on a ``[route]``: its path, which studies make sense on it, and the stages of the route's own studies.

With ``[route]`` the lead follows the route instead of the paper's manoeuvre. The studies that
take any path run on it — the trajectory, the agility and the time-optimal speed profile (each
with ``path=``), first contact and clearance along the route (``route_contact``), the maximum
lead speed (``route_max_speed``), the collision probability over the route's motion in its own
window (whichever ``window`` is asked: a route has no turnaround) — and the spiral- and turn-only
ones are skipped, each with a note in summary.json (``route.skipped``). On a route ``t = 0`` and
``s = 0`` are where the lead starts it.
"""

from __future__ import annotations

import json
from functools import lru_cache

import numpy as np

from .. import io
from ..budget import Cost
from ..errors import InputError
from ..scenario import Scenario

__all__ = [
    "ROUTE_PATH_STUDIES",
    "ROUTE_STAGES",
    "ROUTE_STUDY_FIELDS",
    "SKIPPED_ON_A_ROUTE",
    "check_on_route",
    "route_cost",
    "route_of",
    "route_studies",
]

#: The route's own studies: their parameters and the scenario field each comes from.
ROUTE_STUDY_FIELDS: dict[str, dict[str, str]] = {
    "route_contact": {
        "lead_speed": "motion.lead_speed",
        "t_max": "studies.first_contact.t_max",
        "margin": "safety.margin",
    },
    "route_max_speed": {"speed_limit": "limits.speed_limit"},
}
#: The studies that take the route's path as their ``path`` argument when ``[route]`` is given.
ROUTE_PATH_STUDIES = ("trajectory", "route_contact", "route_max_speed", "agility", "speed_profile")
#: The planned studies a route replaces by its own.
_REPLACED = {"first_contact": "route_contact", "max_speed": "route_max_speed"}
#: Why each spiral- or turn-only study does not run on a route (summary.json, ``route.skipped``).
SKIPPED_ON_A_ROUTE = {
    "min_pitch": "the minimum pitch of the paper's inward spiral: no spiral on a route",
    "turnaround": "the paper's S-curve turnaround: a route has its own turns",
    "turn_motion": "the motion through the S-curve turnaround: not on a route",
    "entry_radius": "shorter S-curve turns: not on a route",
    "animation": "the videos show the spiral and the S-curve",
}


@lru_cache(maxsize=8)
def _path(route_json: str, formation):
    from ..studies.route import route_with_lead_in

    return route_with_lead_in(json.loads(route_json), formation)


def route_of(sc: Scenario, formation=None):
    """The path of ``sc.route`` with its lead-in (:func:`coilpath.paths.route_path`); errors name ``route.*``."""
    formation = sc.build_formation() if formation is None else formation
    return _path(sc.route.model_dump_json(), formation)


def check_on_route(sc: Scenario, name: str) -> None:
    """Refuse a study of the spiral or the S-curve on a scenario with a route (a sweep's or a command's).

    Examples
    --------
    >>> sc = Scenario.model_validate({"route": {"segments": [{"kind": "line", "length": 5}]}})
    >>> check_on_route(sc, "trajectory")
    >>> check_on_route(sc, "first_contact")
    Traceback (most recent call last):
    ...
    coilpath.errors.InputError: route = 'first_contact' is out of range: allowed a study of any path ...
    """
    if sc.route is None or name not in {*_REPLACED, *SKIPPED_ON_A_ROUTE}:
        return
    instead = f" ({_REPLACED[name]} is its form on a route)" if name in _REPLACED else ""
    allowed = f"a study of any path ({', '.join(ROUTE_PATH_STUDIES)}, collision_probability), not {name}{instead}"
    raise InputError("route", allowed, name)


def route_studies(sc: Scenario, names: list[str]) -> list[str]:
    """The planned studies of a run on a route: ``"route"`` first, the route's own in place of the spiral's.

    Studies this module does not know (other tables' checks) are kept as they are.

    Examples
    --------
    >>> sc = Scenario.model_validate({"route": {"segments": [{"kind": "line", "length": 5}]}})
    >>> route_studies(sc, ["trajectory", "first_contact", "min_pitch", "turnaround", "turn_motion", "max_speed",
    ...                    "speed_profile", "agility"])
    ['route', 'trajectory', 'route_contact', 'route_max_speed', 'speed_profile', 'agility']
    """
    keep = ["route"]
    for name in names:
        if name not in SKIPPED_ON_A_ROUTE:
            keep.append(_REPLACED.get(name, name))
    return keep


def skipped(sc: Scenario) -> dict[str, str]:
    """The enabled studies a route skips, with why."""
    out = {}
    for name, why in SKIPPED_ON_A_ROUTE.items():
        if name == "animation":
            on = sc.outputs.animation
        else:  # turn_motion has no table of its own: it is the turnaround's
            on = getattr(getattr(sc.studies, name, None), "enabled", False)
        if on:
            out[name] = why
    return out


def route_cost(sc: Scenario, formation) -> Cost:
    """The route's geometry, built (so its errors come before any work): a cost of milliseconds."""
    path = route_of(sc, formation)
    return Cost(bytes=0.0, seconds=1e-3 * len(path.segments), what=f"the route's {len(path.segments)} segments")


def _route_stage(r) -> None:
    """summary.json ``route``: length, segments, smoothing and the skipped studies; the route's polyline."""
    path, route = route_of(r.sc, r.formation), r.sc.route
    kinds: dict[str, int] = {}
    for g in path.segments[1:]:  # the lead-in aside
        kinds[type(g).__name__] = kinds.get(type(g).__name__, 0) + 1
    r.report.summary["route"] = {
        "length_m": path.s_max,
        "lead_in_m": -path.s_min,
        "segments": kinds,
        "method": route.method if route.waypoints is not None else "segments",
        "min_turn_radius_m": route.min_turn_radius,
        "skipped": skipped(r.sc),
    }
    r.headline("route", f"{path.s_max:.6f} m, {sum(kinds.values())} segments")
    if r.sc.outputs.figures:
        r.results["route_path_xy"] = path.point(np.linspace(path.s_min, path.s_max, 3000))


def _route_contact(r) -> None:
    rc = r.study("route_contact")
    r.report.summary["route_contact"] = s = rc.summary()
    if r.sc.outputs.csv:
        r.write(io.write_rows_csv, "route_clearance.csv", rc.rows())
        if rc.found:
            r.write(io.write_state_csv, "route_contact.csv", rc.state, r.names)
    if s["min_clearance_m"] < rc.clearance_horizon_m:
        at = f"{s['min_clearance_m']:.6f} m at t = {s['min_clearance_at_s']:g} s, bodies {s['min_clearance_bodies']}"
    else:  # saturated: no pair came closer than the horizon
        at = f"at least {rc.clearance_horizon_m:g} m throughout"
    r.headline("smallest clearance along the route", at)
    if rc.found:
        i, j = rc.bodies
        r.headline("first contact on the route", f"{rc.time_s:.6f} s, bodies {i}–{j}")
    else:
        lo, hi = rc.t_window_s
        r.headline("first contact on the route", f"none in {lo:g}–{hi:g} s")


def _route_max_speed(r) -> None:
    ms = r.study("route_max_speed")
    r.report.summary["route_max_speed"] = ms.summary()
    r.headline(f"maximum lead speed on the route (limit {ms.speed_limit:g} m/s)", f"{ms.speed_mps:.6f} m/s")
    r.headline(
        "peak speed ratio on the route", f"{ms.peak_ratio:.6f} at handle {ms.handle}, lead s = {ms.at_lead_s_m:.3f} m"
    )


#: The route's stages: (planned study, progress stage, stage function).
ROUTE_STAGES = (
    ("route", "route", _route_stage),
    ("route_contact", "route contact", _route_contact),
    ("route_max_speed", "route maximum lead speed", _route_max_speed),
)
