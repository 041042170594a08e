"""The space-clearance study: every body's clearance to the site's boundary and obstacles over a motion.

Over a motion of the formation (the trajectory's spiral, the turn's S-curve or a
route: a path, a time grid and the lead's motion on it), per time:

- the smallest signed clearance of any body to the boundary
  (:mod:`coilpath.collision.space`: ``+`` inside, 0 touching or crossing, ``−`` out)
  and the body attaining it;
- for each obstacle, the smallest distance of any body to it and that body.

The *first exit* is the first time any body touches the boundary (its clearance
falls to 0), the *first contact* the first time any body touches an obstacle. Each
is found in three steps, on the continuous motion — the formation placed anew at
each trial time, exactly as :func:`coilpath.kinematics.simulate` places it:

1. The grid: the smallest clearance at every sample.
2. The zoom: between samples ``a`` and ``b`` the smallest clearance falls at most
   ``V`` per second (:func:`point_speed_bound`), so it stays above 0 when
   ``m_a + m_b > V (b − a)``. Every interval that this does not prove, before the
   first sample at or below 0, and the interval bracketing that sample, get 7 more
   samples, for up to 6 levels (and as many extra samples as the grid has). What is
   still not proven is reported as the depth a missed touch could have at most
   (``missed_depth_m``; 0 when every interval is proven clear).
3. The first sample at or below 0 and the one before it bracket the time; bisection
   on "clear at t" narrows it to :data:`REFINE_TOL_S` (1e-7 s), so the printed time
   is right to 1e-6 s.

The motion is *feasible* when no body leaves the boundary or touches an obstacle in
the window.
"""

from __future__ import annotations

import inspect
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..budget import Cost, arguments, require, same_parameters
from ..checks import check_array, check_positive
from ..collision import Space, body_space_clearance, polygon_clearance_cost
from ..errors import InputError
from ..formation import Formation
from ..geometry import body_corners
from ..kinematics import ChainState, check_count, placement_cost, simulate
from ..paths import CompositePath

__all__ = [
    "REFINE_TOL_S",
    "SpaceClearanceResult",
    "point_speed_bound",
    "space_clearance",
    "space_clearance_cost",
    "space_clearance_estimate",
    "zoom_budget",
]

#: Width of the final bracket of an exit or contact time (s).
REFINE_TOL_S = 1e-7
#: Most bisection steps of one refinement (a bracket of 1e9 s halves to 1e-7 s in 54).
_MAX_BISECT = 80
#: Sub-steps per zoomed interval, zoom levels, and the extra samples of the zoom per event (exit,
#: contact): as many as the grid has, at least 100, at most 1,000 (so the zoom at most doubles the work).
_ZOOM, _LEVELS, _ZOOM_MIN, _ZOOM_MAX = 8, 6, 100, 1000
#: Safety factor on the sampled speeds in the speed bound of a body's points (the speeds between
#: samples are not sampled; like the first-contact scan's rate, an assumption, docs/model.md).
_SPEED_MARGIN = 1.25
#: Body-times × (edges + 1) per batch of the per-time minima (bounded memory).
_BATCH = 1 << 18
# The corners, the circle's clearance and the minima per body and time besides the polygon kernel:
# about 1 µs on the default trajectory (301 × 223 against a circle and a square, load 5.5), rounded up.
_SECONDS_PER_BODY_TIME = 1e-6


