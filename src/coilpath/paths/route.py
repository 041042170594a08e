"""Routes: a path from explicit segments or from waypoints smoothed by biarcs (G1) or clothoid fillets (G2).

:func:`route_path` is the one entry point: it takes a route description (the scenario's
``[route]`` table, :class:`coilpath.scenario.route.RouteSpec`, or any object with the
same fields) and returns a :class:`~coilpath.paths.CompositePath` with ``s = 0`` at
the route's start. A straight *lead-in* of ``lead_in`` metres may be put before it,
along the start heading, so a formation fits behind a lead that starts the route.

Smoothing rules (docs/model.md, "Routes"):

- ``method = "biarc"``: the path passes through every waypoint. The heading at an
  interior waypoint bisects the directions of the legs in and out of it; at the first
  waypoint it is ``start.heading`` if given, else the first leg's direction; at the
  last, the last leg's. Each pair is joined by the equal-tangent-length biarc (two
  circular arcs, or a line where the pair is aligned). An arc tighter than
  ``min_turn_radius`` is refused, naming the waypoint.
- ``method = "clothoid"``: the waypoints are the corners of a polyline; each corner
  is rounded by a symmetric clothoid–arc–clothoid fillet whose arc has radius
  ``min_turn_radius`` and whose clothoids are ``transition_length`` long (default
  ``min_turn_radius``); where the corner turns by less than the two clothoids would,
  there is no arc and the clothoids' peak curvature is lower (radius above
  ``min_turn_radius``). Curvature is continuous (G2). Legs too short for their fillets
  are refused, naming the waypoint.

Paths of lines, arcs and clothoids are :class:`RoutePath` objects, which evaluate every
segment at once through :class:`~coilpath.paths.clothoid.ClothoidTable` (the compiled
kernel knows only the polar family; see docs/performance.md for the measured choice).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..checks import check_finite
from ..errors import InputError
from .clothoid import Clothoid, clothoid_family, piece_frame
from .composite import CompositePath, SegmentTable
from .segments import STEP_BACK_F_MAX, CircularArc, LineSegment, Segment, check_length
from .spiral import ArchimedeanSpiral

__all__ = [
    "G2_CURVATURE_TOL",
    "PlacedSpiral",
    "RoutePath",
    "biarc",
    "check_g2",
    "clothoid_corners",
    "route_path",
    "segment_route",
    "waypoint_headings",
    "with_leads",
]

FloatArray = NDArray[np.float64]

#: Joints whose curvatures differ by at most this (1/m) count as G2.
G2_CURVATURE_TOL = 1e-9

#: Most segments or waypoints of one route.
MAX_ROUTE_PARTS = 10_000


class RoutePath(CompositePath):
    """A :class:`CompositePath` of lines, arcs and clothoids, evaluated in one vectorised expression.

    Every segment's native parameter is its local arc length. Without a clothoid the path
    is of the polar family, which the compiled kernel places; only ``arc_length`` is
    overridden (an offset, no loop over segments). With one, the follower solvers see the
    whole path as **one** segment whose native parameter is the arc length ``s`` itself
    (``table`` has one row; a :class:`~coilpath.kinematics.ChainState` on it has
    ``segment`` 0): the path is C¹ in ``s`` (unit tangents, G1 joints), every point is its
    quadrature piece's start plus one quadrature
    (:func:`~coilpath.paths.clothoid.piece_frame`), so no link ever crosses a joint for the
    solver and nothing loops over segments. ``segments`` are the route's as given. Same
    parameters as :class:`CompositePath`.

    Examples
    --------
    >>> path = RoutePath([LineSegment((0.0, 0.0), (2.0, 0.0)), Clothoid((2.0, 0.0), 0.0, 0.0, 0.5, 1.0)])
    >>> path.curvature([1.0, 2.5, 3.0]).round(12).tolist(), path.table.q_end.tolist()
    ([0.0, 0.25, 0.5], [3.0])
    """

    def __init__(self, segments: Sequence[Segment], s_start: float = 0.0) -> None:
        super().__init__(segments, s_start)
        if not all(isinstance(g, LineSegment | CircularArc | Clothoid) for g in self.segments):
            raise InputError("segments", "lines, arcs and clothoids", segments)
        self._ends = self.s_min + np.concatenate(([0.0], np.cumsum([g.length for g in self.segments])))
        #: The segments' quadrature pieces, each row (s at its start, x, y, heading, curvature, rate/2); None
        #: for lines and arcs only (the polar closed forms).
        self.pieces = None
        if not self.table.polar:
            fam = clothoid_family(self.segments)
            n = (fam.last - fam.first + 1).astype(np.intp)
            pieces = fam.pieces.copy()
            pieces[:, 0] += np.repeat(self._ends[:-1], n)  # local → route arc length
            pieces.setflags(write=False)
            self.pieces, self._piece_s = pieces, np.ascontiguousarray(pieces[:, 0])
            one = [np.array([self.s_min]), np.array([self.s_max])]
            for a in one:
                a.setflags(write=False)
            self.q_scale = 1.0 + max(abs(self.s_min), abs(self.s_max))
            self.table = SegmentTable(one[0], one[1], self.q_scale, None)

    def _at(self, q):
        """The pieces at route arc lengths ``q``; NaN takes the last and stays NaN."""
        q = np.asarray(q, dtype=float)
        i = np.searchsorted(self._piece_s, q, side="right")
        i -= 1
        np.maximum(i, 0, out=i)  # before the first piece (a trial point off the path): the first, extended
        return self.pieces[i], q

    def locate(self, s: ArrayLike) -> tuple[NDArray[np.intp], FloatArray]:
        if self.pieces is None:
            return super().locate(s)
        s = self._check_domain(s)
        return np.zeros(s.shape, dtype=np.intp), s

    def arc_length(self, seg: NDArray[np.intp], q: FloatArray) -> FloatArray:
        if self.pieces is not None:
            return np.array(q, dtype=float)
        return self._ends[np.asarray(seg)] + np.asarray(q, dtype=float)

    def frame_q(self, seg: NDArray[np.intp], q: FloatArray) -> tuple[FloatArray, ...]:
        if self.pieces is None:
            return super().frame_q(seg, q)
        return piece_frame(*self._at(q))

    def speed_q(self, seg: NDArray[np.intp], q: FloatArray) -> FloatArray:
        return np.ones(np.broadcast(np.asarray(seg), np.asarray(q)).shape)

    def curvature_q(self, seg: NDArray[np.intp], q: FloatArray) -> FloatArray:
        if self.pieces is None:
            return super().curvature_q(seg, q)
        p, q = self._at(q)
        return p[..., 4] + 2.0 * p[..., 5] * (q - p[..., 0])

    def step_back_q(self, seg: NDArray[np.intp], q: FloatArray, L: float) -> FloatArray:
        if self.pieces is None:
            return super().step_back_q(seg, q, L)
        # The arc of a chord L at the local curvature, L(1 + L²κ²/24) (see paths.polar_step_back).
        kappa = self.curvature_q(seg, q)
        f = (L * L / 24.0) * kappa * kappa
        return L * np.where(f <= STEP_BACK_F_MAX, 1.0 + f, 1.0)


@dataclass(frozen=True)
class PlacedSpiral(ArchimedeanSpiral):
    """An :class:`ArchimedeanSpiral` about ``offset`` instead of the origin.

    Examples
    --------
    >>> sp = PlacedSpiral(0.55, 4 * np.pi, 2 * np.pi, offset=(10.0, 0.0))
    >>> sp.point([0.0]).round(6).tolist()
    [[11.1, -0.0]]
    """

    offset: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        super().__post_init__()
        ox, oy = (check_finite("offset.x", self.offset[0]), check_finite("offset.y", self.offset[1]))
        object.__setattr__(self, "offset", (ox, oy))
        self._derive(self.q_start, self.q_end, self.length, (ox, oy, *self.coef[2:]))


def _get(spec, name: str, default=None):
    """Field ``name`` of a route part given as a mapping or an object."""
    if isinstance(spec, dict):
        return spec.get(name, default)
    return getattr(spec, name, default)


def _heading_of(t: FloatArray) -> float:
    return math.atan2(float(t[1]), float(t[0]))


def _max_curvature(seg: Segment) -> float:
    """Largest |curvature| (1/m) of a segment (monotone along each kind)."""
    q = np.array([seg.q_start, seg.q_end])
    return float(np.abs(seg.curvature_q(q)).max())


def _spiral_part(p, heading, spec, field):
    pitch = check_length(f"{field}.pitch", _get(spec, "pitch"))
    turns = check_finite(f"{field}.turns", _get(spec, "turns"))
    if turns == 0:
        raise InputError(f"{field}.turns", "!= 0 (positive turns left, negative right)", turns)
    r_start = check_length(f"{field}.start_radius", _get(spec, "start_radius"))
    inward = bool(_get(spec, "inward", True))
    b = pitch / (2.0 * math.pi)
    th0 = r_start / b
    th1 = th0 - 2.0 * math.pi * abs(turns) if inward else th0 + 2.0 * math.pi * abs(turns)
    if th1 < 0:
        allowed = f"at most {th0 / (2 * math.pi):.6g} turns in from radius {r_start:g} m at pitch {pitch:g} m"
        raise InputError(f"{field}.turns", allowed, turns)
    cw = turns < 0
    base = ArchimedeanSpiral(pitch, th0, th1, clockwise=cw)
    rot = heading - _heading_of(base.start_tangent())
    turned = ArchimedeanSpiral(pitch, th0, th1, clockwise=cw, rotation=rot)
    start = turned.start
    return PlacedSpiral(pitch, th0, th1, clockwise=cw, rotation=rot, offset=(p[0] - start[0], p[1] - start[1]))


#: The largest arc angle of a route segment (deg): 1e6 rad.
_MAX_ARC_DEG = math.degrees(1e6)


def _segment_part(p, heading, kappa_end, spec, field) -> Segment:
    """One explicit route segment starting at point ``p`` with ``heading`` (rad)."""
    kind = _get(spec, "kind")
    t = (math.cos(heading), math.sin(heading))
    if kind == "line":
        L = check_length(f"{field}.length", _get(spec, "length"))
        return LineSegment(tuple(p), (p[0] + L * t[0], p[1] + L * t[1]))
    if kind == "arc":
        R = check_length(f"{field}.radius", _get(spec, "radius"))
        deg = check_finite(f"{field}.angle", _get(spec, "angle"))
        angle = math.radians(deg)
        # Refused in the user's degrees: below 1e-300 deg an arc has no length (its radians underflow to 0).
        if not 1e-300 <= abs(deg) <= _MAX_ARC_DEG:
            raise InputError(f"{field}.angle", f"a signed angle, 1e-300 <= |angle| <= {_MAX_ARC_DEG:.6g} deg", deg)
        sg = 1.0 if angle > 0 else -1.0
        c = (p[0] - sg * R * t[1], p[1] + sg * R * t[0])
        return CircularArc(c, R, math.atan2(p[1] - c[1], p[0] - c[0]), angle)
    if kind == "clothoid":
        k0 = _get(spec, "start_curvature")
        k0 = kappa_end if k0 is None else check_finite(f"{field}.start_curvature", k0)
        rate = check_finite(f"{field}.curvature_rate", _get(spec, "curvature_rate"))
        L = check_length(f"{field}.length", _get(spec, "length"))
        return Clothoid(tuple(p), heading, k0, rate, L)
    if kind == "spiral":
        return _spiral_part(p, heading, spec, field)
    raise InputError(f"{field}.kind", "line, arc, clothoid or spiral", kind)


def check_g2(segments: Sequence[Segment], field: str = "segments", first: int = 0) -> None:
    """Curvature continuity at every joint (within :data:`G2_CURVATURE_TOL` 1/m), else an :class:`InputError`.

    ``first`` is the index the field names give the first segment.

    Examples
    --------
    >>> check_g2([LineSegment((0.0, 0.0), (1.0, 0.0)), Clothoid((1.0, 0.0), 0.0, 0.0, 0.1, 1.0)])
    >>> check_g2([LineSegment((0.0, 0.0), (1.0, 0.0)), CircularArc((1.0, 1.0), 1.0, -np.pi / 2, 1.0)])
    Traceback (most recent call last):
    ...
    coilpath.errors.InputError: segments[1] = 1.0 is out of range: allowed a start curvature of 0 1/m, ...
    """
    for i in range(len(segments) - 1):
        a, b = segments[i], segments[i + 1]
        ka = float(a.curvature_q(np.array(a.q_end)))
        kb = float(b.curvature_q(np.array(b.q_start)))
        if abs(ka - kb) > G2_CURVATURE_TOL:
            raise InputError(
                f"{field}[{first + i + 1}]",
                f"a start curvature of {ka:.6g} 1/m, where {field}[{first + i}] ends (G2)",
                kb,
            )


def segment_route(
    x: float, y: float, heading: float, parts: Sequence, *, continuity: str = "G1", min_turn_radius=None, field=""
) -> list[Segment]:
    """The segments of an explicit route, each starting where the one before ends, tangent to it.

    Parameters
    ----------
    x, y : float
        Start point (m).
    heading : float
        Start heading (deg, counter-clockwise from +x).
    parts : sequence of mappings or objects
        Each with ``kind``: ``"line"`` (``length``), ``"arc"`` (``radius``, signed ``angle``
        in deg, positive left), ``"clothoid"`` (``length``, ``curvature_rate`` 1/m²,
        ``start_curvature`` 1/m, default the curvature where the route is) or ``"spiral"``
        (``pitch``, signed ``turns``, ``start_radius``, ``inward``).
    continuity : {"G1", "G2"}
        G1 holds by construction; ``"G2"`` also checks curvature at every joint.
    min_turn_radius : float, optional
        Refuse any segment whose curvature exceeds ``1/min_turn_radius``.
    field : str
        Prefix of the field names in errors (``"route"`` gives ``route.segments[3].radius``).

    Examples
    --------
    >>> segs = segment_route(0.0, 0.0, 90.0, [{"kind": "line", "length": 2.0}, {"kind": "arc", "radius": 1.0,
    ...                      "angle": -90.0}])
    >>> [type(g).__name__ for g in segs], segs[-1].end.round(12).tolist()
    (['LineSegment', 'CircularArc'], [1.0, 3.0])
    """
    pre = f"{field}." if field else ""
    p = (check_finite(f"{pre}start.x", x), check_finite(f"{pre}start.y", y))
    th = math.radians(check_finite(f"{pre}start.heading", heading))
    if isinstance(parts, str | bytes) or not hasattr(parts, "__len__") or not 1 <= len(parts) <= MAX_ROUTE_PARTS:
        raise InputError(f"{pre}segments", f"1 to {MAX_ROUTE_PARTS:,} segments", parts)
    segs: list[Segment] = []
    kappa = 0.0
    for i, spec in enumerate(parts):
        name = f"{pre}segments[{i}]"
        g = _segment_part(p, th, kappa, spec, name)
        if min_turn_radius is not None and _max_curvature(g) * min_turn_radius > 1.0 + 1e-12:
            allowed = f"a radius of curvature >= {pre}min_turn_radius = {min_turn_radius:g} m"
            raise InputError(name, allowed, f"radius {1.0 / _max_curvature(g):.6g} m")
        segs.append(g)
        e = g.end
        p = (float(e[0]), float(e[1]))
        th = _heading_of(g.end_tangent())
        kappa = float(g.curvature_q(np.array(g.q_end)))
    if continuity == "G2":
        check_g2(segs, f"{pre}segments")
    elif continuity != "G1":
        raise InputError(f"{pre}continuity", "G1 or G2", continuity)
    return segs


def _waypoints(waypoints, field: str, least: int) -> FloatArray:
    w = np.asarray(waypoints, dtype=float) if not isinstance(waypoints, str | bytes) else np.zeros(0)
    if w.ndim != 2 or w.shape[1] != 2 or not least <= w.shape[0] <= MAX_ROUTE_PARTS:
        raise InputError(field, f"{least} to {MAX_ROUTE_PARTS:,} points [x, y] (m)", waypoints)
    if not np.isfinite(w).all():
        raise InputError(field, "finite coordinates (m)", waypoints)
    legs = np.hypot(*np.diff(w, axis=0).T)
    if not legs.min() > 0:
        i = int(np.argmin(legs)) + 1
        raise InputError(f"{field}[{i}]", f"a point other than {field}[{i - 1}]", w[i].tolist())
    return w


def waypoint_headings(waypoints: ArrayLike, start_heading: float | None = None, field: str = "waypoints") -> FloatArray:
    """The biarc method's heading (rad) at every waypoint: the bisector of the legs in and out.

    The first waypoint's heading is ``start_heading`` (deg) if given, else the first
    leg's direction; the last waypoint's is the last leg's. A waypoint where the route
    turns straight back (legs in and out opposite) has no bisector and is refused.

    Examples
    --------
    >>> np.degrees(waypoint_headings([[0, 0], [10, 0], [10, 10]])).round(9).tolist()
    [0.0, 45.0, 90.0]
    """
    w = _waypoints(waypoints, field, 2)
    d = np.diff(w, axis=0)
    u = d / np.hypot(*d.T)[:, None]
    t = np.empty_like(w)
    t[0], t[-1] = u[0], u[-1]
    if len(w) > 2:
        b = u[:-1] + u[1:]
        n = np.hypot(*b.T)
        if not n.min() > 1e-9:
            i = int(np.argmin(n)) + 1
            raise InputError(f"{field}[{i}]", "a waypoint where the route does not turn straight back", w[i].tolist())
        t[1:-1] = b / n[:, None]
    out = np.arctan2(t[:, 1], t[:, 0])
    if start_heading is not None:
        out[0] = math.radians(check_finite("start.heading", start_heading))
    return out


def _arc_to(p, t, m) -> Segment | None:
    """The circular arc (or line) from ``p`` with unit tangent ``t`` to point ``m``; None when ``m`` is ``p``."""
    c = (m[0] - p[0], m[1] - p[1])
    c2 = c[0] * c[0] + c[1] * c[1]
    if c2 <= 1e-24:
        return None
    cross = t[0] * c[1] - t[1] * c[0]
    dot = t[0] * c[0] + t[1] * c[1]
    if abs(cross) <= 1e-13 * c2 and dot > 0:
        return LineSegment(tuple(p), tuple(m))
    k = 2.0 * cross / c2
    sweep = 2.0 * math.atan2(cross, dot)
    if abs(k) * math.sqrt(c2) < 1e-4:
        # Nearly straight: a circle's centre would lie ~R away and its points carry R·ε of rounding
        # (beyond the G1 tolerance at R ~ 1e7 m); the same arc as a clothoid of zero rate is
        # evaluated from its start point instead.
        return Clothoid(tuple(p), math.atan2(t[1], t[0]), k, 0.0, abs(sweep / k))
    center = (p[0] - t[1] / k, p[1] + t[0] / k)
    return CircularArc(center, 1.0 / abs(k), math.atan2(p[1] - center[1], p[0] - center[0]), sweep)


def biarc(p1, heading1: float, p2, heading2: float) -> list[Segment]:
    """The equal-tangent-length biarc from ``p1`` at ``heading1`` to ``p2`` at ``heading2`` (rad).

    Two circular arcs meeting tangentially at the midpoint of their tangent points
    (a line where the pair is aligned; one arc where that suffices).

    Examples
    --------
    A quarter turn left between (0, 0) heading east and (1, 1) heading north is one arc:

    >>> segs = biarc((0.0, 0.0), 0.0, (1.0, 1.0), np.pi / 2)
    >>> [round(g.radius, 12) for g in segs], segs[-1].end.round(12).tolist()
    ([1.0, 1.0], [1.0, 1.0])
    """
    t1 = (math.cos(heading1), math.sin(heading1))
    t2 = (math.cos(heading2), math.sin(heading2))
    v = (p2[0] - p1[0], p2[1] - p1[1])
    vv = v[0] * v[0] + v[1] * v[1]
    vt = v[0] * (t1[0] + t2[0]) + v[1] * (t1[1] + t2[1])
    denom = 2.0 * (1.0 - (t1[0] * t2[0] + t1[1] * t2[1]))
    if denom <= 1e-14:
        vt2 = v[0] * t2[0] + v[1] * t2[1]
        if abs(v[0] * t1[1] - v[1] * t1[0]) <= 1e-13 * vv and vt2 > 0:
            return [LineSegment(tuple(p1), tuple(p2))]
        if vt2 <= 0:
            raise InputError("waypoints", "a next waypoint ahead of one with the same heading", list(p2))
        d = vv / (4.0 * vt2)
    else:
        d = (-vt + math.sqrt(vt * vt + denom * vv)) / denom
    q1 = (p1[0] + d * t1[0], p1[1] + d * t1[1])
    q2 = (p2[0] - d * t2[0], p2[1] - d * t2[1])
    pm = (0.5 * (q1[0] + q2[0]), 0.5 * (q1[1] + q2[1]))
    out = []
    first = _arc_to(p1, t1, pm)
    p, t = p1, t1
    if first is not None:
        out.append(first)
        e, tt = first.end, first.end_tangent()
        p, t = (float(e[0]), float(e[1])), (float(tt[0]), float(tt[1]))
    second = _arc_to(p, t, p2)
    if second is not None:
        out.append(second)
    return out


def _fillet(p, heading, turn: float, radius: float, transition: float) -> list[Segment]:
    """A symmetric clothoid–arc–clothoid from ``p`` at ``heading`` turning by ``turn`` rad."""
    sg = 1.0 if turn > 0 else -1.0
    a = abs(turn)
    if a >= transition / radius:  # room for an arc of radius `radius` between the clothoids
        k, arc = 1.0 / radius, (a - transition / radius) * radius
    else:  # clothoids only, meeting at curvature a/transition < 1/radius
        k, arc = a / transition, 0.0
    parts = [Clothoid(tuple(p), heading, 0.0, sg * k / transition, transition)]
    if arc > 0:
        e = parts[-1].end
        parts.append(
            _segment_part(
                (float(e[0]), float(e[1])),
                parts[-1].end_heading,
                0.0,
                {"kind": "arc", "radius": 1.0 / k, "angle": math.degrees(sg * arc * k)},
                "arc",
            )
        )
    e = parts[-1].end
    h = _heading_of(parts[-1].end_tangent())
    parts.append(Clothoid((float(e[0]), float(e[1])), h, sg * k, -sg * k / transition, transition))
    return parts


def _tangent_length(turn: float, radius: float, transition: float) -> float:
    """Distance from a fillet's start to the corner of the two legs it joins (m)."""
    f = _fillet((0.0, 0.0), 0.0, abs(turn), radius, transition)
    e = f[-1].end
    return float(e[0] - e[1] / math.tan(abs(turn)))


