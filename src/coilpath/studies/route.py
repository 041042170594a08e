"""The studies of a route (a ``[route]`` path): first contact and clearance along it, and the maximum lead speed.

The trajectory on a route is :func:`coilpath.studies.trajectory.trajectory` with ``path=``.
Both studies here take the route's path as :func:`coilpath.paths.route_path` builds it
with a straight lead-in (``s = 0`` where the lead starts the route, the formation
trailing on the lead-in):

- :func:`route_contact`: the earliest time non-neighbour bodies touch (or come within
  ``margin``) while the lead follows the route at constant speed — the contact scan of
  :mod:`coilpath.studies.contact_scan`, which any path can take — and the clearance
  (m, saturated at :data:`CLEARANCE_HORIZON`) at its level-0 samples.
- :func:`route_max_speed`: the largest constant lead speed at which no handle exceeds
  the speed limit anywhere on the route: ``speed_limit / peak`` with the peak of the
  speed ratio ``max_k v_k / v_lead`` over every lead position from the route's start
  until the formation's tail has left its end (the traversal engine's
  :func:`~coilpath.turn.traversal.peak_speed_ratio`, on the route between two straight
  lines, where every ratio is 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..budget import Cost, arguments, require, same_parameters
from ..checks import check_finite, check_positive, check_range
from ..collision import DEFAULT_HORIZON, clearance, clearance_cost
from ..errors import InputError
from ..formation import Formation
from ..kinematics import ChainState
from ..paths import CompositePath, LineSegment, route_path, with_leads
from ..turn.traversal import PeakSearch, TurnPaths, check_search, peak_speed_ratio
from .contact_scan import check_scan, contact_scan, scan_cost
from .probability import safety_envelope
from .trajectory import VECTORISED_PLACEMENT_FACTOR, blame, check_formation, path_placement_cost

__all__ = [
    "CLEARANCE_HORIZON",
    "RouteContactResult",
    "RouteSpeedResult",
    "lead_in",
    "route_contact",
    "route_contact_cost",
    "route_max_speed",
    "route_max_speed_cost",
    "route_with_lead_in",
]

#: Saturation of the clearance profile along a route (m): "at least this much".
CLEARANCE_HORIZON = DEFAULT_HORIZON


def lead_in(formation: Formation) -> float:
    """The straight lead-in (m) a route gets: the formation's links plus its longest, so all of it fits behind.

    Examples
    --------
    >>> lead_in(Formation.uniform(3, 2.0, 0.3, 0.2))
    6.4
    """
    return float(formation.total_link_length + formation.links.max())


def route_with_lead_in(route, formation: Formation | None = None) -> CompositePath:
    """The path of a route description with the lead-in of ``formation`` (:func:`coilpath.paths.route_path`).

    Examples
    --------
    >>> path = route_with_lead_in({"segments": [{"kind": "line", "length": 5.0}]}, Formation.uniform(3, 2.0, 0.3, 0.2))
    >>> path.s_min, path.s_max
    (-6.4, 5.0)
    """
    return route_path(route, lead_in=lead_in(check_formation(formation)))


def _check_path(path: CompositePath) -> CompositePath:
    """A route path: a CompositePath, straight wherever ``s < 0`` (its lead-in) and reaching past ``s = 0``."""
    if not isinstance(path, CompositePath):
        raise InputError("path", "a CompositePath (coilpath.paths.route_path)", type(path).__name__)
    if not path.s_max > 0:
        raise InputError("path", "a path that runs past s = 0 (the lead's start)", path.s_max)
    start, eps = path.s_min, 1e-9 * (1.0 + abs(path.s_min))  # the lead-in's end is 0 to rounding
    for g in path.segments:
        if start < -eps and not isinstance(g, LineSegment):
            raise InputError(
                "path", "straight before s = 0 (a lead-in line: coilpath.paths.route_path)", type(g).__name__
            )
        start += g.length
    return path


@dataclass(frozen=True)
class RouteContactResult:
    """Result of :func:`route_contact`.

    Attributes
    ----------
    found : bool
        False when no non-neighbour bodies touch (come within ``margin``) in the window.
    time_s : float or None
        Earliest contact time (s).
    bodies : tuple of int or None
        The two bodies ``(i, j)`` that touch, ``i < j`` (body 0 is the lead).
    lead_xy_m : tuple of float or None
        The lead's handle at contact (m).
    lead_s_m : float or None
        The lead's arc position on the route at contact (m).
    state : ChainState or None
        Every handle at the contact time (one time).
    verified : bool
        The whole formation is clear at ``t − 1e-6 s`` and in contact at ``t + 1e-6 s``.
    t_window_s : tuple of float
    margin_m, lead_speed : float
    scan_t : ndarray, shape (T,)
        Level-0 scan times (s).
    clearance_m : ndarray, shape (T,)
        Clearance of the bodies at those times (m; at most :data:`CLEARANCE_HORIZON`).
    clearance_pair : ndarray of int, shape (T, 2)
        The bodies attaining it (``-1`` where saturated).
    clearance_horizon_m : float
        The clearance's saturation (m): a value equal to it means "at least this much".
    """

    found: bool
    time_s: float | None
    bodies: tuple[int, int] | None
    lead_xy_m: tuple[float, float] | None
    lead_s_m: float | None
    state: ChainState | None
    verified: bool
    t_window_s: tuple[float, float]
    margin_m: float
    lead_speed: float
    scan_t: np.ndarray = field(repr=False)
    clearance_m: np.ndarray = field(repr=False)
    clearance_pair: np.ndarray = field(repr=False)
    clearance_horizon_m: float = CLEARANCE_HORIZON

    def summary(self) -> dict:
        """The ``"route_contact"`` entry of summary.json."""
        k = int(np.argmin(self.clearance_m))
        return {
            "time_s": self.time_s,
            "bodies": list(self.bodies) if self.bodies is not None else None,
            "lead_xy_m": list(self.lead_xy_m) if self.lead_xy_m is not None else None,
            "lead_s_m": self.lead_s_m,
            "verified": self.verified,
            "margin_m": self.margin_m,
            "t_window_s": list(self.t_window_s),
            "min_clearance_m": float(self.clearance_m[k]),
            "min_clearance_at_s": float(self.scan_t[k]),
            "min_clearance_bodies": [int(b) for b in self.clearance_pair[k]],
            "clearance_horizon_m": self.clearance_horizon_m,
        }

    def rows(self) -> list[dict]:
        """The clearance profile, one row per scan time: ``t_s, clearance_m, body_i, body_j``."""
        return [
            {"t_s": float(t), "clearance_m": float(c), "body_i": int(p[0]), "body_j": int(p[1])}
            for t, c, p in zip(self.scan_t, self.clearance_m, self.clearance_pair, strict=True)
        ]


@dataclass(frozen=True)
class _ContactPlan:
    formation: Formation
    path: CompositePath
    v: float
    dt: float
    rate: float
    t_end: float
    margin: float
    cost: Cost


def _contact_plan(formation, path, lead_speed, t_max, dt_scan, rate, margin) -> _ContactPlan:
    margin = check_range("margin", margin, 0.0, unit="m")
    formation = safety_envelope(check_formation(formation), margin)
    path = _check_path(path)
    v, dt, r = check_scan(lead_speed, dt_scan, rate)
    t_end = path.s_max / v if t_max is None else min(path.s_max / v, check_positive("t_max", t_max, "s"))
    H = formation.n_handles
    field = blame(formation=H / 224.0, **{"dt_scan" if dt_scan is not None else "t_max": t_end / dt / 220.0})
    slow = 1.0 if path.table.polar else VECTORISED_PLACEMENT_FACTOR
    scan = scan_cost(H, t_end, dt, slow, field)  # `slow` scans' worth: the vectorised solver's pace
    n = math.ceil(t_end / dt - 1e-9) + 1
    cl = path_placement_cost(path, n, H, field=field) + clearance_cost(n, formation.n_bodies, CLEARANCE_HORIZON)
    return _ContactPlan(formation, path, v, dt, r, t_end, margin, scan + cl)


def route_contact(
    formation: Formation | None = None,
    *,
    path: CompositePath,
    lead_speed: float = 1.0,
    t_max: float | None = None,
    dt_scan: float | None = None,
    rate: float | None = None,
    margin: float = 0.0,
) -> RouteContactResult:
    """Earliest contact of non-neighbour bodies along a route, and their clearance on the way.

    Parameters
    ----------
    formation : Formation, optional
        Default: the 223-agent echelon.
    path : CompositePath
        The route with its lead-in (:func:`coilpath.paths.route_path`); the lead is at
        ``s = lead_speed · t``.
    lead_speed : float, default 1
        Constant lead speed (m/s), > 0.
    t_max : float, optional
        End of the window (s), > 0; it also ends where the lead reaches the route's end.
    dt_scan, rate : float, optional
        The contact scan's level-0 step (s; default 2 m of lead travel) and its bound on
        how fast a separation falls (m per m; default 0.1): :mod:`coilpath.studies.contact_scan`.
    margin : float, default 0
        Safety margin (m), >= 0: the first time a clearance falls to ``margin``
        (:func:`coilpath.studies.probability.safety_envelope`).

    Returns
    -------
    RouteContactResult

    Examples
    --------
    Ten wide bodies round a hairpin of radius 1.5 m: the lead's outer corner meets body 2.

    >>> from coilpath.paths import route_path
    >>> f = Formation.uniform(10, 2.0, 1.9, 0.2)
    >>> hairpin = {"segments": [{"kind": "line", "length": 5}, {"kind": "arc", "radius": 1.5, "angle": 180},
    ...            {"kind": "line", "length": 30}]}
    >>> res = route_contact(f, path=route_path(hairpin, lead_in=17.0))
    >>> res.found, round(res.time_s, 6), res.bodies, res.verified
    (True, 8.727565, (0, 2), True)
    """
    plan = _contact_plan(formation, path, lead_speed, t_max, dt_scan, rate, margin)
    require(plan.cost)
    f, path, v = plan.formation, plan.path, plan.v
    out = contact_scan(path, f, v, 0.0, plan.t_end, dt_scan=plan.dt, rate=plan.rate)
    bodies = check_formation(formation)  # the clearance of the bodies themselves, not of their envelopes
    prof = clearance(_place(path, bodies, out.t_grid, v), bodies, horizon=CLEARANCE_HORIZON)
    run = {"t_window_s": (0.0, plan.t_end), "margin_m": plan.margin, "lead_speed": v}
    scan = {"scan_t": out.t_grid, "clearance_m": prof.value, "clearance_pair": prof.pair}
    if out.time_s is None:
        return RouteContactResult(False, None, None, None, None, None, True, **run, **scan)
    st = out.state
    x, y = (float(c) for c in st.xy[0, 0])
    return RouteContactResult(True, out.time_s, out.pair, (x, y), float(st.s[0, 0]), st, out.verified, **run, **scan)


def _place(path, formation, t, v):
    from ..kinematics import place_chain

    return place_chain(path, formation, v * t, lead_speed=v, t=t)


@same_parameters(route_contact)
def route_contact_cost(*args, **kwargs) -> Cost:
    """What :func:`route_contact` with the same arguments would cost, without doing it.

    The contact scan's measured rate per handle and level-0 sample (times the vectorised
    solver's factor on a route the compiled kernel cannot place) plus the clearance
    profile (placement and exact clearance at the level-0 samples).

    Examples
    --------
    >>> from coilpath.paths import route_path
    >>> path = route_path({"segments": [{"kind": "line", "length": 100.0}]}, lead_in=400.0)
    >>> c = route_contact_cost(path=path)
    >>> c.field, 0 < c.seconds < 1
    ('formation', True)
    """
    return _contact_plan(**arguments(route_contact, args, kwargs)).cost


@dataclass(frozen=True)
class RouteSpeedResult:
    """Result of :func:`route_max_speed`.

    Attributes
    ----------
    speed_mps : float
        Largest constant lead speed (m/s) at which no handle exceeds ``speed_limit``.
    peak_ratio : float
        ``max_k v_k / v_lead`` over the window.
    at_lead_s_m : float
        Lead arc position of the peak (m; 0 at the route's start).
    handle : int
        First handle attaining it.
    speed_limit : float
        m/s.
    window_m : tuple of float
        Lead positions searched (m): from the route's start until the tail has left its end.
    """

    speed_mps: float
    peak_ratio: float
    at_lead_s_m: float
    handle: int
    speed_limit: float
    window_m: tuple[float, float]

    def summary(self) -> dict:
        """The ``"route_max_speed"`` entry of summary.json."""
        return {
            "speed_mps": self.speed_mps,
            "peak_ratio": self.peak_ratio,
            "at_lead_s_m": self.at_lead_s_m,
            "handle": self.handle,
            "speed_limit_mps": self.speed_limit,
            "window_m": list(self.window_m),
        }


@dataclass(frozen=True)
class _SpeedPlan:
    formation: Formation
    paths: TurnPaths
    s_a: float
    s_b: float
    limit: float
    search: PeakSearch
    cost: Cost


def _speed_plan(formation, path, speed_limit, margin, search) -> _SpeedPlan:
    formation = check_formation(formation)
    path = _check_path(path)
    limit = check_positive("speed_limit", speed_limit, "m/s")
    margin = check_positive("margin", margin, "m")
    search = check_search(search)
    trail = formation.total_link_length + margin
    # Straight lines before and after, where every ratio is 1: the tail leaves the route's end at s_b.
    full = with_leads(path, trail, trail)
    s_a, s_b = max(path.s_min, 0.0), path.s_max + formation.total_link_length + 0.5 * margin
    paths = TurnPaths.along(full, check_finite("s_exit", path.s_max))
    n_scan = math.ceil((s_b - s_a) / search.step) + 1
    # The refinement: each candidate's bracket shrinks 16× per call of 33 lead positions, to xtol.
    calls = math.ceil(math.log(max(2 * search.step / search.xtol, 2.0)) / math.log(16.0))
    n = n_scan + search.n_candidates * calls * 33
    field = blame(formation=formation.n_handles / 224.0, route=n / 1000.0)
    cost = path_placement_cost(full, n, formation.n_handles, field="formation" if field == "formation" else "path")
    return _SpeedPlan(formation, paths, s_a, s_b, limit, search, cost)


def route_max_speed(
    formation: Formation | None = None,
    *,
    path: CompositePath,
    speed_limit: float = 2.0,
    margin: float = 5.0,
    search: PeakSearch | None = None,
) -> RouteSpeedResult:
    """Largest constant lead speed for which no handle exceeds ``speed_limit`` anywhere on the route.

    Every handle's speed is the lead speed times a ratio that depends only on the lead's
    arc position, so the answer is ``speed_limit / peak`` (module notes); the peak is
    searched as in the maximum-lead-speed study of the turn
    (:func:`~coilpath.turn.traversal.peak_speed_ratio`: a scan every ``search.step`` m,
    then the best local maxima refined to ``search.xtol``).

    Parameters
    ----------
    formation : Formation, optional
        Default: the 223-agent echelon.
    path : CompositePath
        The route (:func:`coilpath.paths.route_path`, with or without its lead-in).
    speed_limit : float, default 2
        Largest admissible handle speed (m/s), > 0.
    margin : float, default 5
        Straight line beyond the formation's length before and after the route (m), > 0.
    search : PeakSearch, optional
        Default :class:`~coilpath.turn.traversal.PeakSearch`.

    Returns
    -------
    RouteSpeedResult

    Examples
    --------
    Four bodies round a quarter circle of radius 3 m after a line:

    >>> from coilpath.paths import route_path
    >>> f = Formation.uniform(4, 2.0, 0.3, 0.2)
    >>> r = route_max_speed(f, path=route_path({"segments": [{"kind": "line", "length": 5},
    ...                     {"kind": "arc", "radius": 3, "angle": 90}, {"kind": "line", "length": 5}]}))
    >>> round(r.speed_mps, 6), round(r.peak_ratio, 6), r.handle
    (1.957093, 1.021924, 1)
    """
    plan = _speed_plan(formation, path, speed_limit, margin, search)
    require(plan.cost)
    peak, at, handle = peak_speed_ratio(plan.paths, plan.formation, plan.s_a, plan.s_b, plan.search)
    return RouteSpeedResult(plan.limit / peak, float(peak), float(at), handle, plan.limit, (plan.s_a, plan.s_b))


@same_parameters(route_max_speed)
def route_max_speed_cost(*args, **kwargs) -> Cost:
    """What :func:`route_max_speed` with the same arguments would cost, without doing it.

    Handle placements of the scan and of the refinement at the measured placement
    throughput on the route (:func:`~coilpath.studies.trajectory.path_placement_cost`).

    Examples
    --------
    >>> from coilpath.paths import route_path
    >>> path = route_path({"segments": [{"kind": "line", "length": 100.0}]})
    >>> route_max_speed_cost(path=path).seconds < 5
    True
    """
    return _speed_plan(**arguments(route_max_speed, args, kwargs)).cost