@dataclass(frozen=True)
class SpaceClearanceResult:
    """Result of :func:`space_clearance`.

    Attributes
    ----------
    space : Space
    motion : str
        Which motion was checked (``"trajectory"``, ``"turnaround"``, ``"route"`` or as given).
    t : ndarray, shape (T,)
        Times (s).
    boundary : ndarray, shape (T,), or None
        Smallest signed boundary clearance of any body (m); None without a boundary.
    boundary_body : ndarray of int, shape (T,), or None
        The body attaining it (smallest index on exact ties; bodies equally close to rounding may tie either way).
    obstacles : ndarray, shape (T, K)
        Smallest distance of any body to each obstacle (m).
    obstacle_body : ndarray of int, shape (T, K)
    exit_time_s, exit_body
        First time a body touches the boundary (s, refined) and which; None if none; the
        window's start when a body is already out then (:attr:`exit_at_start`).
    contact_time_s, contact_body, contact_obstacle
        First time a body touches an obstacle (s, refined), which body and obstacle; None if
        none; the window's start when one touches then (:attr:`contact_at_start`).
    at_time_s : float
        The moment the figures show: the first exit or contact, else the time of the
        smallest clearance.
    at_xy, at_speed : ndarray, shapes (H, 2) and (H,)
        Every handle's position (m) and speed (m/s) at ``at_time_s``.
    missed_depth_m : float
        An exit or contact earlier than the ones reported (or one at all where none is) can
        only have been missed if it goes less deep than this (m): between samples the smallest
        clearance falls at most ``speed_bound_mps`` per second, and the grid is zoomed where
        that leaves room for a touch (:func:`point_speed_bound`); 0 when every interval is
        proven clear.
    speed_bound_mps : float
        That bound on the speed of any body point (m/s).
    """

    space: Space
    motion: str
    t: np.ndarray = field(repr=False)
    boundary: np.ndarray | None = field(repr=False)
    boundary_body: np.ndarray | None = field(repr=False)
    obstacles: np.ndarray = field(repr=False)
    obstacle_body: np.ndarray = field(repr=False)
    exit_time_s: float | None
    exit_body: int | None
    contact_time_s: float | None
    contact_body: int | None
    contact_obstacle: int | None
    at_time_s: float
    at_xy: np.ndarray = field(repr=False)
    at_speed: np.ndarray = field(repr=False)
    missed_depth_m: float = 0.0
    speed_bound_mps: float = math.nan

    @property
    def feasible(self) -> bool:
        """No body leaves the boundary or touches an obstacle in the window."""
        return self.exit_time_s is None and self.contact_time_s is None

    @property
    def exit_at_start(self) -> bool:
        """A body touches or is outside the boundary at the window's start (nothing to refine)."""
        return self.boundary is not None and bool(self.boundary[0] <= 0.0)

    @property
    def contact_at_start(self) -> bool:
        """A body touches an obstacle at the window's start (nothing to refine)."""
        return bool(self.obstacles.shape[1]) and bool(self.obstacles[0].min() <= 0.0)

    @property
    def min_clearance(self) -> np.ndarray:
        """The smallest clearance to any element (boundary or obstacle) per time (m), shape (T,)."""
        parts = [self.obstacles] if self.boundary is None else [self.boundary[:, None], self.obstacles]
        both = np.concatenate(parts, axis=1)
        return both.min(axis=1) if both.shape[1] else np.full(self.t.shape, math.inf)

    def summary(self) -> dict:
        """The ``"space_clearance"`` entry of summary.json."""

        def least(values, bodies):
            k = int(np.argmin(values))
            return {"min_clearance_m": float(values[k]), "at_time_s": float(self.t[k]), "body": int(bodies[k])}

        return {
            "motion": self.motion,
            "space": self.space.summary(),
            "t_window_s": [float(self.t[0]), float(self.t[-1])],
            "boundary": None if self.boundary is None else least(self.boundary, self.boundary_body),
            "obstacles": [
                {"obstacle": k, **least(self.obstacles[:, k], self.obstacle_body[:, k])}
                for k in range(self.obstacles.shape[1])
            ],
            "first_exit": None
            if self.exit_time_s is None
            else {"time_s": self.exit_time_s, "body": self.exit_body, "at_start": self.exit_at_start},
            "first_contact": None
            if self.contact_time_s is None
            else {
                "time_s": self.contact_time_s,
                "body": self.contact_body,
                "obstacle": self.contact_obstacle,
                "at_start": self.contact_at_start,
            },
            "feasible": self.feasible,
            "missed_depth_m": self.missed_depth_m,
            "speed_bound_mps": self.speed_bound_mps,
        }

    def rows(self) -> list[dict]:
        """One CSV row per time: the boundary's and each obstacle's clearance (m) and body."""
        out = []
        for i, t in enumerate(self.t):
            row = {"t_s": float(t)}
            if self.boundary is not None:
                row |= {"boundary_m": float(self.boundary[i]), "boundary_body": int(self.boundary_body[i])}
            for k in range(self.obstacles.shape[1]):
                row[f"obstacle{k}_m"] = float(self.obstacles[i, k])
                row[f"obstacle{k}_body"] = int(self.obstacle_body[i, k])
            out.append(row)
        return out


def zoom_budget(n_times: float) -> int:
    """The extra samples the zoom of one event may take on a grid of ``n_times`` times.

    Examples
    --------
    >>> zoom_budget(10), zoom_budget(301), zoom_budget(1e6)
    (100, 301, 1000)
    """
    return int(min(_ZOOM_MAX, max(_ZOOM_MIN, n_times)))


