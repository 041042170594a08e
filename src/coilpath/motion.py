"""Lead motion and the exact derivatives of the speed ratios.

Every handle moves on the path at ``v_k = r_k(s) v``: the speed ratio ``r_k`` depends
only on the lead's arc position ``s`` (:mod:`coilpath.kinematics`). Along a link of
chord ``d = Γ_k − Γ_{k+1}`` the ratio step is ``ρ_k = (T_k·d)/(T_{k+1}·d)``; as the
lead moves by ``ds``, handle ``j`` moves by ``r_j ds`` along its tangent, and its
tangent turns by ``κ_j r_j ds`` (``κ`` the signed path curvature there), so

    d(T_k·d)/ds     = κ_k r_k (T_k × d) + r_k − r_{k+1} (T_k·T_{k+1}),
    d(T_{k+1}·d)/ds = κ_{k+1} r_{k+1} (T_{k+1} × d) + r_k (T_k·T_{k+1}) − r_{k+1},

and ``r_{k+1}'/r_{k+1} = Σ_{j ≤ k} [d(T_j·d_j)/ds / (T_j·d_j) − d(T_{j+1}·d_j)/ds / (T_{j+1}·d_j)]``
(the logarithmic derivative of a product, one cumulative sum over the handles). For a
lead at speed ``v`` and acceleration ``a`` the handle's tangential acceleration is
``r_k' v² + r_k a``, its lateral acceleration ``κ_k (r_k v)²``, and body ``k`` (from
handle ``k`` to ``k + 1``) turns at the yaw rate ``v (d × d')/|d|²`` with
``d' = r_k T_k − r_{k+1} T_{k+1}``.

:class:`LeadSchedule` is a lead motion of piecewise-constant acceleration: speeds at
knots of arc position with ``v²`` linear in ``s`` between them (the form of a
time-optimal path parametrisation), built from speeds along the path (``v(s)``) or
from positions over time (``s(t)``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .checks import check_array, check_finite
from .errors import InputError
from .paths import CompositePath

__all__ = ["LeadSchedule", "SpeedRatios", "ratio_derivatives"]

FloatArray = NDArray[np.float64]


def _cross(ax, ay, bx, by):
    return ax * by - ay * bx


@dataclass(frozen=True)
class SpeedRatios:
    """Speed ratios of every handle and their exact derivatives along the lead's path.

    Attributes
    ----------
    ratio : ndarray, shape (T, H)
        ``r_k = v_k / v_lead``.
    slope : ndarray, shape (T, H)
        ``r_k' = dr_k/ds`` with ``s`` the lead's arc position (1/m).
    curvature : ndarray, shape (T, H)
        Signed path curvature at each handle (1/m, positive turning left).
    turn : ndarray, shape (T, H − 1)
        ``dφ_k/ds``: how fast body ``k`` (handles ``k``, ``k + 1``) turns per metre of lead travel (rad/m).

    Examples
    --------
    On a straight line nothing changes:

    >>> from coilpath.paths import LineSegment
    >>> path = CompositePath([LineSegment((0.0, 0.0), (10.0, 0.0))])
    >>> xy = np.array([[[5.0, 0.0], [3.0, 0.0]]])
    >>> tan = np.array([[[1.0, 0.0], [1.0, 0.0]]])
    >>> r = ratio_derivatives(path, xy, tan, np.array([[5.0, 3.0]]), np.ones((1, 2)))
    >>> r.slope.tolist(), r.tangential(2.0, 0.5).tolist(), r.lateral(2.0).tolist()
    ([[0.0, 0.0]], [[0.5, 0.5]], [[0.0, 0.0]])
    """

    ratio: FloatArray
    slope: FloatArray
    curvature: FloatArray
    turn: FloatArray

    def tangential(self, v: ArrayLike, a: ArrayLike) -> FloatArray:
        """Tangential accelerations ``r' v² + r a`` (m/s², (T, H)) at lead speeds ``v``, accelerations ``a``."""
        v, a = _column(v), _column(a)
        return self.slope * (v * v) + self.ratio * a

    def lateral(self, v: ArrayLike) -> FloatArray:
        """Lateral accelerations ``κ (r v)²`` (m/s², (T, H), positive to the left) for lead speeds ``v``."""
        rv = self.ratio * _column(v)
        return self.curvature * rv * rv

    def yaw_rate(self, v: ArrayLike) -> FloatArray:
        """Yaw rate of every body (rad/s, (T, H − 1), positive counter-clockwise) for lead speeds ``v``."""
        return self.turn * _column(v)


