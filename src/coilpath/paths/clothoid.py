"""Clothoids (Euler spirals): curvature linear in arc length, evaluated to rounding.

A clothoid from point ``P0`` with heading ``θ0``, start curvature ``κ0`` and curvature
rate ``c`` (1/m²) has heading ``θ(u) = θ0 + κ0 u + c u²/2`` and position
``P0 + ∫₀ᵘ (cos θ, sin θ) dv`` at arc length ``u``. The integral is a difference of
Fresnel integrals, but that form loses every digit when ``κ0/c`` is large (a nearly
circular piece), so it is evaluated instead by Gauss–Legendre quadrature on pieces
of length ``h`` with ``|κ| h <= PIECE_TURN`` and ``|c| h²/2 <= PIECE_BEND``: on such a
piece the heading is a quadratic of small coefficients and :data:`GAUSS_NODES` nodes
integrate ``(cos θ, sin θ)`` to rounding (see the constants). Tangent and curvature are
exact closed forms. The tests check positions against ``scipy.special.fresnel`` where
that form is well conditioned and against Bertolazzi's Clothoids (``pyclothoids``).

:class:`ClothoidTable` evaluates many clothoid-family segments (clothoids, and lines
and arcs as clothoids of zero rate) at per-point segment indices in one vectorised
expression, as :func:`coilpath.paths.polar_frame` does for the polar family; the
follower solver of :mod:`coilpath.kinematics` then needs no loop over segments.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..checks import check_finite
from ..errors import InputError
from .segments import CircularArc, FrameSegment, LineSegment, Segment, check_length

__all__ = [
    "GAUSS_NODES",
    "MAX_PIECES",
    "PIECE_BEND",
    "PIECE_TURN",
    "Clothoid",
    "ClothoidTable",
    "clothoid_family",
    "piece_frame",
]

FloatArray = NDArray[np.float64]

#: Largest ``|κ| h`` (rad) and ``|c| h²/2`` (rad) over one quadrature piece of length ``h``.
PIECE_TURN = 0.7
PIECE_BEND = 0.06
#: Gauss–Legendre nodes per piece. Their error terms for the linear and the quadratic part of
#: the heading, ``(n!)⁴/((2n+1)((2n)!)³)·(κh)^{2n}`` and about ``(n!)³/((2n+1)((2n)!)²)·(ch²/2)^n``,
#: are both below 1e-17 of the piece's length at these bounds (below rounding).
GAUSS_NODES = 6
#: Most pieces one segment may have (a segment turning ~10⁵ rad is not a route).
MAX_PIECES = 200_000


@functools.cache
def _gauss01() -> tuple[np.ndarray, np.ndarray]:
    """The Gauss–Legendre nodes and weights on [0, 1], made on first use (numpy.polynomial costs every command)."""
    xi, weights = np.polynomial.legendre.leggauss(GAUSS_NODES)
    return 0.5 * (xi + 1.0), 0.5 * weights


def _piece_length(k_max: float, rate: float, length: float) -> float:
    """Longest piece with ``|κ| h <= PIECE_TURN`` for ``|κ| <= k_max`` and ``|c| h²/2 <= PIECE_BEND``."""
    h = length
    if k_max > 0:
        h = min(h, PIECE_TURN / k_max)
    if rate != 0:
        h = min(h, math.sqrt(2.0 * PIECE_BEND / abs(rate)))
    return h


def _integrate(theta0, kappa0, half_rate, w):
    """``∫₀ʷ (cos, sin)(θ0 + κ0 v + (c/2) v²) dv`` by Gauss–Legendre; arguments of one shape (…,)."""
    nodes, weights = _gauss01()
    v = w[..., None] * nodes
    phase = v * half_rate[..., None]
    phase += kappa0[..., None]
    phase *= v
    phase += theta0[..., None]
    return (np.cos(phase) @ weights) * w, (np.sin(phase) @ weights) * w


def piece_frame(p: FloatArray, q: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``(x, y, dx/dq, dy/dq)`` at ``q`` on pieces ``p`` (rows of :attr:`ClothoidTable.pieces`, ``q.shape + (6,)``).

    ``q`` is measured as the pieces' first column (local or global arc length, m).

    Examples
    --------
    >>> p = np.array([[0.0, 1.0, 2.0, 0.0, 0.0, 0.0]])  # a line from (1, 2) along +x
    >>> [float(v[0]) for v in piece_frame(p, np.array([0.5]))]
    [1.5, 2.0, 1.0, 0.0]
    """
    u0, x0, y0, th, ka, hc = p[..., 0], p[..., 1], p[..., 2], p[..., 3], p[..., 4], p[..., 5]
    w = q - u0
    ix, iy = _integrate(th, ka, hc, w)
    a = th + w * (ka + hc * w)
    return x0 + ix, y0 + iy, np.cos(a), np.sin(a)