def clothoid_corners(
    waypoints: ArrayLike, min_turn_radius: float, transition_length: float | None = None, field: str = "waypoints"
) -> list[Segment]:
    """The polyline through ``waypoints`` with every corner rounded by a clothoid–arc–clothoid fillet (G2).

    Parameters
    ----------
    waypoints : array_like, shape (n, 2)
        The polyline's corners (m), ``n >= 2``.
    min_turn_radius : float
        Radius of each fillet's arc (m): no point of the path is tighter.
    transition_length : float, optional
        Length of each clothoid (m); default ``min_turn_radius``.

    Examples
    --------
    >>> segs = clothoid_corners([[0, 0], [20, 0], [20, 20]], 5.0)
    >>> [type(g).__name__ for g in segs]
    ['LineSegment', 'Clothoid', 'CircularArc', 'Clothoid', 'LineSegment']
    >>> segs[-1].end.round(9).tolist(), round(1 / float(segs[2].curvature([0.0])[0]), 12)
    ([20.0, 20.0], 5.0)
    """
    w = _waypoints(waypoints, field, 2)
    R = check_length("min_turn_radius", min_turn_radius)
    Ls = R if transition_length is None else check_length("transition_length", transition_length)
    d = np.diff(w, axis=0)
    legs = np.hypot(*d.T)
    ang = np.arctan2(d[:, 1], d[:, 0])
    turns = np.angle(np.exp(1j * np.diff(ang)))  # signed, in (-π, π]
    back = np.zeros(len(w))  # tangent length at each waypoint
    for i, a in enumerate(turns, start=1):
        if abs(a) > math.pi - 1e-6:
            raise InputError(f"{field}[{i}]", "a corner turning by less than 180 deg", w[i].tolist())
        back[i] = 0.0 if abs(a) < 1e-12 else _tangent_length(a, R, Ls)
    for i, L in enumerate(legs):
        if back[i] + back[i + 1] > L * (1.0 + 1e-12):
            allowed = (
                f"a leg from {field}[{i}] of at least {back[i] + back[i + 1]:.6g} m (the fillets at "
                f"min_turn_radius {R:g} m and transition_length {Ls:g} m)"
            )
            raise InputError(f"{field}[{i + 1}]", allowed, f"a leg of {L:.6g} m")
    segs: list[Segment] = []
    p, h = (float(w[0, 0]), float(w[0, 1])), float(ang[0])
    for i, L in enumerate(legs):
        straight = L - back[i] - back[i + 1]
        if straight > 1e-9:
            q = (p[0] + straight * math.cos(h), p[1] + straight * math.sin(h))
            segs.append(LineSegment(p, q))
            p = q
        if i + 1 < len(legs) and back[i + 1] > 0:
            segs += _fillet(p, h, float(turns[i]), R, Ls)
            e = segs[-1].end
            p, h = (float(e[0]), float(e[1])), _heading_of(segs[-1].end_tangent())
    return segs