def _column(v: ArrayLike) -> FloatArray | float:
    v = np.asarray(v, dtype=float)
    return v.reshape(-1, 1) if v.ndim else float(v)


def _curvature(path: CompositePath, xy: FloatArray, s: FloatArray, segment: NDArray[np.intp] | None) -> FloatArray:
    """Signed curvature at the handles: from the polar coefficients of their segments and their radius when
    the path is polar (no arc-length inversion: the curvature of the polar family depends on ``ρ²`` only)."""
    if segment is None or not path.table.polar:
        return path.curvature(s)
    c = path.table.coef[segment]
    ex, ey = xy[..., 0] - c[..., 0], xy[..., 1] - c[..., 1]
    beta, omega = c[..., 3], c[..., 4]
    rw2 = (ex * ex + ey * ey) * omega * omega
    b2 = beta * beta
    v2 = b2 + rw2
    return omega * (2.0 * b2 + rw2) / (v2 * np.sqrt(v2))


def ratio_derivatives(
    path: CompositePath,
    xy: FloatArray,
    tangent: FloatArray,
    s: FloatArray,
    ratio: FloatArray,
    segment: NDArray[np.intp] | None = None,
) -> SpeedRatios:
    """The exact ``dr_k/ds``, curvatures and body turn rates of a placed chain (module notes).

    Parameters
    ----------
    path : CompositePath
        The path the chain was placed on (for the curvature at each handle).
    xy, tangent : ndarray, shape (T, H, 2)
        Handle positions (m) and unit tangents.
    s : ndarray, shape (T, H)
        Handle arc positions (m).
    ratio : ndarray, shape (T, H)
        Speed ratios ``r_k`` (``ratio[:, 0] = 1``).
    segment : ndarray of int, shape (T, H), optional
        The segment each handle is on (faster curvatures on a polar path).

    Returns
    -------
    SpeedRatios

    Examples
    --------
    See :class:`SpeedRatios` and :func:`coilpath.kinematics.speed_ratios`.
    """
    tx, ty = tangent[..., 0], tangent[..., 1]
    kappa = _curvature(path, xy, s, segment)
    dx = xy[:, :-1, 0] - xy[:, 1:, 0]
    dy = xy[:, :-1, 1] - xy[:, 1:, 1]
    r0, r1 = ratio[:, :-1], ratio[:, 1:]
    t0x, t0y, t1x, t1y = tx[:, :-1], ty[:, :-1], tx[:, 1:], ty[:, 1:]
    a = t0x * dx + t0y * dy
    b = t1x * dx + t1y * dy
    c = t0x * t1x + t0y * t1y
    da = kappa[:, :-1] * r0 * _cross(t0x, t0y, dx, dy) + r0 - r1 * c
    db = kappa[:, 1:] * r1 * _cross(t1x, t1y, dx, dy) + r0 * c - r1
    slope = np.zeros_like(ratio)
    with np.errstate(divide="ignore", invalid="ignore"):
        # A ratio through zero (the follower model breaking down) gives inf/NaN here, as in the speeds.
        np.cumsum(da / a - db / b, axis=1, out=slope[:, 1:])
    slope *= ratio
    ddx = r0 * t0x - r1 * t1x
    ddy = r0 * t0y - r1 * t1y
    turn = _cross(dx, dy, ddx, ddy) / (dx * dx + dy * dy)
    return SpeedRatios(ratio=ratio, slope=slope, curvature=kappa, turn=turn)