@dataclass(frozen=True)
class ClothoidTable:
    """Clothoid-family segments (native parameter: local arc length) evaluated together.

    Each segment is cut into pieces of length ``h`` (:data:`PIECE_TURN`, :data:`PIECE_BEND`);
    each piece's start (position, heading, curvature) is stored, so a point is its
    piece's start plus one quadrature over less than ``h``.

    Attributes
    ----------
    kappa0, rate, h : ndarray, shape (n_segments,)
        Start curvature (1/m), curvature rate (1/m²) and piece length (m) of each segment.
    first, last : ndarray, shape (n_segments,)
        Index of each segment's first and last piece (as floats, for clipping).
    pieces : ndarray, shape (n_pieces, 6)
        Each piece's start: local arc length (m), x, y (m), heading (rad), curvature
        (1/m) and half the curvature rate (1/m²).

    Examples
    --------
    A quarter circle of radius 2 as a clothoid of zero rate:

    >>> t = clothoid_family([Clothoid((2.0, 0.0), np.pi / 2, 0.5, 0.0, np.pi)])
    >>> x, y, dx, dy = t.frame(np.array([0]), np.array([np.pi]))
    >>> [round(float(v), 12) + 0.0 for v in (x[0], y[0], dx[0], dy[0])]
    [0.0, 2.0, -1.0, 0.0]
    """

    kappa0: FloatArray
    rate: FloatArray
    h: FloatArray
    first: FloatArray
    last: FloatArray
    pieces: FloatArray

    def frame(self, seg, q) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """``(x, y, dx/dq, dy/dq)`` at local arc lengths ``q`` (m) on segments ``seg`` (same shapes)."""
        seg = np.asarray(seg, dtype=np.intp)
        q = np.asarray(q, dtype=float)
        # Off the segment (a solver's trial point) the nearest piece is extended; fmax and
        # fmin skip NaN, so a NaN q takes the first piece and stays NaN below.
        first = self.first[seg]
        i = np.fmax(np.fmin(first + np.floor(q / self.h[seg]), self.last[seg]), first).astype(np.intp)
        return piece_frame(self.pieces[i], q)

    def curvature(self, seg, q) -> FloatArray:
        """Signed curvature ``κ0 + c q`` (1/m)."""
        seg = np.asarray(seg, dtype=np.intp)
        return self.kappa0[seg] + self.rate[seg] * np.asarray(q, dtype=float)


def _family_row(seg: Segment) -> tuple[float, float, float, float, tuple[float, float]]:
    """``(θ0, κ0, c, length, start)`` of a line, arc or clothoid."""
    if isinstance(seg, Clothoid):
        return seg.heading, seg.curvature0, seg.curvature_rate, seg.length, seg.start_point
    if isinstance(seg, LineSegment | CircularArc):
        t = seg.start_tangent()
        k = 0.0 if isinstance(seg, LineSegment) else float(seg.coef[4])  # ω = ±1/R
        p = seg.start
        return math.atan2(t[1], t[0]), k, 0.0, seg.length, (float(p[0]), float(p[1]))
    raise InputError("segments", "lines, arcs and clothoids (native parameter: arc length)", type(seg).__name__)