def _waypoint_route(route, pre: str) -> list[Segment]:
    method = _get(route, "method", "biarc")
    R = _get(route, "min_turn_radius")
    field = f"{pre}waypoints"
    start = _get(route, "start")
    w = _waypoints(_get(route, "waypoints"), field, 2)
    heading = None
    if start is not None:
        sx, sy = _get(start, "x", 0.0), _get(start, "y", 0.0)
        if (sx, sy) != (float(w[0, 0]), float(w[0, 1])):
            raise InputError(f"{pre}start", f"at {field}[0] (a waypoint route starts there)", [sx, sy])
        heading = _get(start, "heading")
    if method == "clothoid":
        if R is None:
            raise InputError(f"{pre}min_turn_radius", "a radius (m) for the fillets of method = clothoid", R)
        if heading is not None:
            first = math.degrees(math.atan2(w[1, 1] - w[0, 1], w[1, 0] - w[0, 0]))
            if abs((heading - first + 180.0) % 360.0 - 180.0) > 1e-9:
                raise InputError(f"{pre}start.heading", f"the first leg's direction, {first:.9g} deg", heading)
        try:
            return clothoid_corners(w, R, _get(route, "transition_length"), field)
        except InputError as e:
            if e.field in ("min_turn_radius", "transition_length"):
                raise InputError(f"{pre}{e.field}", e.allowed, e.value) from None
            raise
    if method != "biarc":
        raise InputError(f"{pre}method", "biarc or clothoid", method)
    th = waypoint_headings(w, heading, field)
    segs: list[Segment] = []
    p = (float(w[0, 0]), float(w[0, 1]))
    h = float(th[0])
    for i in range(len(w) - 1):
        try:
            pair = biarc(p, h, (float(w[i + 1, 0]), float(w[i + 1, 1])), float(th[i + 1]))
        except InputError as e:
            raise InputError(f"{field}[{i + 1}]", e.allowed, e.value) from None
        for g in pair:
            if R is not None and _max_curvature(g) * R > 1.0 + 1e-12:
                allowed = (
                    f"a waypoint the biarc from {field}[{i}] reaches with radius >= {pre}min_turn_radius = {R:g} m"
                )
                raise InputError(f"{field}[{i + 1}]", allowed, f"radius {1.0 / _max_curvature(g):.6g} m")
        segs += pair
        e, t = segs[-1].end, segs[-1].end_tangent()
        p, h = (float(e[0]), float(e[1])), _heading_of(t)
    return segs