def space_clearance_estimate(n_times: float, formation: Formation, space: Space, *, simulated: bool = True) -> Cost:
    """What :func:`space_clearance` over ``n_times`` times would cost, without doing it (or its motion).

    The kernel over every body, time and edge
    (:func:`coilpath.collision.space.polygon_clearance_cost`), the placement of the
    formation at every time when the study simulates it (``simulated``), the zoom's samples
    of one event (:func:`zoom_budget`: placed and cleared) and two refinements of
    :data:`_MAX_BISECT` single-time placements. ``field`` is
    ``formation`` when bodies outnumber times, else ``t``.

    Examples
    --------
    >>> from coilpath.collision import make_space
    >>> from coilpath.formation import bench_dragon
    >>> c = space_clearance_estimate(301, bench_dragon(), make_space(circle=20.0))
    >>> round(c.seconds, 3), c.field
    (0.277, 't')
    """
    if not isinstance(formation, Formation):
        raise InputError("formation", "a Formation", type(formation).__name__)
    if not isinstance(space, Space):
        raise InputError("space", "a Space (coilpath.collision.make_space)", type(space).__name__)
    T, N, H = check_count("n_times", n_times), formation.n_bodies, formation.n_handles
    fld = "formation" if N > T else "t"
    kernel = polygon_clearance_cost(T * N, space, field=fld)
    Z = zoom_budget(T)
    refine = placement_cost(2 * _MAX_BISECT + Z, H, field=fld)
    cost = Cost(
        bytes=kernel.bytes + refine.bytes + 4.0 * 16.0 * min(T * N, _BATCH) + 48.0 * T,
        seconds=kernel.seconds
        + _SECONDS_PER_BODY_TIME * T * N
        + refine.seconds
        + (2 * _MAX_BISECT + Z) * (polygon_clearance_cost(N, space).seconds + _SECONDS_PER_BODY_TIME * N),
        what=f"the space clearance of {T:,.0f} times × {N:,} bodies",
        field=fld,
    )
    return cost + placement_cost(T, H, field=fld) if simulated else cost


