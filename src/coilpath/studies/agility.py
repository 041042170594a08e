"""The agility study: for a lead motion, the peak of what every agent does and whether every vehicle limit holds.

For each agent, over the motion's instants: the peak speed (m/s), ``|tangential
acceleration|`` and ``|lateral acceleration|`` (m/s²) of every handle and the peak
``|yaw rate|`` (rad/s) of every body, with the time and the lead's arc position of
each peak; the overall peak of each quantity with its agent; and, for each limit given
(``[limits]``), whether it holds. The path check ``min_turn_radius`` compares the
smallest radius of curvature of the path the agents cover with the limit.

The accelerations and yaw rates are the exact ones of :mod:`coilpath.motion` (the
speed ratios' ``dr/ds``, the path's curvature, the bodies' ``dφ/ds``), evaluated at the
motion's instants: each agent's peak is the largest at those instants. At a constant lead
speed, with the formation given, the overall peak of each quantity is then refined between
instants (:func:`coilpath.studies.limits.refine_peaks`, as the maximum-lead-speed study does):
``r'`` climbs steeply as a handle nears a joint of the path and drops there, a peak no grid of
instants sees (3.09 against 1.80 m/s² on the 0.1 s grid of the default turn at 1 m/s).

:func:`agility` takes the turnaround window at a constant lead speed (the default
motion); :func:`agility_of_motion` takes any :class:`~coilpath.kinematics.ChainState`
(one of :func:`~coilpath.kinematics.simulate` with a ``schedule`` carries its accelerations).

Examples
--------
>>> from coilpath.formation import Formation, bench_dragon
>>> r = agility(Formation(bench_dragon().bodies[:4]), t_start=0.0, t_end=30.0, dt=0.5, max_lateral_accel=1.0)
>>> lat = r.peaks["lateral_accel"]
>>> round(lat.peak, 6), lat.agent, lat.holds, lat.refined  # the exact peak, between instants
(1.614951, 1, False, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..budget import Cost, arguments, require, same_parameters
from ..errors import InputError
from ..formation import Formation
from ..kinematics import ChainState, format_count, speed_ratios, time_grid_size
from ..paths import CompositePath
from ..turn.geometry import Turnaround
from ..turn.traversal import PeakSearch, check_search
from .limits import QUANTITIES, Envelope, VehicleLimits, check_limits, min_path_radius, refine_peaks
from .trajectory import VECTORISED_PLACEMENT_FACTOR, check_formation, trajectory, trajectory_cost
from .turn import turn_motion, turn_motion_cost

__all__ = ["AgentPeaks", "AgilityResult", "agility", "agility_cost", "agility_of_motion"]

_CHUNK_HANDLE_STEPS = 50_000  # handle-instants per derivative batch (bounded working memory)
# Time per handle-instant of the derivatives and peaks, beyond the placement: 0.45 µs measured on the
# default window (2,001 instants × 224 handles, 0.2 s at load 3), rounded up.
_SECONDS_PER_HANDLE_STEP = 6e-7
# Working memory per handle-instant of a derivative batch (about 30 float64 temporaries).
_BYTES_PER_HANDLE_STEP = 240.0
# The refinement: each quantity's candidates, about 8 bracket calls of 33 positions each, on at most
# every handle, at twice the bare placement time (derivatives, envelopes): 0.8–1.0 s measured on the
# default turn (load 4–5 on 2 cores) against 1.1 s estimated.
_REFINE_CALLS = 8 * 33
_REFINE_SECONDS_PER_HANDLE_STEP = 1.2e-6


@dataclass(frozen=True)
class AgentPeaks:
    """One quantity's peak for every agent.

    Attributes
    ----------
    name : str
        ``"speed"``, ``"accel"`` (tangential), ``"lateral_accel"`` or ``"yaw_rate"``.
    unit : str
    of : str
        ``"handle"`` (speed, accelerations: one per handle, H) or ``"body"`` (yaw rate: H − 1).
    value : ndarray, shape (N,)
        Each agent's peak of the quantity's magnitude over the motion.
    time_s : ndarray, shape (N,)
        When it happens (s; the first instant of equal values).
    lead_s_m : ndarray, shape (N,)
        The lead's arc position then (m).
    limit : float or None
        The limit given for it (its unit).
    overall : tuple (peak, agent, time (s), lead arc position (m))
        The overall peak: the largest of ``value`` (its first agent), or the refined one between
        instants when that is larger (``refined``).
    refined : bool
    """

    name: str
    unit: str
    of: str
    value: np.ndarray
    time_s: np.ndarray
    lead_s_m: np.ndarray
    limit: float | None
    overall: tuple[float, int, float, float]
    refined: bool = False

    @property
    def peak(self) -> float:
        """The overall peak (its unit)."""
        return self.overall[0]

    @property
    def agent(self) -> int:
        """The agent of the overall peak (handle or body)."""
        return self.overall[1]

    @property
    def holds(self) -> bool | None:
        """Whether every agent keeps within the limit throughout; None without a limit."""
        return None if self.limit is None else bool(self.peak <= self.limit)

    def summary(self) -> dict:
        """The overall peak: value, unit, agent (handle or body), when, where, the limit and whether it holds."""
        return {
            "peak": self.peak,
            "unit": self.unit,
            "agent": self.agent,
            "of": self.of,
            "at_time_s": self.overall[2],
            "at_lead_s_m": self.overall[3],
            "sampled_peak": float(self.value.max()),
            "refined": self.refined,
            "limit": self.limit,
            "holds": self.holds,
        }


@dataclass(frozen=True)
class AgilityResult:
    """Result of :func:`agility` and :func:`agility_of_motion`.

    Attributes
    ----------
    peaks : dict of str to AgentPeaks
        ``"speed"``, ``"accel"``, ``"lateral_accel"``, ``"yaw_rate"``, in that order.
    window_s : tuple of 2 floats
        First and last instant of the motion (s).
    n_times : int
    min_radius_m, min_radius_at_s_m : float
        Smallest radius of curvature of the path the agents cover (m) and its arc position (m).
    limits : VehicleLimits
        The limits given.
    lead_speed_mps : float or None
        The constant lead speed (m/s); None for a lead of varying speed.

    Examples
    --------
    >>> from coilpath.formation import Formation, bench_dragon
    >>> r = agility(Formation(bench_dragon().bodies[:2]), t_start=0.0, t_end=20.0, dt=1.0)
    >>> r.summary()["peaks"]["speed"]["limit"], len(r.rows()), r.rows()[-1]["yaw_rate_radps"]
    (2.0, 3, None)
    """

    peaks: dict[str, AgentPeaks]
    window_s: tuple[float, float]
    n_times: int
    min_radius_m: float
    min_radius_at_s_m: float
    limits: VehicleLimits
    lead_speed_mps: float | None = None

    @property
    def path_holds(self) -> bool | None:
        """Whether the path is nowhere tighter than ``min_turn_radius``; None without that limit."""
        r = self.limits.min_turn_radius
        return None if r is None else bool(self.min_radius_m >= r)

    @property
    def all_hold(self) -> bool:
        """Every limit given holds (True when none is given)."""
        checks = [p.holds for p in self.peaks.values()] + [self.path_holds]
        return all(c for c in checks if c is not None)

    def summary(self) -> dict:
        """The ``"agility"`` entry of summary.json."""
        return {
            "window_s": list(self.window_s),
            "times": self.n_times,
            "lead_speed_mps": self.lead_speed_mps,
            "peaks": {k: p.summary() for k, p in self.peaks.items()},
            "min_radius_m": self.min_radius_m if math.isfinite(self.min_radius_m) else None,
            "min_radius_at_s_m": self.min_radius_at_s_m,
            "min_turn_radius_m": self.limits.min_turn_radius,
            "path_holds": self.path_holds,
            "all_hold": self.all_hold,
        }

    def rows(self) -> list[dict]:
        """One row per handle (agility.csv): each quantity's peak, when and where; the yaw rate of the body
        behind the handle (none for the last handle)."""
        units = {"speed": "mps", "accel": "mps2", "lateral_accel": "mps2", "yaw_rate": "radps"}
        n = self.peaks["speed"].value.size
        rows = []
        for k in range(n):
            row: dict = {"handle": k}
            for name, p in self.peaks.items():
                inside = k < p.value.size
                row[f"{name}_{units[name]}"] = float(p.value[k]) if inside else None
                row[f"{name}_at_time_s"] = float(p.time_s[k]) if inside else None
                row[f"{name}_at_lead_s_m"] = float(p.lead_s_m[k]) if inside else None
            rows.append(row)
        return rows


def _first_peak(value: np.ndarray, time_s: np.ndarray, lead_s: np.ndarray) -> tuple[float, int, float, float]:
    k = int(np.argmax(value >= value.max() * (1.0 - 1e-12)))  # agents on one arc share a peak: the first
    return float(value[k]), k, float(time_s[k]), float(lead_s[k])


def _peaks_of(values: np.ndarray, t: np.ndarray, s_lead: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    i = np.argmax(values, axis=0)
    cols = np.arange(values.shape[1])
    return values[i, cols], t[i], s_lead[i]


def _motion_quantities(path: CompositePath, state: ChainState, constant: bool) -> dict[str, np.ndarray]:
    """Every agent's speed, |tangential|, |lateral| accelerations and |yaw rate| at the state's instants."""
    r = speed_ratios(path, state)
    v = state.speed[:, 0]
    if constant:
        tangential, lateral = r.tangential(v, 0.0), r.lateral(v)
    else:
        tangential, lateral = state.accel_tangential, state.accel_lateral
    # A lead at rest: ratios (and so the turn rates per metre) are 0/0 there, its bodies do not turn.
    yaw = np.where(v[:, None] > 0.0, r.yaw_rate(v), 0.0)
    return {
        "speed": np.abs(state.speed),
        "accel": np.abs(tangential),
        "lateral_accel": np.abs(lateral),
        "yaw_rate": np.abs(yaw),
    }


def _check_state(state: ChainState) -> bool:
    """True for a constant-speed state (no accelerations carried), after checking it can be one."""
    if not isinstance(state, ChainState):
        raise InputError("state", "a ChainState (coilpath.kinematics)", type(state).__name__)
    if state.n_times < 1 or not np.isfinite(state.t).all():
        raise InputError("state", "a motion at finite times (simulate, turn_motion), at least one", "no times")
    if state.accel_tangential is not None and state.accel_lateral is not None:
        return False
    v = state.speed[:, 0]
    if not (v.min() > 0 and v.max() - v.min() <= 1e-12 * v.max()):
        allowed = "a constant lead speed > 0, or a motion with accelerations (simulate(..., schedule=))"
        raise InputError("state", allowed, f"lead speeds {v.min():g} … {v.max():g} m/s")
    return True


def agility_of_motion(
    path: CompositePath,
    state: ChainState,
    *,
    speed_limit: float | None = None,
    max_accel: float | None = None,
    max_lateral_accel: float | None = None,
    max_yaw_rate: float | None = None,
    min_turn_radius: float | None = None,
    formation: Formation | None = None,
    search: PeakSearch | None = None,
) -> AgilityResult:
    """Peaks of every agent's speed, accelerations and yaw rate over a motion, and the limits' verdicts.

    Parameters
    ----------
    path : CompositePath
        The path ``state`` was placed on.
    state : ChainState
        The motion: with accelerations (``simulate(..., schedule=)``) or at a constant lead speed.
    speed_limit, max_accel, max_lateral_accel, max_yaw_rate, min_turn_radius : float, optional
        The limits to check (m/s, m/s², m/s², rad/s, m), each > 0.
    formation : Formation, optional
        The formation of ``state``: with it, at a constant lead speed, the overall peaks are refined
        between the instants (module notes).
    search : PeakSearch, optional
        The refinement's candidates and tolerance (default :class:`~coilpath.turn.traversal.PeakSearch`).

    Returns
    -------
    AgilityResult

    Raises
    ------
    InputError
        A limit that is not > 0; a state without accelerations whose lead speed varies.

    Examples
    --------
    >>> from coilpath.formation import Formation
    >>> from coilpath.kinematics import LeadSchedule, simulate
    >>> from coilpath.paths import LineSegment
    >>> line = CompositePath([LineSegment((0.0, 0.0), (20.0, 0.0))])
    >>> sch = LeadSchedule.from_speeds([8.0, 12.0], [1.0, 3.0])
    >>> st = simulate(line, Formation.uniform(2, 2.0, 0.3, 0.2), [0.0, 1.0, 2.0], schedule=sch)
    >>> r = agility_of_motion(line, st, max_accel=0.5)
    >>> r.peaks["accel"].peak, r.peaks["accel"].holds, r.peaks["yaw_rate"].peak
    (1.0, False, 0.0)
    """
    limits = check_limits(speed_limit, max_accel, max_lateral_accel, max_yaw_rate, min_turn_radius)
    if not isinstance(path, CompositePath):
        raise InputError("path", "a CompositePath", type(path).__name__)
    constant = _check_state(state)
    search = check_search(search)
    if formation is not None and (check_formation(formation).n_handles != state.n_handles):
        raise InputError("formation", f"the formation of the state ({state.n_handles:,} handles)", formation.n_handles)
    v = state.speed[:, 0]
    s_lead = state.s[:, 0]
    refine = formation is not None and constant and state.n_times >= 2 and bool(np.all(np.diff(s_lead) > 0))
    n = max(1, _CHUNK_HANDLE_STEPS // state.n_handles)
    found: dict[str, list] = {k: [] for k in QUANTITIES}
    envelopes: dict[str, list] = {k: [] for k in QUANTITIES}
    for i in range(0, state.n_times, n):
        part = state.at(slice(i, i + n))
        for k, q in _motion_quantities(path, part, constant).items():
            found[k].append(_peaks_of(q, part.t, part.s[:, 0]))
            if refine:  # per unit lead speed, as refine_peaks evaluates them
                envelopes[k].append(Envelope.of(q / float(v[0]) ** QUANTITIES[k].power))
    exact = {}
    if refine:
        joined = {k: Envelope.join(e) for k, e in envelopes.items()}
        exact = refine_peaks(path, formation, s_lead, joined, search)
    peaks = {}
    for k, parts in found.items():
        value, t, s = (np.stack(x) for x in zip(*parts, strict=True))  # (chunks, N)
        j = np.argmax(value, axis=0)  # the first chunk of the peak: the first instant of equal values
        cols = np.arange(value.shape[1])
        q = QUANTITIES[k]
        value, t, s = value[j, cols], t[j, cols], s[j, cols]
        overall, refined = _first_peak(value, t, s), False
        if k in exact:
            unit_peak, at_s, agent = exact[k]
            peak = unit_peak * float(v[0]) ** q.power
            if peak > overall[0]:
                t_at = float(state.t[0]) + (at_s - float(s_lead[0])) / float(v[0])
                overall, refined = (peak, agent, t_at, at_s), True
        peaks[k] = AgentPeaks(k, q.unit, q.of, value, t, s, getattr(limits, q.limit), overall, refined)
    radius, at = min_path_radius(path, float(state.s.min()), float(state.s.max()))
    return AgilityResult(
        peaks=peaks,
        window_s=(float(state.t[0]), float(state.t[-1])),
        n_times=state.n_times,
        min_radius_m=radius,
        min_radius_at_s_m=at,
        limits=limits,
        lead_speed_mps=float(v[0]) if constant else None,
    )


def agility(
    formation: Formation | None = None,
    *,
    turn: Turnaround | None = None,
    lead_speed: float = 1.0,
    t_start: float = -100.0,
    t_end: float = 100.0,
    dt: float = 0.1,
    speed_limit: float | None = 2.0,
    max_accel: float | None = None,
    max_lateral_accel: float | None = None,
    max_yaw_rate: float | None = None,
    min_turn_radius: float | None = None,
    path: CompositePath | None = None,
) -> AgilityResult:
    """The agility study over the turnaround window (or along ``path``) at a constant lead speed.

    The motion is :func:`~coilpath.studies.turn.turn_motion` on the S-curve, or
    :func:`~coilpath.studies.trajectory.trajectory` with ``path=`` (a route); its peaks are
    :func:`agility_of_motion`'s.

    Parameters
    ----------
    formation : Formation, optional
        Default: the 223-agent echelon.
    turn : Turnaround, optional
        Default: the contest's S-curve.
    lead_speed : float, default 1
        Constant lead speed (m/s), > 0.
    t_start, t_end, dt : float
        The time grid (s), ``t = 0`` when the lead reaches the entry; default −100 … 100 s at 0.1 s.
    speed_limit, max_accel, max_lateral_accel, max_yaw_rate, min_turn_radius : float, optional
        The limits checked (m/s, m/s², m/s², rad/s, m), each > 0; the speed limit 2 m/s by default.
    path : CompositePath, optional
        The lead's path instead of the S-curve (``turn`` then None): ``s = lead_speed · t``, a
        route of :func:`coilpath.paths.route_path` with its lead-in (``t = 0`` at the route's start).

    Returns
    -------
    AgilityResult

    Examples
    --------
    >>> from coilpath.formation import Formation, bench_dragon
    >>> r = agility(Formation(bench_dragon().bodies[:4]), t_start=0.0, t_end=30.0, dt=0.5)
    >>> sp = r.peaks["speed"]
    >>> round(sp.peak, 6), sp.agent, sp.holds  # the peak speed ratio, refined between instants
    (1.604793, 3, True)

    Along a route: a quarter circle of radius 3 m, where the lead turns at ``v / R``.

    >>> from coilpath.paths import route_path
    >>> bend = route_path({"segments": [{"kind": "arc", "radius": 3, "angle": 90}]}, lead_in=8.0)
    >>> r = agility(Formation.uniform(3, 2.0, 0.3, 0.2), path=bend, t_start=0.0, t_end=4.0, dt=0.5)
    >>> round(float(r.peaks["yaw_rate"].value[0]), 6), round(r.min_radius_m, 6)
    (0.333333, 3.0)
    """
    state_kw, limits, cost = _agility_plan(
        formation,
        turn,
        lead_speed,
        t_start,
        t_end,
        dt,
        path,
        speed_limit=speed_limit,
        max_accel=max_accel,
        max_lateral_accel=max_lateral_accel,
        max_yaw_rate=max_yaw_rate,
        min_turn_radius=min_turn_radius,
    )
    require(cost)
    tm = turn_motion(**state_kw) if path is None else trajectory(**state_kw)  # one motion, the S-curve's or path's
    return agility_of_motion(tm.path, tm.state, **limits.given(), formation=tm.formation)


def _agility_plan(formation, turn, lead_speed, t_start, t_end, dt, path=None, **limit_kw):
    """The motion's arguments, the limits checked and the cost: the same validation as the study."""
    formation = check_formation(formation)
    state_kw = {"formation": formation, "lead_speed": lead_speed, "t_start": t_start, "t_end": t_end, "dt": dt}
    limits = check_limits(**limit_kw)
    if path is None:
        state_kw["turn"] = turn
        motion = turn_motion_cost(**state_kw)  # validates the motion's parameters as turn_motion does
    elif turn is not None:
        raise InputError("turn", "None when path is given (the lead follows path)", type(turn).__name__)
    else:
        state_kw["path"] = path
        motion = trajectory_cost(**state_kw)  # validates the window on the path as trajectory does
    _, _, n_times = time_grid_size(t_start, t_end, dt)
    H = formation.n_handles
    steps = float(n_times) * H
    search = PeakSearch()
    refine = len(QUANTITIES) * search.n_candidates * _REFINE_CALLS * H * _REFINE_SECONDS_PER_HANDLE_STEP
    if path is not None and not path.table.polar:  # a route the compiled kernel cannot place
        refine *= VECTORISED_PLACEMENT_FACTOR
    derivs = Cost(
        bytes=_BYTES_PER_HANDLE_STEP * min(steps, _CHUNK_HANDLE_STEPS + H),
        seconds=_SECONDS_PER_HANDLE_STEP * steps + refine,
        what=f"speeds, accelerations and yaw rates of {format_count(n_times)} instants × {H:,} handles",
        field=motion.field,
    )
    cost = Cost(
        bytes=motion.bytes + derivs.bytes, seconds=motion.seconds + derivs.seconds, what=derivs.what, field=motion.field
    )
    return state_kw, limits, cost


@same_parameters(agility)
def agility_cost(*args, **kwargs) -> Cost:
    """What :func:`agility` with the same arguments would cost, without doing it.

    The same validation (and errors) as :func:`agility`: the placement of the turnaround motion
    (:func:`~coilpath.studies.turn.turn_motion_cost`) and the derivatives at each instant.

    Examples
    --------
    >>> c = agility_cost()
    >>> c.field, c.seconds < 5.0  # 2,001 instants at 0.1 s: the time step is what to change
    ('dt', True)
    """
    return _agility_plan(**arguments(agility, args, kwargs))[-1]
