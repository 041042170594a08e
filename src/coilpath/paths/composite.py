"""Composite paths: segments joined with G1 continuity, evaluated at arrays of arc length.

A :class:`CompositePath` joins segments end to start and is evaluated at arrays
of arc length ``s`` (metres), increasing in the direction of travel. Arc lengths
outside ``[s_min, s_max]`` raise :class:`~coilpath.errors.PathDomainError`. Its
:class:`SegmentTable` is the public view of the per-segment numbers the follower
solvers read.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..checks import check_array, check_finite, check_int
from ..errors import InputError, PathDomainError
from .segments import (
    G1_ANGLE_TOL,
    G1_POSITION_TOL,
    STEP_BACK_F_MAX,
    PolarSegment,
    Segment,
    polar_curvature,
    polar_frame,
    polar_speed,
    polar_step_back,
)

__all__ = ["CompositePath", "SegmentTable"]

FloatArray = NDArray[np.float64]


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
    >>> from coilpath.paths import LineSegment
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
    >>> from coilpath.paths import CircularArc, LineSegment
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
        for j in _segments_of(seg):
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
        for j in _segments_of(seg):
            m = seg == j
            out[m] = fn(self.segments[j], q[m], j)
        return out

    def coef_at(self, seg: NDArray[np.intp]) -> tuple:
        """Polar coefficients ``(Cx, Cy, ρ0, β, ω, a0)`` of segments ``seg``, one array each (floats for one segment).

        The form :func:`polar_frame` and the other polar functions take. Only for
        paths of polar segments (``path.table.polar``).

        Examples
        --------
        >>> from coilpath.paths import LineSegment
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
        return L * np.where(f <= STEP_BACK_F_MAX, 1.0 + f, 1.0) / self.speed_q(seg, q)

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
        from ..budget import Cost, require

        n = check_int("n", n, 2)
        require(Cost(bytes=64.0 * n, seconds=2e-7 * n, what=f"{n} path samples"), "n")
        return self.point(np.linspace(self.s_min, self.s_max, n))


def _segments_of(seg: NDArray[np.intp]) -> NDArray[np.intp]:
    """The segments ``seg`` holds, ascending: ``np.unique`` without its import of numpy.ma (~10 ms a command)."""
    return np.flatnonzero(np.bincount(np.ravel(seg)))