def _minima(xy: np.ndarray, formation: Formation, space: Space):
    """Per time: the smallest boundary clearance and its body, each obstacle's smallest distance and body."""
    T, N, K = xy.shape[0], formation.n_bodies, len(space.obstacles)
    b = np.empty(T) if space.has_boundary else None
    bb = np.empty(T, dtype=np.intp) if space.has_boundary else None
    o, ob = np.empty((T, K)), np.empty((T, K), dtype=np.intp)
    step = max(1, _BATCH // (N * max(1, space.n_edges)))
    for k in range(0, T, step):
        bv, ov = body_space_clearance(body_corners(xy[k : k + step], formation), space)
        if bv is not None:
            bb[k : k + step] = np.argmin(bv, axis=1)
            b[k : k + step] = np.take_along_axis(bv, bb[k : k + step, None], axis=1)[:, 0]
        if K:
            ob[k : k + step] = np.argmin(ov, axis=1)
            o[k : k + step] = np.take_along_axis(ov, ob[k : k + step, None, :], axis=1)[:, 0]
    return b, bb, o, ob


def point_speed_bound(state: ChainState, formation: Formation) -> float:
    """A bound (m/s) on the speed of any point of any body, from the handles' sampled speeds.

    A point of body ``k`` is ``λF + (1 − λ)R + μ J(F − R)/L`` with ``λ`` in
    ``[−e/L, 1 + e/L]`` and ``|μ| <= w/2`` (``F, R`` its handles, ``L`` its link), so its
    speed is at most ``(1 + (2e + w)/L) max(|v_F|, |v_R|)``; the largest over the samples,
    times :data:`_SPEED_MARGIN` for the speeds between them.

    Examples
    --------
    >>> from coilpath.kinematics import simulate
    >>> from coilpath.paths import CompositePath, LineSegment
    >>> f = Formation.uniform(2, 1.2, 0.4, 0.1)
    >>> st = simulate(CompositePath([LineSegment((-9.0, 0.0), (9.0, 0.0))], s_start=-9.0), f, [0.0, 1.0])
    >>> round(point_speed_bound(st, f), 12)  # 1.25 × (1 + (0.2 + 0.4) / 1.0) × 1 m/s
    2.0
    """
    v = np.abs(state.speed)
    reach = 1.0 + (2.0 * formation.holes + formation.widths) / formation.links
    return _SPEED_MARGIN * float((np.maximum(v[:, :-1], v[:, 1:]) * reach).max())


def _zoom(t: np.ndarray, values: np.ndarray, minima_at, speed: float):
    """Samples refined where the speed bound leaves room for a touch between two of them.

    Between samples ``a`` and ``b`` the smallest clearance falls at most ``speed`` per second,
    so it stays above 0 when ``m_a + m_b > speed (b − a)``. Every interval before the first
    sample at or below 0 that this does not prove, and the interval that brackets that sample,
    gets :data:`_ZOOM` − 1 more samples, for up to :data:`_LEVELS` levels and as many samples
    as the grid has (:func:`zoom_budget`). Returns the samples and how deep a touch could go in
    an interval still not proven clear, ``(speed (b − a) − m_a − m_b) / 2`` at most (m; 0 when
    all are).
    """
    budget = zoom_budget(t.size)
    for level in range(_LEVELS + 1):
        hit = np.flatnonzero(values <= 0.0)
        end = int(hit[0]) if hit.size else t.size - 1
        i = np.arange(end)
        flag = values[i] + values[i + 1] <= speed * (t[i + 1] - t[i])
        if hit.size and end > 0:
            flag[end - 1] = True  # the bracket: its first touch may lie earlier than bisection's
        idx = np.flatnonzero(flag)
        unproven = idx[idx < end - 1] if hit.size else idx
        if not idx.size or level == _LEVELS or budget < _ZOOM - 1:
            break
        idx = idx[: budget // (_ZOOM - 1)]  # the earliest first: the first touch is wanted
        sub = (t[idx, None] + (t[idx + 1] - t[idx])[:, None] * (np.arange(1, _ZOOM) / _ZOOM)).ravel()
        budget -= sub.size
        t, values = np.concatenate((t, sub)), np.concatenate((values, minima_at(sub)))
        order = np.argsort(t, kind="stable")
        t, values = t[order], values[order]
    u = unproven
    depth = 0.5 * (speed * (t[u + 1] - t[u]) - values[u] - values[u + 1])
    return t, values, float(depth.max()) if u.size else 0.0


def _first_touch(values: np.ndarray, t: np.ndarray, minima_at, speed: float) -> tuple[float | None, float]:
    """The first time the smallest clearance reaches 0, and how deep an earlier touch could be and be missed (m).

    The samples are zoomed (:func:`_zoom`), then the first one at or below 0 and the one
    before bracket the time, refined by bisection on "clear at t" to :data:`REFINE_TOL_S`.
    """
    t, values, missed = _zoom(t, values, minima_at, speed)
    hit = np.flatnonzero(values <= 0.0)
    if not hit.size:
        return None, missed
    k = int(hit[0])
    if k == 0:
        return float(t[0]), missed  # already touching at the window's start
    lo, hi = float(t[k - 1]), float(t[k])
    for _ in range(_MAX_BISECT):
        if hi - lo <= REFINE_TOL_S:
            break
        mid = 0.5 * (lo + hi)
        if minima_at(np.array([mid]))[0] > 0.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi), missed


def space_clearance(
    formation: Formation,
    space: Space,
    path: CompositePath,
    t,
    *,
    state: ChainState | None = None,
    motion: str = "trajectory",
    **lead: Any,
) -> SpaceClearanceResult:
    """Each body's clearance to the boundary and obstacles over a motion; the first exit and contact.

    Parameters
    ----------
    formation : Formation
    space : Space
        :func:`coilpath.collision.make_space` (the scenario's ``[space]``).
    path : CompositePath
        The path the lead follows.
    t : array_like, shape (T,)
        Times (s), increasing, at least one.
    state : ChainState, optional
        The formation already placed at ``t`` by that motion (not placed again).
    motion : str, default "trajectory"
        The motion's name, for the summary.
    **lead
        The lead's motion, keywords of :func:`coilpath.kinematics.simulate`
        (``lead_speed``, ``s0``, ``schedule``); the refinement places the formation at
        trial times with them.

    Returns
    -------
    SpaceClearanceResult

    Examples
    --------
    Six bodies on a straight line at 1 m/s towards a wall at x = 20 m (the site is
    30 m × 10 m, the lead's front 0.25 m ahead of its handle):

    >>> from coilpath.collision import make_space
    >>> from coilpath.paths import CompositePath, LineSegment
    >>> f = Formation.uniform(6, 2.0, 0.5, 0.25)
    >>> path = CompositePath([LineSegment((-40.0, 0.0), (60.0, 0.0))], s_start=-40.0)
    >>> site = make_space(boundary=[[-10, -5], [20, -5], [20, 5], [-10, 5]])
    >>> r = space_clearance(f, site, path, np.arange(0.0, 31.0, 5.0))
    >>> round(r.exit_time_s, 6), r.exit_body, r.feasible
    (19.75, 0, False)
    """
    if not isinstance(formation, Formation):
        raise InputError("formation", "a Formation", type(formation).__name__)
    if not isinstance(space, Space):
        raise InputError("space", "a Space (coilpath.collision.make_space)", type(space).__name__)
    if not isinstance(path, CompositePath):
        raise InputError("path", "a CompositePath", type(path).__name__)
    t = check_array("t", t, ndim=1)
    if t.size == 0 or np.any(np.diff(t) <= 0):
        raise InputError("t", "at least one time (s), increasing", f"{t.size} times")
    inspect.signature(simulate).bind(path, formation, t, **lead)  # an unknown keyword fails now
    if lead.get("schedule") is None:
        check_positive("lead_speed", lead.get("lead_speed", 1.0), "m/s")
    if state is not None and (not isinstance(state, ChainState) or state.xy.shape[:2] != (t.size, formation.n_handles)):
        raise InputError("state", f"a ChainState of {t.size} times × {formation.n_handles} handles", type(state))
    require(space_clearance_estimate(t.size, formation, space, simulated=state is None))

    def place(times):
        return simulate(path, formation, times, **lead)

    st = place(t) if state is None else state
    b, bb, o, ob = _minima(st.xy, formation, space)

    def minima_at(which):
        def at(times: np.ndarray) -> np.ndarray:
            bv, _, ov, _ = _minima(place(times).xy, formation, space)
            return bv if which == "boundary" else ov.min(axis=1)

        return at

    speed = point_speed_bound(st, formation)
    exit_t, exit_missed = (None, 0.0) if b is None else _first_touch(b, t, minima_at("boundary"), speed)
    contact_t, contact_missed = (None, 0.0)
    if o.shape[1]:
        contact_t, contact_missed = _first_touch(o.min(axis=1), t, minima_at("obstacles"), speed)
    exit_body = contact_body = contact_obstacle = None
    if exit_t is not None:
        bv, _ = body_space_clearance(body_corners(place([exit_t + REFINE_TOL_S]).xy[0], formation), space)
        exit_body = int(np.argmin(bv))
    if contact_t is not None:
        _, ov = body_space_clearance(body_corners(place([contact_t + REFINE_TOL_S]).xy[0], formation), space)
        contact_body, contact_obstacle = (int(i) for i in np.unravel_index(np.argmin(ov), ov.shape))
    events = [x for x in (exit_t, contact_t) if x is not None]
    if events:
        at = min(events)
        shown = place([at])
        at_xy, at_speed = shown.xy[0], shown.speed[0]
    else:
        parts = [o] if b is None else [b[:, None], o]
        both = np.concatenate(parts, axis=1)
        k = int(np.argmin(both.min(axis=1))) if both.shape[1] else 0
        at, at_xy, at_speed = float(t[k]), st.xy[k], st.speed[k]
    return SpaceClearanceResult(
        space,
        motion,
        t,
        b,
        bb,
        o,
        ob,
        exit_t,
        exit_body,
        contact_t,
        contact_body,
        contact_obstacle,
        at,
        at_xy,
        at_speed,
        missed_depth_m=max(exit_missed, contact_missed),
        speed_bound_mps=speed,
    )


@same_parameters(space_clearance)
def space_clearance_cost(*args, **kwargs) -> Cost:
    """What :func:`space_clearance` with the same arguments would cost, without doing it.

    The times and the space as the study checks them, then :func:`space_clearance_estimate`
    (the placement counted only when no ``state`` is given).

    Examples
    --------
    >>> import numpy as np
    >>> from coilpath.collision import make_space
    >>> from coilpath.formation import bench_dragon
    >>> from coilpath.studies import default_spiral_path
    >>> f = bench_dragon()
    >>> c = space_clearance_cost(f, make_space(circle=20.0), default_spiral_path(f), np.arange(301.0))
    >>> round(c.seconds, 3), c.field
    (0.277, 't')
    """
    kw = arguments(space_clearance, args, kwargs)
    t = np.atleast_1d(np.asarray(kw["t"], dtype=float))
    if t.ndim != 1 or t.size == 0 or not np.all(np.isfinite(t)):
        raise InputError("t", "at least one finite time (s)", f"shape {t.shape}")
    return space_clearance_estimate(t.size, kw["formation"], kw["space"], simulated=kw["state"] is None)