def clothoid_family(segments: Sequence[Segment]) -> ClothoidTable:
    """The :class:`ClothoidTable` of lines, arcs and clothoids (each from its own start point).

    Raises
    ------
    InputError
        A segment of another kind, or one of more than :data:`MAX_PIECES` pieces.

    Examples
    --------
    >>> t = clothoid_family([LineSegment((0.0, 0.0), (3.0, 0.0)), Clothoid((3.0, 0.0), 0.0, 0.0, 0.1, 2.0)])
    >>> t.first.tolist(), t.last.tolist(), t.rate.tolist()
    ([0.0, 1.0], [0.0, 2.0], [0.0, 0.1])
    """
    rows = [_family_row(s) for s in segments]
    theta0, kappa0, rate, length = (np.array([r[i] for r in rows], dtype=float) for i in range(4))
    k_max = np.maximum(np.abs(kappa0), np.abs(kappa0 + rate * length))
    h = np.array([_piece_length(float(k), float(c), float(L)) for k, c, L in zip(k_max, rate, length, strict=True)])
    n = np.maximum(np.ceil(length / h), 1).astype(np.intp)
    for i, m in enumerate(n):
        if m > MAX_PIECES:
            raise InputError(f"segments[{i}]", f"a segment turning by at most {MAX_PIECES // 4:,} rad", rows[i][3])
    first = np.concatenate(([0], np.cumsum(n)[:-1])).astype(np.intp)
    j = np.repeat(np.arange(len(rows)), n)
    u0 = (np.arange(int(n.sum())) - first[j]) * h[j]
    w = np.minimum(h[j], length[j] - u0)
    th = theta0[j] + u0 * (kappa0[j] + 0.5 * rate[j] * u0)
    ka = kappa0[j] + rate[j] * u0
    ix, iy = _integrate(th, ka, 0.5 * rate[j], w)
    pieces = np.stack((u0, np.empty_like(u0), np.empty_like(u0), th, ka, 0.5 * rate[j]), axis=1)
    for k, r in enumerate(rows):  # cumulative sums of the pieces, from each segment's own start
        sl = slice(first[k], first[k] + n[k])
        pieces[sl, 1] = r[4][0] + np.concatenate(([0.0], np.cumsum(ix[sl][:-1])))
        pieces[sl, 2] = r[4][1] + np.concatenate(([0.0], np.cumsum(iy[sl][:-1])))
    out = ClothoidTable(kappa0, rate, h, first.astype(float), (first + n - 1).astype(float), pieces)
    for a in (kappa0, rate, h, out.first, out.last, pieces):
        a.setflags(write=False)
    return out


@dataclass(frozen=True)
class Clothoid(FrameSegment):
    """A clothoid: curvature ``κ0 + c u`` over arc length ``u`` in ``[0, length]``.

    Parameters
    ----------
    start_point : (float, float)
        First point (m).
    heading : float
        Tangent direction at the start (rad, counter-clockwise from +x).
    curvature0 : float
        Signed curvature at the start (1/m, positive turning left).
    curvature_rate : float
        ``dκ/du`` (1/m²); 0 gives an arc (or a line when ``curvature0`` is 0 too).
    length : float
        Arc length (m), > 0.

    Notes
    -----
    Native parameter: local arc length. Positions by quadrature to rounding (see the
    module text), tangent ``(cos θ, sin θ)`` and curvature exactly.

    Examples
    --------
    A clothoid from a line into a circle of radius 10 over 5 m turns by 0.25 rad:

    >>> cl = Clothoid((0.0, 0.0), 0.0, 0.0, 0.1 / 5.0, 5.0)
    >>> float(cl.curvature([5.0])[0]), round(float(np.arctan2(*cl.end_tangent()[::-1])), 12)
    (0.1, 0.25)
    >>> cl.end.round(6).tolist()
    [4.96884, 0.41481]
    """

    start_point: tuple[float, float]
    heading: float
    curvature0: float
    curvature_rate: float
    length: float
    q_start: float = field(init=False, repr=False)
    q_end: float = field(init=False, repr=False)
    table: ClothoidTable = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        p = self.start_point
        if isinstance(p, str | bytes) or not hasattr(p, "__len__") or len(p) != 2:
            raise InputError("start_point", "a point (x, y) of two finite numbers (m)", p)
        set_ = object.__setattr__
        set_(self, "start_point", (check_finite("start_point.x", p[0]), check_finite("start_point.y", p[1])))
        for name in ("heading", "curvature0", "curvature_rate"):
            set_(self, name, check_finite(name, getattr(self, name)))
        set_(self, "length", check_length("length", self.length))
        set_(self, "q_start", 0.0)
        set_(self, "q_end", self.length)
        set_(self, "table", clothoid_family([self]))

    def _seg(self, q):
        return np.zeros(np.shape(q), dtype=np.intp)

    def frame_q(self, q: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        q = np.asarray(q, dtype=float)
        return self.table.frame(self._seg(q), q)

    def speed_q(self, q: FloatArray) -> FloatArray:
        return np.ones(np.shape(q))

    def curvature_q(self, q: FloatArray) -> FloatArray:
        return self.curvature0 + self.curvature_rate * np.asarray(q, dtype=float)

    def u_of_q(self, q: FloatArray) -> FloatArray:
        return np.asarray(q, dtype=float)

    def q_of_u(self, u: FloatArray) -> FloatArray:
        return np.asarray(u, dtype=float)

    @property
    def end_heading(self) -> float:
        """Tangent direction at the end (rad): ``θ0 + κ0 L + c L²/2``."""
        return self.heading + self.length * (self.curvature0 + 0.5 * self.curvature_rate * self.length)

    @property
    def end_curvature(self) -> float:
        """Curvature at the end (1/m)."""
        return self.curvature0 + self.curvature_rate * self.length
