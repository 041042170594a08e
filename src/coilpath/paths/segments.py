"""Path segments: the native parameter, the polar family (spirals, arcs, lines) and its formulas.

Every segment has a *native parameter* ``q`` in which it is cheap to evaluate (the
unrolled angle of a spiral, the arc length of an arc or a line, the curve parameter
of a Bézier). ``q`` increases in the direction of travel. The kinematics solver
works in ``q`` and converts to arc length ``s`` only at the end, because inverting
a spiral's arc length costs a Newton solve.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..checks import check_array, check_finite, check_positive
from ..errors import InputError, PathDomainError

__all__ = [
    "G1_ANGLE_TOL",
    "G1_POSITION_TOL",
    "LENGTH_RANGE",
    "STEP_BACK_F_MAX",
    "CircularArc",
    "FrameSegment",
    "LineSegment",
    "PolarSegment",
    "Segment",
    "check_length",
    "polar_curvature",
    "polar_frame",
    "polar_speed",
    "polar_step_back",
]

FloatArray = NDArray[np.float64]

#: Range of geometric lengths (pitches, radii, body sizes) the studies accept (m): beyond
#: it squares of lengths and curvatures leave the float range (1e-9 m to 1e9 m is a
#: nanometre to a million kilometres; every use of coilpath lies well inside).
LENGTH_RANGE = (1e-9, 1e9)


def check_length(field: str, value: float) -> float:
    """``value`` as a float if it is a length in :data:`LENGTH_RANGE` (m), else an :class:`InputError`.

    Examples
    --------
    >>> check_length("pitch", 0.55)
    0.55
    >>> check_length("pitch", 0.0)
    Traceback (most recent call last):
    ...
    coilpath.errors.InputError: pitch = 0.0 is out of range: allowed [1e-09, 1e+09] m
    """
    lo, hi = LENGTH_RANGE
    x = check_finite(field, value)
    if not lo <= x <= hi:
        raise InputError(field, f"[{lo:g}, {hi:g}] m", value)
    return x


#: ``L²κ²/24`` at ``Lκ = 2``: beyond it a chord ``L`` does not fit the circle of the local curvature.
STEP_BACK_F_MAX = 4.0 / 24.0

#: Joints closer than this (m) and tangents closer than this (rad) count as G1.
G1_POSITION_TOL = 1e-9
G1_ANGLE_TOL = 1e-9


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


class FrameSegment(Segment):
    """A segment evaluated through :meth:`frame_q`: points and derivatives are its columns."""

    @abstractmethod
    def frame_q(self, q: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """``(x, y, dx/dq, dy/dq)`` at native parameter ``q``."""

    def point_q(self, q: FloatArray) -> FloatArray:
        x, y, _, _ = self.frame_q(q)
        return np.stack((x, y), axis=-1)

    def deriv_q(self, q: FloatArray) -> FloatArray:
        _, _, dx, dy = self.frame_q(q)
        return np.stack((dx, dy), axis=-1)


@dataclass(frozen=True)
class PolarSegment(FrameSegment):
    """A segment of the family ``Γ(q) = C + (ρ0 + βq)(cos(ωq + a0), sin(ωq + a0))``.

    Spirals (``C = 0, ρ0 = 0``), circular arcs (``β = 0``) and lines (``ω = 0``) all
    belong to it, so a composite path of them is evaluated at mixed segments in one
    vectorised expression with per-point coefficients (no grouping by segment).
    Subclasses are frozen dataclasses of their own defining parameters; their
    ``__post_init__`` derives the parameter range, the length and :attr:`coef`
    ``= (Cx, Cy, ρ0, β, ω, a0)`` and sets them with :meth:`_derive`.
    """

    q_start: float = field(init=False, repr=False)
    q_end: float = field(init=False, repr=False)
    length: float = field(init=False, repr=False)
    coef: tuple[float, float, float, float, float, float] = field(init=False, repr=False)

    def _derive(self, q_start: float, q_end: float, length: float, coef: tuple) -> None:
        """Set the derived fields of a frozen segment (from its ``__post_init__``)."""
        for name, value in (("q_start", q_start), ("q_end", q_end), ("length", length), ("coef", coef)):
            object.__setattr__(self, name, value)

    def frame_q(self, q: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        return polar_frame(self.coef, np.asarray(q, dtype=float))

    def speed_q(self, q: FloatArray) -> FloatArray:
        return polar_speed(self.coef, np.asarray(q, dtype=float))

    def curvature_q(self, q: FloatArray) -> FloatArray:
        return polar_curvature(self.coef, np.asarray(q, dtype=float))


def polar_frame(coef, q):
    """``(x, y, dx/dq, dy/dq)`` of the polar family at ``q``; ``coef`` entries may be arrays.

    Examples
    --------
    A quarter circle of radius 2 about the origin (native parameter: arc length):

    >>> arc = CircularArc((0.0, 0.0), 2.0, 0.0, np.pi / 2)
    >>> [float(v) for v in polar_frame(arc.coef, 0.0)]
    [2.0, 0.0, 0.0, 1.0]
    """
    cx, cy, rho0, beta, omega, a0 = coef
    if type(rho0) is float and rho0 == 0.0 and cx == 0.0 and cy == 0.0:  # spirals: skip adding zeros
        if omega == -1.0 or omega == 1.0:  # a spiral in its polar angle: the same floats, 4 operations fewer
            # ω = ±1: ωq = ±q and ρω·s = ±(ρ·s) = ±y exactly (IEEE products are sign-symmetric),
            # and a − b is a + (−b), so each result is bit for bit the general expression's below.
            a = q + a0 if omega == 1.0 else a0 - q
            c, s = np.cos(a), np.sin(a)
            rho = beta * q
            x, y = rho * c, rho * s
            if omega == 1.0:
                return x, y, beta * c - y, beta * s + x
            return x, y, beta * c + y, beta * s - x
        a = omega * q + a0
        c, s = np.cos(a), np.sin(a)
        rho = beta * q
        x, y = rho * c, rho * s
    else:
        a = omega * q + a0
        c, s = np.cos(a), np.sin(a)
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

    Examples
    --------
    On a circle of radius 2, a 1 m chord spans ``4 asin(1/4) = 1.0107`` m of arc:

    >>> arc = CircularArc((0.0, 0.0), 2.0, 0.0, np.pi / 2)
    >>> round(float(polar_step_back(arc.coef, 0.0, 1.0)), 4)
    1.0104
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
    w = 1.0 + f
    # Every f within the bound (NaN: no; argmax finds the first NaN): np.where would take 1 + f throughout.
    if not (isinstance(f, np.ndarray) and f.ndim and f[f.argmax()] <= STEP_BACK_F_MAX):
        w = np.where(f <= STEP_BACK_F_MAX, w, 1.0)
    return L * w / np.sqrt(v2)


def polar_speed(coef, q):
    """``|dΓ/dq| = √(β² + ρ²ω²)`` of the polar family.

    Examples
    --------
    >>> float(polar_speed(CircularArc((0.0, 0.0), 2.0, 0.0, np.pi / 2).coef, 0.3))
    1.0
    """
    _, _, rho0, beta, omega, _ = coef
    rw = (rho0 + beta * q) * omega
    return np.sqrt(beta * beta + rw * rw)


def polar_curvature(coef, q):
    """Signed curvature ``ω(2β² + ρ²ω²)/(β² + ρ²ω²)^{3/2}`` of the polar family.

    Examples
    --------
    >>> float(polar_curvature(CircularArc((0.0, 0.0), 2.0, 0.0, -np.pi / 2).coef, 0.3))  # clockwise
    -0.5
    """
    _, _, rho0, beta, omega, _ = coef
    rw = (rho0 + beta * q) * omega
    b2 = beta * beta
    v2 = b2 + rw * rw
    return omega * (2.0 * b2 + rw * rw) / (v2 * np.sqrt(v2))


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

    Examples
    --------
    >>> arc = CircularArc((0.0, 0.0), 2.0, 0.0, np.pi / 2)
    >>> arc.length == np.pi, arc.point([0.0, np.pi]).round(12).tolist(), arc.curvature([1.0]).tolist()
    (True, [[2.0, 0.0], [0.0, 2.0]], [0.5])
    """

    center: tuple[float, float]
    radius: float
    start_angle: float
    sweep: float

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
        self._derive(0.0, length, length, (c[0], c[1], float(self.radius), 0.0, sigma / self.radius, a0))

    def u_of_q(self, q: FloatArray) -> FloatArray:
        return np.asarray(q, dtype=float)

    def q_of_u(self, u: FloatArray) -> FloatArray:
        return np.asarray(u, dtype=float)


@dataclass(frozen=True)
class LineSegment(PolarSegment):
    """Straight segment from ``start_point`` to ``end_point``. Native parameter: arc length.

    Examples
    --------
    >>> line = LineSegment((0.0, 0.0), (3.0, 4.0))
    >>> line.length, line.point([2.5]).round(12).tolist(), line.tangent([0.0]).round(12).tolist()
    (5.0, [[1.5, 2.0]], [[0.6, 0.8]])
    """

    start_point: tuple[float, float]
    end_point: tuple[float, float]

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
        self._derive(
            0.0, length, length, (p0[0], p0[1], 0.0, 1.0, 0.0, float(np.arctan2(p1[1] - p0[1], p1[0] - p0[0])))
        )

    def u_of_q(self, q: FloatArray) -> FloatArray:
        return np.asarray(q, dtype=float)

    def q_of_u(self, u: FloatArray) -> FloatArray:
        return np.asarray(u, dtype=float)