def route_path(route, lead_in: float = 0.0) -> CompositePath:
    """The path of a route description, ``s = 0`` at its start; a straight lead-in of ``lead_in`` m before it.

    Parameters
    ----------
    route : RouteSpec or object or mapping with its fields
        ``segments`` (see :func:`segment_route`) with ``start`` (``x``, ``y`` m,
        ``heading`` deg) and ``continuity``; or ``waypoints`` with ``method``
        (``"biarc"`` or ``"clothoid"``), ``min_turn_radius`` (m), ``transition_length`` (m).
    lead_in : float, default 0
        Length (m) of a straight line along the start heading before the route (the
        formation's room behind a lead that starts the route); ``s`` runs from ``-lead_in``.

    Returns
    -------
    CompositePath
        A :class:`RoutePath` when every segment is a line, arc or clothoid (not with a spiral).

    Raises
    ------
    InputError
        Naming the route field at fault, ``route.segments[3].radius`` etc.

    Examples
    --------
    >>> route = {"start": {"x": 0.0, "y": 0.0, "heading": 0.0}, "segments": [{"kind": "line", "length": 10.0},
    ...          {"kind": "clothoid", "length": 5.0, "curvature_rate": 0.04}, {"kind": "arc", "radius": 5.0,
    ...          "angle": 45.0}]}
    >>> path = route_path(route, lead_in=3.0)
    >>> type(path).__name__, round(path.s_min, 9), round(path.s_max, 6), path.curvature([12.0, 16.0]).round(12).tolist()
    ('RoutePath', -3.0, 18.926991, [0.08, 0.2])
    """
    pre = "route."
    if _get(route, "waypoints") is not None:
        if _get(route, "segments") is not None:
            raise InputError("route", "either segments or waypoints, not both", "both")
        segs = _waypoint_route(route, pre)
    else:
        start = _get(route, "start") or {}
        segs = segment_route(
            _get(start, "x", 0.0),
            _get(start, "y", 0.0),
            _get(start, "heading", 0.0) or 0.0,
            _get(route, "segments"),
            continuity=_get(route, "continuity", "G1"),
            min_turn_radius=_get(route, "min_turn_radius"),
            field="route",
        )
    return with_leads(_build(segs, 0.0), lead_in, 0.0)