@dataclass(frozen=True)
class LeadSchedule:
    """A lead motion of piecewise-constant acceleration along the path.

    Between knots ``s[j] < s[j + 1]`` the lead accelerates uniformly from ``v[j]`` to
    ``v[j + 1]`` (so ``v²`` is linear in ``s``): ``accel[j] = (v[j+1]² − v[j]²)/(2 Δs)``,
    taking ``2 Δs / (v[j] + v[j + 1])`` seconds. Times start at ``t[0] = 0``.

    Build it with :meth:`from_speeds` (``v(s)``) or :meth:`from_positions` (``s(t)``).

    Attributes
    ----------
    s : ndarray, shape (N,)
        Knots of lead arc position (m), increasing.
    v : ndarray, shape (N,)
        Lead speeds at the knots (m/s), >= 0, no two consecutive zeros.
    t : ndarray, shape (N,)
        Times of the knots (s).
    accel : ndarray, shape (N − 1,)
        Lead acceleration on each interval (m/s²).

    Examples
    --------
    From rest to 2 m/s over 2 m, then constant for 4 m:

    >>> sch = LeadSchedule.from_speeds([0.0, 2.0, 6.0], [0.0, 2.0, 2.0])
    >>> sch.t.tolist(), sch.accel.tolist(), sch.duration
    ([0.0, 2.0, 4.0], [1.0, 0.0], 4.0)
    >>> [x.tolist() for x in sch.at([1.0, 3.0])]  # s, v, a at 1 s and 3 s
    [[0.5, 4.0], [1.0, 2.0], [1.0, 0.0]]
    """

    s: FloatArray
    v: FloatArray
    t: FloatArray
    accel: FloatArray

    @classmethod
    def from_speeds(cls, s: ArrayLike, v: ArrayLike) -> LeadSchedule:
        """The schedule through speeds ``v`` (m/s) at arc positions ``s`` (m), each shape (N,), N >= 2.

        Raises
        ------
        InputError
            ``s`` not increasing, a negative speed, two consecutive zero speeds (the lead would stop for ever).
        """
        s = check_array("s", s, ndim=1, min_size=2)
        v = check_array("v", v, ndim=1)
        if v.shape != s.shape:
            raise InputError("v", f"one speed per arc position, shape {s.shape}", f"shape {v.shape}")
        ds = np.diff(s)
        if not ds.min() > 0:
            raise InputError("s", "increasing arc positions", s)
        if not v.min() >= 0:
            raise InputError("v", ">= 0 m/s", float(v.min()))
        vsum = v[:-1] + v[1:]
        if not vsum.min() > 0:
            raise InputError("v", "no two consecutive zero speeds (the lead would never get on)", v)
        with np.errstate(over="ignore"):
            dt = 2.0 * ds / vsum
            t = np.concatenate(([0.0], np.cumsum(dt)))
        if not np.isfinite(t[-1]):
            raise InputError("v", "speeds at which the schedule's duration is a finite number of seconds", v)
        accel = (v[1:] - v[:-1]) / dt
        return cls(s=s, v=v, t=t, accel=accel)

    @classmethod
    def from_positions(cls, t: ArrayLike, s: ArrayLike, v0: float) -> LeadSchedule:
        """The schedule through arc positions ``s`` (m) at times ``t`` (s, from 0) starting at speed ``v0`` (m/s).

        Each interval's acceleration is the one that covers its distance in its time
        from the speed reached so far. Raises :class:`~coilpath.errors.InputError` when
        that would make a speed negative.

        Examples
        --------
        >>> LeadSchedule.from_positions([0.0, 2.0, 4.0], [0.0, 2.0, 6.0], 0.0).v.tolist()
        [0.0, 2.0, 2.0]
        """
        t = check_array("t", t, ndim=1, min_size=2)
        s = check_array("s", s, ndim=1)
        if s.shape != t.shape:
            raise InputError("s", f"one arc position per time, shape {t.shape}", f"shape {s.shape}")
        if t[0] != 0.0 or not np.diff(t).min() > 0:
            raise InputError("t", "increasing times from 0 s", t)
        v = np.empty_like(s)
        v[0] = check_finite("v0", v0)
        # v_{j+1} = 2 Δs/Δt − v_j: a recurrence, so a short Python loop over the knots.
        mean = 2.0 * np.diff(s) / np.diff(t)
        for j, m in enumerate(mean):
            v[j + 1] = m - v[j]
        if not v.min() >= -1e-12 * max(1.0, float(np.abs(v).max())):
            raise InputError("s", "positions a lead can reach without reversing from speed v0", s)
        return cls.from_speeds(s, np.maximum(v, 0.0))

    @property
    def duration(self) -> float:
        """Time from the first knot to the last (s)."""
        return float(self.t[-1])

    def at(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Lead arc position (m), speed (m/s) and acceleration (m/s²) at times ``t`` (s), each shape of ``t``.

        At a knot the acceleration is the one of the interval that starts there (of the last one at the end).

        Raises
        ------
        InputError
            A time outside ``[0, duration]``.
        """
        t = np.atleast_1d(check_array("t", t, ndim=(0, 1)))
        end = self.duration
        if t.size and not (t.min() >= 0.0 and t.max() <= end * (1.0 + 1e-12)):
            raise InputError("t", f"times within the schedule, [0, {end:.6g}] s", t)
        j = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, self.accel.size - 1)
        tau = t - self.t[j]
        a = self.accel[j]
        v = self.v[j] + a * tau
        s = self.s[j] + (self.v[j] + 0.5 * a * tau) * tau
        return s, v, a
