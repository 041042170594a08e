"""Plane curves parametrised by arc length: spirals, arcs, lines and composite paths.

Every segment has a *native parameter* ``q`` in which it is cheap to evaluate (the
unrolled angle of a spiral, the arc length of an arc or a line, the curve parameter
of a Bézier). ``q`` increases in the direction of travel. The kinematics solver
works in ``q`` and converts to arc length ``s`` only at the end, because inverting
a spiral's arc length costs a Newton solve.

A :class:`CompositePath` joins segments with G1 continuity and is evaluated at
arrays of arc length ``s`` (metres), increasing in the direction of travel. Arc
lengths outside ``[s_min, s_max]`` raise :class:`~coilpath.errors.PathDomainError`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .checks import check_array, check_bool, check_finite, check_int, check_positive
from .errors import InputError, PathDomainError

__all__ = [
    "LENGTH_RANGE",
    "ArchimedeanSpiral",
    "CircularArc",
    "CompositePath",
    "LineSegment",
    "PolarSegment",
    "Segment",
    "check_length",
    "inward_spiral",
    "polar_frame",
    "spiral_arc_length",
    "spiral_arc_length_inverse",
    "spiral_resolution",
]

FloatArray = NDArray[np.float64]

#: Range of geometric lengths (pitches, radii, body sizes) the studies accept (m): beyond
#: it squares of lengths and curvatures leave the float range (1e-9 m to 1e9 m is a
#: nanometre to a million kilometres; every use of coilpath lies well inside).
LENGTH_RANGE = (1e-9, 1e9)


def check_length(field: str, value: float) -> float:
    """``value`` as a float if it is a length in :data:`LENGTH_RANGE` (m), else an :class:`InputError`."""
    lo, hi = LENGTH_RANGE
    x = check_finite(field, value)
    if not lo <= x <= hi:
        raise InputError(field, f"[{lo:g}, {hi:g}] m", value)
    return x


# L²κ²/24 at Lκ = 2: beyond it a chord L does not fit the circle of the local curvature.
_STEP_BACK_F_MAX = 4.0 / 24.0

# Joints closer than this (m) and tangents closer than this (rad) count as G1.
G1_POSITION_TOL = 1e-9
G1_ANGLE_TOL = 1e-9


def _arc_S(phi: FloatArray, b: float) -> FloatArray:
    # Unchecked S(φ) for the solver's hot paths (arguments already validated).
    return 0.5 * b * (phi * np.sqrt(1.0 + phi * phi) + np.arcsinh(phi))


def spiral_arc_length(phi: ArrayLike, b: float) -> FloatArray:
    """Arc length of ``r = b φ`` from the centre to unrolled angle ``φ``.

    Parameters
    ----------
    phi : array_like
        Unrolled angle(s) ``φ >= 0`` (rad), finite.
    b : float
        Spiral constant ``pitch / 2π`` (m/rad), > 0.

    Returns
    -------
    ndarray
        ``S(φ) = (b/2)(φ√(1+φ²) + asinh φ)`` in metres, same shape as ``phi``.

    Raises
    ------
    InputError
        A negative or non-finite angle, a bad ``b``, or an arc length beyond the float range.
    """
    b = check_positive("b", b, "m/rad")
    phi = check_array("phi", phi)
    if phi.size and phi.min() < 0:
        raise InputError("phi", ">= 0 rad (unrolled angle from the centre)", float(phi.min()))
    with np.errstate(over="ignore", invalid="ignore"):
        out = _arc_S(phi, b)
    if out.size and not np.isfinite(out).all():
        raise InputError("phi", f"an angle whose arc length is a finite number at b = {b:g} m/rad", float(phi.max()))
    return out


def spiral_arc_length_inverse(s: ArrayLike, b: float) -> FloatArray:
    """Invert :func:`spiral_arc_length`: the unrolled angle ``φ`` with ``S(φ) = s``.

    Newton's method from ``φ = √(2s/b)``, which lies right of the root because
    ``S(φ) >= bφ²/2``; ``S`` is increasing and convex, so the iteration decreases
    monotonically to the root (at most 60 steps).

    Parameters
    ----------
    s : array_like
        Arc length(s) from the centre, ``s >= 0`` (m), finite.
    b : float
        Spiral constant ``pitch / 2π`` (m/rad), > 0.

    Returns
    -------
    ndarray
        ``φ`` (rad), same shape as ``s``.
    """
    b = check_positive("b", b, "m/rad")
    s = check_array("s", s)
    if s.size and s.min() < 0:
        raise InputError("s", ">= 0 m (arc length from the centre)", float(s.min()))
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        finite = np.isfinite(np.sqrt(2.0 * s / b)).all()
    if s.size and not finite:
        raise InputError("s", f"an arc length whose angle is a finite number at b = {b:g} m/rad", float(s.max()))
    return _arc_S_inverse(s, b)


def _arc_S_inverse(s: FloatArray, b: float) -> FloatArray:
    # Unchecked inverse of S (arguments validated by the caller); s < 0 by rounding counts as 0.
    phi = np.sqrt(2.0 * np.maximum(s, 0.0) / b)
    for _ in range(60):
        root = np.sqrt(1.0 + phi * phi)
        step = (0.5 * b * (phi * root + np.arcsinh(phi)) - s) / (b * root)
        phi = phi - step
        if np.all(np.abs(step) <= 1e-15 * (1.0 + phi)):
            break
    return np.maximum(phi, 0.0)


def spiral_resolution(pitch: float, theta: float) -> float:
    """Float resolution (m) of positions on the spiral ``r = bθ`` near spiral angle ``θ``.

    The solver works in the unrolled angle and in arc length from the centre, so a
    position is known to about ``spacing(θ)·ds/dθ + spacing(S(θ)) + spacing(r)``:
    one unit in the last place of each (``np.spacing``) turned into metres.

    Parameters
    ----------
    pitch : float
        m, > 0.
    theta : float
        Spiral angle (rad), >= 0.

    Returns
    -------
    float
        m; ``inf`` where the numbers overflow.
    """
    b = check_positive("pitch", pitch, "m") / (2.0 * np.pi)
    th = abs(check_finite("theta", theta))
    with np.errstate(over="ignore", invalid="ignore"):
        speed = b * np.hypot(1.0, th)
        S = _arc_S(np.float64(th), b)
        res = np.spacing(th) * speed + np.spacing(S) + np.spacing(b * th)
    return float(res) if np.isfinite(res) else float("inf")


class Segment(ABC):
    """One smooth piece of a path.

    Subclasses define the native parameter ``q`` on ``[q_start, q_end]`` (increasing
    with travel), the point and its derivative in ``q``, and the conversion between
    ``q`` and the local arc length ``u`` in ``[0, length]``.
    """

    q_start: float
    q_end: float
    length: float

    @abstractmethod
    def point_q(self, q: FloatArray) -> FloatArray:
        """Points at native parameter ``q``; shape ``q.shape + (2,)`` (m)."""

    @abstractmethod
    def deriv_q(self, q: FloatArray) -> FloatArray:
        """Derivative ``dΓ/dq``; shape ``q.shape + (2,)``."""

    @abstractmethod
    def curvature_q(self, q: FloatArray) -> FloatArray:
        """Signed curvature (1/m, positive when turning left) at ``q``."""

    @abstractmethod
    def u_of_q(self, q: FloatArray) -> FloatArray:
        """Local arc length (m) from the segment start to ``q``."""

    @abstractmethod
    def q_of_u(self, u: FloatArray) -> FloatArray:
        """Native parameter at local arc length ``u`` (m)."""

    def speed_q(self, q: FloatArray) -> FloatArray:
        """``du/dq = |dΓ/dq|``."""
        return np.linalg.norm(self.deriv_q(q), axis=-1)

    def frame_q(self, q: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Point and derivative at ``q`` as four arrays ``(x, y, dx/dq, dy/dq)``.

        The hot loop of the follower solver calls this; segments override it to
        avoid stacking (…, 2) arrays.
        """
        p, d = self.point_q(q), self.deriv_q(q)
        return p[..., 0], p[..., 1], d[..., 0], d[..., 1]

    # Arc-length interface (local u in [0, length]).
    def _u(self, u: ArrayLike) -> FloatArray:
        """``u`` checked: finite local arc lengths in ``[0, length]`` (to rounding)."""
        u = check_array("u", u)
        eps = 1e-12 * (1.0 + self.length)
        if u.size and (u.min() < -eps or u.max() > self.length + eps):
            bad = u[(u < -eps) | (u > self.length + eps)].flat[0]
            raise PathDomainError(
                f"local arc length u = {float(bad):.9g} m is off the segment: allowed [0, {self.length:.6f}] m"
            )
        return np.clip(u, 0.0, self.length)

    def point(self, u: ArrayLike) -> FloatArray:
        """Points at local arc length ``u`` (m); shape ``u.shape + (2,)``."""
        return self.point_q(self.q_of_u(self._u(u)))

    def tangent(self, u: ArrayLike) -> FloatArray:
        """Unit tangents in the direction of travel at local arc length ``u``."""
        d = self.deriv_q(self.q_of_u(self._u(u)))
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    def curvature(self, u: ArrayLike) -> FloatArray:
        """Signed curvature (1/m) at local arc length ``u``."""
        return self.curvature_q(self.q_of_u(self._u(u)))

    @property
    def resolution(self) -> float:
        """Float resolution (m) of a position on the segment: one ulp of ``q`` and of the coordinates, in metres.

        Taken at both ends (the largest magnitudes of a monotone family).
        """
        q = np.array([self.q_start, self.q_end], dtype=float)
        p = self.point_q(q)
        res = np.spacing(np.abs(q)) * self.speed_q(q) + np.spacing(np.abs(p).max(axis=-1))
        return float(res.max())

    @property
    def start(self) -> FloatArray:
        """First point, shape (2,)."""
        return self.point_q(np.array(self.q_start))

    @property
    def end(self) -> FloatArray:
        """Last point, shape (2,)."""
        return self.point_q(np.array(self.q_end))

    def start_tangent(self) -> FloatArray:
        d = self.deriv_q(np.array(self.q_start))
        return d / np.linalg.norm(d)

    def end_tangent(self) -> FloatArray:
        d = self.deriv_q(np.array(self.q_end))
        return d / np.linalg.norm(d)