def with_leads(path: CompositePath, before: float, after: float = 0.0) -> CompositePath:
    """``path`` with straight lines of ``before`` m before its start and ``after`` m past its end, same ``s``.

    The lines continue the end tangents, so the joints are G1 (and G2 where the path's
    curvature is 0 at its ends); ``s`` then runs from ``path.s_min - before``.

    Examples
    --------
    >>> bend = route_path({"segments": [{"kind": "arc", "radius": 2.0, "angle": 90.0}]})
    >>> p = with_leads(bend, 1.0, 3.0)
    >>> round(p.s_min, 12), round(p.s_max, 6), p.point([p.s_max]).round(12).tolist()
    (-1.0, 6.141593, [[2.0, 5.0]])
    """
    if not isinstance(path, CompositePath):
        raise InputError("path", "a CompositePath", type(path).__name__)
    b, a = check_finite("lead_in", before), check_finite("lead_out", after)
    if b < 0 or a < 0:
        raise InputError("lead_in" if b < 0 else "lead_out", ">= 0 m", b if b < 0 else a)
    segs = list(path.segments)
    if b > 0:
        p0, t0 = segs[0].start, segs[0].start_tangent()
        back = (float(p0[0] - b * t0[0]), float(p0[1] - b * t0[1]))
        segs.insert(0, LineSegment(back, (float(p0[0]), float(p0[1]))))
    if a > 0:
        p1, t1 = segs[-1].end, segs[-1].end_tangent()
        segs.append(LineSegment((float(p1[0]), float(p1[1])), (float(p1[0] + a * t1[0]), float(p1[1] + a * t1[1]))))
    return _build(segs, path.s_min - b)


def _build(segs: list[Segment], s_start: float) -> CompositePath:
    if all(isinstance(g, LineSegment | CircularArc | Clothoid) for g in segs):
        return RoutePath(segs, s_start)
    return CompositePath(segs, s_start)