class PolarSegment(Segment):
    """A segment of the family ``Γ(q) = C + (ρ0 + βq)(cos(ωq + a0), sin(ωq + a0))``.

    Spirals (``C = 0, ρ0 = 0``), circular arcs (``β = 0``) and lines (``ω = 0``) all
    belong to it, so a composite path of them is evaluated at mixed segments in one
    vectorised expression with per-point coefficients (no grouping by segment).
    Subclasses set :attr:`coef` ``= (Cx, Cy, ρ0, β, ω, a0)``.
    """

    coef: tuple[float, float, float, float, float, float]

    def frame_q(self, q: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        return polar_frame(self.coef, np.asarray(q, dtype=float))

    def point_q(self, q: FloatArray) -> FloatArray:
        x, y, _, _ = self.frame_q(q)
        return np.stack((x, y), axis=-1)

    def deriv_q(self, q: FloatArray) -> FloatArray:
        _, _, dx, dy = self.frame_q(q)
        return np.stack((dx, dy), axis=-1)

    def speed_q(self, q: FloatArray) -> FloatArray:
        return polar_speed(self.coef, np.asarray(q, dtype=float))

    def curvature_q(self, q: FloatArray) -> FloatArray:
        return polar_curvature(self.coef, np.asarray(q, dtype=float))


def polar_frame(coef, q):
    """``(x, y, dx/dq, dy/dq)`` of the polar family at ``q``; ``coef`` entries may be arrays."""
    cx, cy, rho0, beta, omega, a0 = coef
    a = omega * q + a0
    c, s = np.cos(a), np.sin(a)
    if type(rho0) is float and rho0 == 0.0 and cx == 0.0 and cy == 0.0:  # spirals: skip adding zeros
        rho = beta * q
        x, y = rho * c, rho * s
    else:
        rho = rho0 + beta * q
        x, y = cx + rho * c, cy + rho * s
    rw = rho * omega
    return x, y, beta * c - rw * s, beta * s + rw * c


def polar_step_back(coef, q, L):
    """Native-parameter step back from ``q`` by the arc of a circular chord of length ``L``.

    The arc of a chord ``L`` on a circle of curvature κ is about ``L(1 + L²κ²/24)``;
    this uses the curvature at ``q`` and divides by ``ds/dq`` there. Where ``Lκ > 2``
    no chord of that circle is ``L`` long (the link is longer than the local
    diameter, near a spiral's centre) and the estimate means nothing: the step is
    then ``L`` of arc, which never passes the first root (a chord is never longer
    than its arc), and the solver steps on from there.
    """
    _, _, rho0, beta, omega, _ = coef
    if type(rho0) is float and rho0 == 0.0:
        rw = (beta * omega) * q
    else:
        rw = (rho0 + beta * q) * omega
    rw2 = rw * rw
    b2 = beta * beta
    v2 = b2 + rw2
    num = 2.0 * b2 + rw2
    f = (L * L / 24.0) * (omega * omega) * (num * num) / (v2 * v2 * v2)  # L²κ²/24
    return L * np.where(f <= _STEP_BACK_F_MAX, 1.0 + f, 1.0) / np.sqrt(v2)


def polar_speed(coef, q):
    """``|dΓ/dq| = √(β² + ρ²ω²)`` of the polar family."""
    _, _, rho0, beta, omega, _ = coef
    rw = (rho0 + beta * q) * omega
    return np.sqrt(beta * beta + rw * rw)


def polar_curvature(coef, q):
    """Signed curvature ``ω(2β² + ρ²ω²)/(β² + ρ²ω²)^{3/2}`` of the polar family."""
    _, _, rho0, beta, omega, _ = coef
    rw = (rho0 + beta * q) * omega
    b2 = beta * beta
    v2 = b2 + rw * rw
    return omega * (2.0 * b2 + rw * rw) / (v2 * np.sqrt(v2))


@dataclass(frozen=True)
class ArchimedeanSpiral(PolarSegment):
    """Piece of the Archimedean spiral ``r = r0 + bθ`` with ``b = pitch/2π``.

    The point at spiral angle ``θ`` is ``r(θ)(cos α, sin α)`` with polar angle
    ``α = rotation ± θ``, the sign chosen so that the curve turns clockwise or
    counter-clockwise as it is travelled from ``theta_start`` to ``theta_end``.
    Travel is inward when ``theta_end < theta_start``.

    Parameters
    ----------
    pitch : float
        Distance between successive turns (m), > 0.
    theta_start, theta_end : float
        Spiral angle where travel starts and ends (rad); ``r`` must be >= 0 on the range.
    r0 : float, default 0
        Radius at ``θ = 0`` (m).
    clockwise : bool, default True
        Rotation sense during travel.
    rotation : float, default 0
        Rotation of the whole spiral about the origin (rad).

    Notes
    -----
    Native parameter: ``q = ±φ`` with the unrolled angle ``φ = θ + r0/b`` (``r = bφ``),
    the sign making ``q`` increase with travel. Arc length uses the closed form
    :func:`spiral_arc_length`.
    """

    pitch: float
    theta_start: float
    theta_end: float
    r0: float = 0.0
    clockwise: bool = True
    rotation: float = 0.0
    b: float = field(init=False, repr=False)
    _d: float = field(init=False, repr=False)  # +1 outward, -1 inward
    q_start: float = field(init=False, repr=False)
    q_end: float = field(init=False, repr=False)
    length: float = field(init=False, repr=False)
    coef: tuple = field(init=False, repr=False)
    _S_start: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        check_positive("pitch", self.pitch, "m")
        ts = check_finite("theta_start", self.theta_start)
        te = check_finite("theta_end", self.theta_end)
        check_finite("r0", self.r0)
        check_finite("rotation", self.rotation)
        check_bool("clockwise", self.clockwise)
        if ts == te:
            raise InputError("theta_end", "!= theta_start (a spiral piece of zero length)", te)
        b = self.pitch / (2.0 * np.pi)
        phi0 = self.r0 / b
        for name, th in (("theta_start", ts), ("theta_end", te)):
            if th + phi0 < 0:
                raise InputError(name, f">= {-phi0:g} rad (radius r0 + bθ must be >= 0)", th)
        d = 1.0 if te > ts else -1.0
        m = -d if self.clockwise else d  # polar angle = rotation + m θ
        set_ = object.__setattr__
        set_(self, "b", b)
        set_(self, "_d", d)
        set_(self, "q_start", d * (ts + phi0))
        set_(self, "q_end", d * (te + phi0))
        # r = bφ = (b d) q and α = (d m) q + rotation − m φ0.
        set_(self, "coef", (0.0, 0.0, 0.0, b * d, d * m, self.rotation - m * phi0))
        with np.errstate(over="ignore", invalid="ignore"):
            S_start = float(_arc_S(np.asarray(ts + phi0, dtype=float), b))
            S_end = float(_arc_S(np.asarray(te + phi0, dtype=float), b))
        for name, th, S in (("theta_start", ts, S_start), ("theta_end", te, S_end)):
            if not np.isfinite(S):
                raise InputError(
                    name, f"an angle whose arc length from the centre is finite at pitch {self.pitch:g} m", th
                )
        set_(self, "_S_start", S_start)
        set_(self, "length", abs(S_end - S_start))

    def speed_q(self, q: FloatArray) -> FloatArray:
        q = np.asarray(q, dtype=float)
        return self.b * np.sqrt(1.0 + q * q)

    def u_of_q(self, q: FloatArray) -> FloatArray:
        phi = self._d * np.asarray(q, dtype=float)
        return self._d * (_arc_S(phi, self.b) - self._S_start)

    def q_of_u(self, u: FloatArray) -> FloatArray:
        target = self._S_start + self._d * np.asarray(u, dtype=float)
        return self._d * _arc_S_inverse(target, self.b)

    @property
    def resolution(self) -> float:
        # Local arc lengths are differences of S(φ) from the centre: add one ulp of those.
        S_end = self._S_start + self._d * self.length
        return super().resolution + float(np.spacing(max(abs(self._S_start), abs(S_end))))

    def theta_of_q(self, q: ArrayLike) -> FloatArray:
        """Spiral angle θ (rad) at native parameter ``q``."""
        return self._d * np.asarray(q, dtype=float) - self.r0 / self.b

    def q_of_theta(self, theta: ArrayLike) -> FloatArray:
        """Native parameter at spiral angle θ (rad)."""
        return self._d * (np.asarray(theta, dtype=float) + self.r0 / self.b)


def _pair(field: str, value: object) -> tuple[float, float]:
    """A point ``(x, y)`` of two finite numbers."""
    if isinstance(value, str | bytes) or not hasattr(value, "__len__") or len(value) != 2:
        raise InputError(field, "a point (x, y) of two finite numbers (m)", value)
    return check_finite(f"{field}.x", value[0]), check_finite(f"{field}.y", value[1])


@dataclass(frozen=True)
class CircularArc(PolarSegment):
    """Circular arc about ``center`` of ``radius``, from polar angle ``start_angle``
    through the signed ``sweep`` (rad, positive counter-clockwise).

    Native parameter: local arc length.
    """

    center: tuple[float, float]
    radius: float
    start_angle: float
    sweep: float
    q_start: float = field(init=False, repr=False, default=0.0)
    q_end: float = field(init=False, repr=False)
    length: float = field(init=False, repr=False)
    coef: tuple = field(init=False, repr=False)

    def __post_init__(self) -> None:
        check_positive("radius", self.radius, "m")
        a0 = check_finite("start_angle", self.start_angle)
        if check_finite("sweep", self.sweep) == 0:
            raise InputError("sweep", "!= 0 rad", self.sweep)
        c = _pair("center", self.center)
        object.__setattr__(self, "center", c)
        length = self.radius * abs(self.sweep)
        if not np.isfinite(length):
            raise InputError("sweep", f"an arc of finite length at radius {self.radius:g} m", self.sweep)
        sigma = 1.0 if self.sweep > 0 else -1.0
        object.__setattr__(self, "q_end", length)
        object.__setattr__(self, "length", length)
        object.__setattr__(self, "coef", (c[0], c[1], float(self.radius), 0.0, sigma / self.radius, a0))

    def u_of_q(self, q: FloatArray) -> FloatArray:
        return np.asarray(q, dtype=float)

    def q_of_u(self, u: FloatArray) -> FloatArray:
        return np.asarray(u, dtype=float)


@dataclass(frozen=True)
class LineSegment(PolarSegment):
    """Straight segment from ``start_point`` to ``end_point``. Native parameter: arc length."""

    start_point: tuple[float, float]
    end_point: tuple[float, float]
    q_start: float = field(init=False, repr=False, default=0.0)
    q_end: float = field(init=False, repr=False)
    length: float = field(init=False, repr=False)
    coef: tuple = field(init=False, repr=False)

    def __post_init__(self) -> None:
        p0 = _pair("start_point", self.start_point)
        p1 = _pair("end_point", self.end_point)
        with np.errstate(over="ignore"):
            length = float(np.hypot(p1[0] - p0[0], p1[1] - p0[1]))
        if not np.isfinite(length):
            raise InputError("end_point", "a point at a finite distance from start_point", p1)
        if length == 0:
            raise InputError("end_point", "!= start_point (a line of zero length)", p1)
        set_ = object.__setattr__
        set_(self, "start_point", p0)
        set_(self, "end_point", p1)
        set_(self, "q_end", length)
        set_(self, "length", length)
        set_(self, "coef", (p0[0], p0[1], 0.0, 1.0, 0.0, float(np.arctan2(p1[1] - p0[1], p1[0] - p0[0]))))

    def u_of_q(self, q: FloatArray) -> FloatArray:
        return np.asarray(q, dtype=float)

    def q_of_u(self, u: FloatArray) -> FloatArray:
        return np.asarray(u, dtype=float)


@dataclass(frozen=True)
class SegmentTable:
    """The per-segment numbers of a :class:`CompositePath` that solvers work with, one row a segment.

    The public view the follower solvers (the vectorised one in
    :mod:`coilpath.kinematics` and the compiled one in ``coilpath._chain_kernel``)
    read instead of the path's internals. The arrays are read-only.

    Attributes
    ----------
    q_start, q_end : ndarray, shape (n_segments,)
        Native-parameter range of each segment (``q`` increases with travel).
    q_scale : float
        ``1 + max |q|`` over the path: the scale of relative convergence tests in ``q``.
    coef : ndarray, shape (n_segments, 6), or None
        Polar coefficients ``(Cx, Cy, ρ0, β, ω, a0)`` of each segment (see
        :class:`PolarSegment`) when every segment is polar; ``None`` otherwise.

    Examples
    --------
    >>> path = CompositePath([LineSegment((0.0, 0.0), (3.0, 0.0)), LineSegment((3.0, 0.0), (5.0, 0.0))])
    >>> t = path.table
    >>> t.q_start.tolist(), t.q_end.tolist(), t.q_scale, t.polar
    ([0.0, 0.0], [3.0, 2.0], 4.0, True)
    >>> t.coef[1].tolist()
    [3.0, 0.0, 0.0, 1.0, 0.0, 0.0]
    """

    q_start: FloatArray
    q_end: FloatArray
    q_scale: float
    coef: FloatArray | None

    @property
    def polar(self) -> bool:
        """Every segment is of the polar family (the compiled kernel handles these)."""
        return self.coef is not None


class CompositePath:
    """Segments joined end to start with G1 continuity, parametrised by arc length.

    Parameters
    ----------
    segments : sequence of Segment
        In travel order. Each joint must match in position (within 1e-9 m) and
        tangent direction (within 1e-9 rad).
    s_start : float, default 0
        Arc-length coordinate of the first point (m), so that ``s = 0`` can be put
        anywhere, e.g. at the lead's start or at the entry of a turn.

    Attributes
    ----------
    segments : tuple of Segment
    table : SegmentTable
        The per-segment native-parameter ranges and polar coefficients the solvers read.
    q_scale : float
        ``table.q_scale``.

    Raises
    ------
    InputError
        If there are no segments or a joint is not G1.

    Examples
    --------
    >>> path = CompositePath([LineSegment((0.0, 0.0), (3.0, 0.0)), CircularArc((3.0, 1.0), 1.0, -np.pi / 2, np.pi)])
    >>> round(path.length, 6), path.joints.tolist()
    (6.141593, [3.0])
    >>> path.point([1.0, 3.0]).tolist()
    [[1.0, 0.0], [3.0, 0.0]]
    """

    def __init__(self, segments: Sequence[Segment], s_start: float = 0.0) -> None:
        if isinstance(segments, Segment) or not hasattr(segments, "__iter__"):
            raise InputError("segments", "a sequence of segments", segments)
        segments = tuple(segments)
        if not segments:
            raise InputError("segments", "at least one segment", segments)
        for i, seg in enumerate(segments):
            if not isinstance(seg, Segment):
                raise InputError(f"segments[{i}]", "a Segment (ArchimedeanSpiral, CircularArc, LineSegment, …)", seg)
        s_start = check_finite("s_start", s_start)
        for i in range(len(segments) - 1):
            a, b = segments[i], segments[i + 1]
            gap = float(np.linalg.norm(a.end - b.start))
            if gap > G1_POSITION_TOL:
                raise InputError(f"segments[{i + 1}]", f"to start where segments[{i}] ends (gap {gap:.3g} m)", b)
            ta, tb = a.end_tangent(), b.start_tangent()
            angle = float(np.arctan2(ta[0] * tb[1] - ta[1] * tb[0], ta @ tb))
            if abs(angle) > G1_ANGLE_TOL:
                raise InputError(
                    f"segments[{i + 1}]", f"tangent to segments[{i}] at the joint (angle {angle:.3g} rad)", b
                )
        self.segments = segments
        lengths = np.array([seg.length for seg in segments])
        self._offsets = s_start + np.concatenate(([0.0], np.cumsum(lengths)))
        if not np.isfinite(self._offsets[-1]):
            raise InputError("segments", "segments of finite total length", float(self._offsets[-1]))
        q_start = np.array([seg.q_start for seg in segments])
        q_end = np.array([seg.q_end for seg in segments])
        polar = all(isinstance(seg, PolarSegment) for seg in segments)
        coef = np.array([seg.coef for seg in segments]) if polar else None
        for a in (q_start, q_end, coef):
            if a is not None:
                a.setflags(write=False)  # shared with the public table, which is frozen
        self._q_start, self._q_end, self._coef = q_start, q_end, coef
        # Scale of |q| over the path, for relative convergence tests.
        self.q_scale = 1.0 + float(max(np.abs(q_start).max(), np.abs(q_end).max()))
        self.table = SegmentTable(q_start, q_end, self.q_scale, coef)

    @cached_property
    def resolution(self) -> float:
        """Float resolution (m) of a position on the path: the worst segment's, plus one ulp of ``s`` there.

        Compare it with the shortest link: a chain is only placed where it is at most
        :data:`coilpath.kinematics.RESOLUTION_FRACTION` of it.
        """
        ends = float(np.abs(self._offsets).max())
        return max(seg.resolution for seg in self.segments) + float(np.spacing(ends))

    @property
    def s_min(self) -> float:
        """First arc-length coordinate (m)."""
        return float(self._offsets[0])

    @property
    def s_max(self) -> float:
        """Last arc-length coordinate (m)."""
        return float(self._offsets[-1])

    @property
    def length(self) -> float:
        return self.s_max - self.s_min

    @property
    def joints(self) -> FloatArray:
        """Arc-length coordinates of the joints between segments, shape (n_segments - 1,)."""
        return self._offsets[1:-1].copy()

    def _check_domain(self, s: ArrayLike) -> FloatArray:
        s = check_array("s", s, finite=False)  # non-finite values are reported as off the path below
        eps = 1e-12 * (1.0 + abs(self.s_min) + abs(self.s_max))
        if s.size and (not np.all(np.isfinite(s)) or s.min() < self.s_min - eps or s.max() > self.s_max + eps):
            bad = s[~np.isfinite(s) | (s < self.s_min - eps) | (s > self.s_max + eps)]
            raise PathDomainError(
                f"arc length s = {float(bad.flat[0]):.9g} m is off the path: "
                f"allowed [{self.s_min:.6f}, {self.s_max:.6f}] m"
            )
        return np.clip(s, self.s_min, self.s_max)

    def locate(self, s: ArrayLike) -> tuple[NDArray[np.intp], FloatArray]:
        """Segment index and native parameter at arc length ``s``.

        Returns
        -------
        seg : ndarray of int, shape of ``s``
        q : ndarray of float, shape of ``s``
        """
        s = self._check_domain(s)
        seg = np.clip(np.searchsorted(self._offsets, s, side="right") - 1, 0, len(self.segments) - 1)
        if len(self.segments) == 1:
            return seg, self.segments[0].q_of_u(s - self._offsets[0])
        q = np.empty_like(s)
        for j in np.unique(seg):
            m = seg == j
            q[m] = self.segments[j].q_of_u(s[m] - self._offsets[j])
        return seg, q

    def arc_length(self, seg: NDArray[np.intp], q: FloatArray) -> FloatArray:
        """Arc-length coordinate (m) of native parameters ``q`` on segments ``seg``."""
        return self._per_segment(seg, q, lambda g, qq, j: g.u_of_q(qq) + self._offsets[j], ())

    def _per_segment(self, seg, q, fn, tail):
        q = np.asarray(q, dtype=float)
        if len(self.segments) == 1:
            return fn(self.segments[0], q, 0)
        out = np.empty(q.shape + tail)
        for j in np.unique(seg):
            m = seg == j
            out[m] = fn(self.segments[j], q[m], j)
        return out

    def coef_at(self, seg: NDArray[np.intp]) -> tuple:
        """Polar coefficients ``(Cx, Cy, ρ0, β, ω, a0)`` of segments ``seg``, one array each (floats for one segment).

        The form :func:`polar_frame` and the other polar functions take. Only for
        paths of polar segments (``path.table.polar``).

        Examples
        --------
        >>> path = CompositePath([LineSegment((0.0, 0.0), (0.0, 2.0))])
        >>> path.coef_at(0)
        (0.0, 0.0, 0.0, 1.0, 0.0, 1.5707963267948966)
        """
        if self._coef is None:
            raise InputError("path", "a path of polar segments (spirals, arcs, lines)", self)
        if len(self.segments) == 1:
            return self.segments[0].coef
        c = self._coef[seg]
        return tuple(c[..., i] for i in range(6))

    def frame_q(self, seg: NDArray[np.intp], q: FloatArray) -> tuple[FloatArray, ...]:
        """``(x, y, dx/dq, dy/dq)`` at native parameters ``q`` on segments ``seg``.

        One vectorised expression when every segment is a :class:`PolarSegment`.
        """
        q = np.asarray(q, dtype=float)
        if self._coef is not None:
            return polar_frame(self.coef_at(seg), q)
        f = self._per_segment(seg, q, lambda g, qq, j: np.stack(g.frame_q(qq), axis=-1), (4,))
        return f[..., 0], f[..., 1], f[..., 2], f[..., 3]

    def point_q(self, seg: NDArray[np.intp], q: FloatArray) -> FloatArray:
        """Points (m) at native parameters ``q`` on segments ``seg``; shape ``q.shape + (2,)``."""
        x, y, _, _ = self.frame_q(seg, q)
        return np.stack((x, y), axis=-1)

    def deriv_q(self, seg: NDArray[np.intp], q: FloatArray) -> FloatArray:
        """``dΓ/dq`` at native parameters ``q`` on segments ``seg``; shape ``q.shape + (2,)``."""
        _, _, dx, dy = self.frame_q(seg, q)
        return np.stack((dx, dy), axis=-1)

    def speed_q(self, seg: NDArray[np.intp], q: FloatArray) -> FloatArray:
        """``ds/dq`` at native parameters ``q`` on segments ``seg``."""
        if self._coef is not None:
            return polar_speed(self.coef_at(seg), np.asarray(q, dtype=float))
        return self._per_segment(seg, q, lambda g, qq, j: g.speed_q(qq), ())

    def step_back_q(self, seg: NDArray[np.intp], q: FloatArray, L: float) -> FloatArray:
        """Estimated native-parameter distance back to a chord of length ``L`` (see :func:`polar_step_back`)."""
        if self._coef is not None:
            return polar_step_back(self.coef_at(seg), np.asarray(q, dtype=float), L)
        kappa = self.curvature_q(seg, q)
        f = (L * L / 24.0) * kappa * kappa
        return L * np.where(f <= _STEP_BACK_F_MAX, 1.0 + f, 1.0) / self.speed_q(seg, q)

    def curvature_q(self, seg: NDArray[np.intp], q: FloatArray) -> FloatArray:
        """Signed curvature (1/m) at native parameters ``q`` on segments ``seg``."""
        if self._coef is not None:
            return polar_curvature(self.coef_at(seg), np.asarray(q, dtype=float))
        return self._per_segment(seg, q, lambda g, qq, j: g.curvature_q(qq), ())

    def point(self, s: ArrayLike) -> FloatArray:
        """Points (m) at arc length ``s``; shape ``s.shape + (2,)``."""
        return self.point_q(*self.locate(s))

    def tangent(self, s: ArrayLike) -> FloatArray:
        """Unit tangents in the direction of travel at arc length ``s``; shape ``s.shape + (2,)``."""
        d = self.deriv_q(*self.locate(s))
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    def curvature(self, s: ArrayLike) -> FloatArray:
        """Signed curvature (1/m, positive turning left) at arc length ``s``."""
        return self.curvature_q(*self.locate(s))

    def sample(self, n: int = 2000) -> FloatArray:
        """``n`` points evenly spaced in arc length over the whole path, shape (n, 2); ``n >= 2``."""
        from .budget import Cost, require

        n = check_int("n", n, 2)
        require(Cost(bytes=64.0 * n, seconds=2e-7 * n, what=f"{n} path samples"), "n")
        return self.point(np.linspace(self.s_min, self.s_max, n))


def inward_spiral(
    pitch: float,
    theta_lead: float,
    trail: float,
    *,
    r0: float = 0.0,
    clockwise: bool = True,
    theta_end: float | None = None,
) -> CompositePath:
    """An inward spiral path with ``s = 0`` at spiral angle ``theta_lead``.

    The path starts ``trail`` metres of arc behind the lead's start (so a formation
    whose links add up to at most ``trail`` fits behind it) and runs in to
    ``theta_end`` (default: the centre, ``r = 0``).

    Parameters
    ----------
    pitch : float
        Spiral pitch (m), > 0.
    theta_lead : float
        Spiral angle of the lead at ``s = 0`` (rad), e.g. ``32π`` for the 16th turn.
    trail : float
        Arc length (m) the path must extend behind ``s = 0``, >= 0.
    r0 : float, default 0
        Radius at θ = 0 (m).
    clockwise : bool, default True
        Rotation sense while coiling in.
    theta_end : float, optional
        Where the path ends (rad), < ``theta_lead``.

    Returns
    -------
    CompositePath
        One :class:`ArchimedeanSpiral` segment; ``s`` increases inward.
    """
    pitch = check_positive("pitch", pitch, "m")
    theta_lead = check_finite("theta_lead", theta_lead)
    trail = check_finite("trail", trail)
    r0 = check_finite("r0", r0)
    check_bool("clockwise", clockwise)
    if trail < 0:
        raise InputError("trail", ">= 0 m", trail)
    b = pitch / (2.0 * np.pi)
    phi0 = r0 / b
    if not np.isfinite(phi0):
        raise InputError("r0", f"a radius at θ = 0 that is a finite number of turns at pitch {pitch:g} m", r0)
    if theta_lead + phi0 <= 0:
        raise InputError("theta_lead", f"> {-phi0:g} rad (the lead must start off the spiral centre)", theta_lead)
    theta_end = -phi0 if theta_end is None else check_finite("theta_end", theta_end)
    if theta_end >= theta_lead:
        raise InputError("theta_end", f"< theta_lead = {theta_lead:g} rad", theta_end)
    with np.errstate(over="ignore", invalid="ignore"):
        S_lead = float(_arc_S(np.asarray(theta_lead + phi0, dtype=float), b))
    if not np.isfinite(S_lead):
        raise InputError(
            "theta_lead", f"an angle whose arc length from the centre is finite at pitch {pitch:g} m", theta_lead
        )
    # 1 m of slack so a lead at s = 0 never sits on the path's first point.
    try:
        phi_far = float(spiral_arc_length_inverse(S_lead + trail + 1.0, b))
    except InputError:  # the far end's angle is beyond the float range
        raise InputError("trail", "an arc length behind the lead whose spiral angle is finite (m)", trail) from None
    seg = ArchimedeanSpiral(pitch, phi_far - phi0, theta_end, r0=r0, clockwise=clockwise)
    return CompositePath([seg], s_start=-(float(spiral_arc_length(phi_far, b)) - S_lead))
