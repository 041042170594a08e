"""Genetic turnaround designer: a 10-gene space of tangent curves, fast and exact fitness, the GA.

Design space
------------
A design is a G1 chain of circular arcs from the entry point ``P`` (radius ``R'`` on the
in-spiral) to its mirror image ``−P`` on the out-spiral, with the travel tangent ``T``
of the spirals at both ends. Ten genes (see :data:`GENE_NAMES`, :data:`GENE_LOWER`,
:data:`GENE_UPPER`):

====  ========================  ===============  ==========================================
gene  name                      bounds           meaning
====  ========================  ===============  ==========================================
0     ``entry_radius_fraction``  [0.6, 1]        ``R'/R``: entry radius over turning radius
1     ``via1_radius_fraction``   [0, 1]          ``|M1|/R``: via point 1, distance from the centre
2     ``via1_angle``             [−π, π] rad     polar angle of ``M1`` minus that of ``P``
3     ``via1_heading``           [−π, π] rad     travel direction at ``M1`` minus that of ``T``
4–6   ``via2_*``                 as 1–3          via point 2
7–9   ``biarc{1,2,3}_log_ratio`` [−3, 3]         ``ln(d1/d2)`` of the biarcs ``P→M1``, ``M1→M2``, ``M2→−P``
====  ========================  ===============  ==========================================

Between two consecutive point–tangent pairs ``(A, a)``, ``(B, b)`` the curve is a
*biarc*: two arcs meeting tangentially. With the tangent lengths ``d1`` (from ``A``
along ``a``) and ``d2`` (back from ``B`` along ``b``) the biarc condition
``|B − d2 b − A − d1 a| = d1 + d2`` with ``d1 = ρ d2`` is the quadratic
``2ρ(a·b − 1) d2² − 2(ρ v·a + v·b) d2 + v·v = 0`` (``v = B − A``); for ``a ≠ b`` its
roots have opposite signs, so exactly one *proper* biarc (``d1, d2 > 0``, each arc
turning less than π) exists for every ratio ``ρ > 0``. The decoded curve therefore always
starts at ``P`` with tangent ``T``, ends at ``−P`` with tangent ``T`` and is G1 inside: it
is tangent to both spirals by construction. Degenerate cases (a via point on top of its
neighbour, or an arc so flat that its centre would be ~1e5 m away and rounding would
break G1 at 1e-9) are resolved deterministically by nudging the ratio by ~1e-3 in
``ln ρ``, or, failing that, by dropping the via point (reported in ``Design.n_via``).
The two-arc S-curve is representable: :func:`s_curve_genes` returns its genes
(via points on its arcs; each biarc then lies on the S-curve's circles).

Everything decodes to :class:`~coilpath.paths.CircularArc` segments (polar), so the
composite path of a design is evaluated on the fast vectorised code path.

Fitness
-------
Objectives: the turn length (m), and/or the admissible lead speed
``speed_limit / peak speed ratio`` over the traversal. Constraints (pymoo, ``G <= 0``):

* ``g0 = max|Γ| − R`` — the curve stays inside the turning circle (analytic per arc);
* ``g1 = clearance_margin − min clearance`` — no contact between non-neighbour bodies
  over the whole traversal;
* ``g2 = peak ratio × lead_speed − speed_limit`` — every handle under the limit at the
  chosen lead speed;
* ``g3 = ratio_floor − min speed ratio`` — the chain can follow the curve (a ratio ``<= 0``
  means the first-point-behind root jumps: a handle would move backwards or teleport).

With ``screen=True`` a design that leaves the circle is not simulated: its other
constraints are reported as satisfied (0), so the constraint violation pymoo ranks it
by is its distance outside the circle (staged evaluation; no penalty is added to the
objectives).

The fast evaluation (:func:`evaluate_chunk`) and its error against the exact models
(:func:`verify_design`) are described in ``docs/validation_design.md``.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .checks import check_finite, check_positive
from .errors import CoilpathError, InputError
from .formation import Formation, bench_dragon
from .kinematics import place_chain
from .paths import (
    ArchimedeanSpiral,
    CircularArc,
    CompositePath,
    LineSegment,
    spiral_arc_length,
    spiral_arc_length_inverse,
)
from .turnaround import s_curve

__all__ = [
    "GENE_LOWER",
    "GENE_NAMES",
    "GENE_UPPER",
    "N_CONSTRAINTS",
    "N_GENES",
    "ChunkResult",
    "Design",
    "DesignContext",
    "DesignEvaluation",
    "DesignProblem",
    "DesignResult",
    "ElitistReplacement",
    "FastEvaluation",
    "Progress",
    "RouletteWheelSelection",
    "decode",
    "design_problem",
    "design_turnaround",
    "evaluate_chunk",
    "fast_evaluate",
    "initial_population",
    "make_context",
    "s_curve_design",
    "s_curve_genes",
    "verify_design",
]

FloatArray = NDArray[np.float64]
Vec = tuple[float, float]

N_GENES = 10
GENE_NAMES: tuple[str, ...] = (
    "entry_radius_fraction",
    "via1_radius_fraction",
    "via1_angle",
    "via1_heading",
    "via2_radius_fraction",
    "via2_angle",
    "via2_heading",
    "biarc1_log_ratio",
    "biarc2_log_ratio",
    "biarc3_log_ratio",
)
_PI = math.pi
#: Lower gene bounds (see the module notes for units).
GENE_LOWER = np.array([0.6, 0.0, -_PI, -_PI, 0.0, -_PI, -_PI, -3.0, -3.0, -3.0])
#: Upper gene bounds.
GENE_UPPER = np.array([1.0, 1.0, _PI, _PI, 1.0, _PI, _PI, 3.0, 3.0, 3.0])
_GENE_UNITS = ("", "", " rad", " rad", "", " rad", " rad", "", "", "")

# Arcs flatter than this (rad) are nudged: their centre would be so far away that
# rounding (|C|·1e-16) would exceed the 1e-9 m G1 tolerance of CompositePath.
_SWEEP_MIN = 1e-5
# Via points closer than this (m) to the previous point are dropped.
_LEG_MIN = 1e-4
_NUDGES = (0.0, 1e-3, -1e-3, 3e-3, -3e-3, 1e-2, -1e-2)


# ----------------------------------------------------------------------------------------------
# Decoding
# ----------------------------------------------------------------------------------------------


def _check_genes(genes: ArrayLike) -> FloatArray:
    g = np.asarray(genes, dtype=float)
    if g.shape != (N_GENES,):
        raise InputError("genes", f"a vector of {N_GENES} numbers", g.shape)
    for i, (v, lo, hi) in enumerate(zip(g, GENE_LOWER, GENE_UPPER, strict=True)):
        if not math.isfinite(v) or v < lo or v > hi:
            raise InputError(f"genes[{i}] ({GENE_NAMES[i]})", f"[{lo:.6g}, {hi:.6g}]{_GENE_UNITS[i]}", float(genes[i]))
    return g


def _rot(v: np.ndarray, a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def _arc_to(a: np.ndarray, t: np.ndarray, e: np.ndarray) -> CircularArc | LineSegment | None:
    """The arc from ``a`` with unit tangent ``t`` to ``e`` (None if too flat to be safe)."""
    c = e - a
    sweep = 2.0 * math.atan2(t[0] * c[1] - t[1] * c[0], t[0] * c[0] + t[1] * c[1])
    chord = math.hypot(c[0], c[1])
    if abs(sweep) < _SWEEP_MIN:
        return None
    r = chord / (2.0 * abs(math.sin(0.5 * sweep)))
    sgn = 1.0 if sweep > 0 else -1.0
    centre = a + sgn * r * np.array([-t[1], t[0]])
    start = math.atan2(a[1] - centre[1], a[0] - centre[0])
    return CircularArc((float(centre[0]), float(centre[1])), float(r), start, sweep)


def _biarc(a: np.ndarray, ta: np.ndarray, b: np.ndarray, tb: np.ndarray, log_ratio: float):
    """Proper biarc from ``(a, ta)`` to ``(b, tb)`` with ``ln(d1/d2) = log_ratio``; None if degenerate."""
    v = b - a
    c = float(v @ v)
    for nudge in _NUDGES:
        rho = math.exp(log_ratio + nudge)
        qa = 2.0 * rho * (float(ta @ tb) - 1.0)
        qb = -2.0 * (rho * float(v @ ta) + float(v @ tb))
        disc = qb * qb - 4.0 * qa * c
        den = -qb + math.sqrt(max(disc, 0.0))
        if not den > 1e-12 * math.sqrt(c):
            continue
        d2 = 2.0 * c / den
        d1 = rho * d2
        q1, q2 = a + d1 * ta, b - d2 * tb
        w = q2 - q1
        nw = math.hypot(w[0], w[1])
        if not nw > 0:
            continue
        tj = w / nw
        j = q1 + d1 * tj
        s1, s2 = _arc_to(a, ta, j), _arc_to(j, tj, b)
        if s1 is None or s2 is None or min(s1.length, s2.length) < 1e-7:
            continue
        return [s1, s2]
    return None


def _g1(segs) -> bool:
    """The joint test of :class:`~coilpath.paths.CompositePath` (1e-9 m, 1e-9 rad), scalar and cheap."""
    for a, b in itertools.pairwise(segs):
        ca, ra, sa = a.center, a.radius, a.start_angle + a.sweep
        cb, rb, sb = b.center, b.radius, b.start_angle
        ex, ey = ca[0] + ra * math.cos(sa), ca[1] + ra * math.sin(sa)
        bx, by = cb[0] + rb * math.cos(sb), cb[1] + rb * math.sin(sb)
        if math.hypot(ex - bx, ey - by) > 0.5e-9:
            return False
        ta = sa + (0.5 * math.pi if a.sweep > 0 else -0.5 * math.pi)
        tb = sb + (0.5 * math.pi if b.sweep > 0 else -0.5 * math.pi)
        if abs(math.remainder(ta - tb, 2.0 * math.pi)) > 0.5e-9:
            return False
    return True


def _arc_max_radius(seg: CircularArc) -> float:
    c, r, a0, sw = np.array(seg.center), seg.radius, seg.start_angle, seg.sweep
    best = max(float(np.hypot(*(c + r * np.array([math.cos(a), math.sin(a)])))) for a in (a0, a0 + sw))
    ac = math.atan2(c[1], c[0])
    lo = min(a0, a0 + sw)
    if (ac - lo) % (2.0 * math.pi) <= abs(sw):
        best = max(best, float(np.hypot(c[0], c[1])) + r)
    return best


@dataclass(frozen=True)
class Design:
    """A decoded turnaround design (lengths in m, angles in rad).

    Attributes
    ----------
    genes : tuple of 10 floats
        The gene vector (see the module notes).
    pitch, turn_radius : float
        Spiral pitch and turning-circle radius ``R`` (m).
    entry_radius : float
        ``R'`` (m).
    theta_entry : float
        Spiral angle of the entry point, ``R'/b`` (rad).
    entry, exit, tangent : tuple of 2 floats
        ``P``, ``−P`` and the unit travel tangent ``T`` at both.
    via : tuple of (x, y, heading)
        The via points used (m, m, absolute travel direction in rad); fewer than two when
        a degenerate via point was dropped.
    segments : tuple of CircularArc
        The arcs from ``P`` to ``−P`` in travel order.
    length : float
        Turn length (m).
    max_radius : float
        Largest distance of the curve from the origin (m).
    """

    genes: tuple[float, ...]
    pitch: float
    turn_radius: float
    entry_radius: float
    theta_entry: float
    entry: Vec
    exit: Vec
    tangent: Vec
    via: tuple[tuple[float, float, float], ...]
    segments: tuple[CircularArc, ...]
    length: float = 0.0
    max_radius: float = 0.0

    @functools.cached_property
    def turn(self) -> CompositePath:
        """The curve alone as a composite path, ``s = 0`` at ``P`` and ``s = length`` at ``−P``."""
        return CompositePath(self.segments)

    @property
    def n_via(self) -> int:
        return len(self.via)

    @property
    def inside(self) -> bool:
        """Whether the curve stays inside the turning circle (1e-12 relative)."""
        return self.max_radius <= self.turn_radius * (1.0 + 1e-12)

    def path(self, before: float, after: float) -> CompositePath:
        """In-spiral (``before`` m of arc up to ``P``) + the curve + out-spiral (``after`` m from ``−P``).

        ``s = 0`` at ``P``; the exit ``−P`` is at ``s = length``.
        """
        before = check_positive("before", before, "m")
        after = check_positive("after", after, "m")
        b, th = self.pitch / (2.0 * math.pi), self.theta_entry
        S0 = float(spiral_arc_length(th, b))
        th_in = float(spiral_arc_length_inverse(S0 + before, b))
        th_out = float(spiral_arc_length_inverse(S0 + after, b))
        sp_in = ArchimedeanSpiral(self.pitch, th_in, th, clockwise=True)
        sp_out = ArchimedeanSpiral(self.pitch, th, th_out, clockwise=False, rotation=math.pi)
        return CompositePath([sp_in, *self.segments, sp_out], s_start=-sp_in.length)

    def polyline(self, n: int = 400) -> FloatArray:
        """``n`` points of the curve, evenly spaced in arc length, shape (n, 2) (m)."""
        return self.turn.sample(n)

    def summary(self) -> dict:
        """Plain numbers: genes, control data, arcs, length."""
        return {
            "genes": list(self.genes),
            "gene_names": list(GENE_NAMES),
            "entry_radius_m": self.entry_radius,
            "entry_m": list(self.entry),
            "exit_m": list(self.exit),
            "via_points": [{"xy_m": [v[0], v[1]], "heading_rad": v[2]} for v in self.via],
            "arcs": [
                {
                    "center_m": list(s.center),
                    "radius_m": s.radius,
                    "start_angle_rad": s.start_angle,
                    "sweep_rad": s.sweep,
                    "length_m": s.length,
                }
                for s in self.segments
            ],
            "length_m": self.length,
            "max_radius_m": self.max_radius,
        }


def _entry(pitch: float, Re: float) -> tuple[np.ndarray, np.ndarray, float]:
    b = pitch / (2.0 * math.pi)
    th = Re / b
    c, s = math.cos(th), math.sin(th)
    P = np.array([Re * c, Re * s])
    T = -np.array([c - th * s, s + th * c])
    return P, T / math.hypot(T[0], T[1]), th


def decode(genes: ArrayLike, *, pitch: float = 1.7, turn_radius: float = 4.5) -> Design:
    """Decode a gene vector into a turnaround curve.

    Parameters
    ----------
    genes : array_like, shape (10,)
        Within :data:`GENE_LOWER` .. :data:`GENE_UPPER` (see the module notes).
    pitch : float, default 1.7
        Spiral pitch (m), > 0.
    turn_radius : float, default 4.5
        Turning-circle radius ``R`` (m), > 0.

    Returns
    -------
    Design
        Always a G1 curve from ``P`` to ``−P``, tangent to both spirals at its ends.

    Raises
    ------
    InputError
        A gene outside its bounds (the message names the gene and its range), or a
        bad pitch / radius.
    """
    g = _check_genes(genes)
    p = check_positive("pitch", pitch, "m")
    R = check_positive("turn_radius", turn_radius, "m")
    Re = g[0] * R
    P, T, th = _entry(p, Re)
    aP, aT = math.atan2(P[1], P[0]), math.atan2(T[1], T[0])
    via = []
    for k in (1, 4):
        u, ang, head = g[k], g[k + 1], g[k + 2]
        m = u * R * np.array([math.cos(aP + ang), math.sin(aP + ang)])
        via.append((m, aT + head))
    ratios = g[7:10]

    def build(points):
        segs = []
        for i in range(len(points) - 1):
            (a, ta), (b, tb) = points[i], points[i + 1]
            lr = ratios[i] if len(points) == 4 else (ratios[0] if i == 0 else ratios[2])
            leg = _biarc(a, ta, b, tb, float(lr))
            if leg is None:
                return None
            segs.extend(leg)
        return segs

    start, end = (P, T), (-P, T)
    cand = [[start, *[(m, np.array([math.cos(h), math.sin(h)])) for m, h in via], end]]
    # Fallbacks for degenerate via points: drop via 2, then via 1, then both.
    cand += [[start, cand[0][1], end], [start, cand[0][2], end], [start, end]]
    segs = None
    for pts in cand:
        if any(np.hypot(*(pts[i + 1][0] - pts[i][0])) < _LEG_MIN for i in range(len(pts) - 1)):
            continue
        segs = build(pts)
        if segs is None or not _g1(segs):
            segs = None
            continue
        used = pts[1:-1]
        break
    if segs is None:  # pragma: no cover - the single biarc P → −P always exists (T·P < 0)
        raise CoilpathError("could not decode the design (no proper biarc)")
    return Design(
        genes=tuple(float(x) for x in g),
        pitch=p,
        turn_radius=R,
        entry_radius=float(Re),
        theta_entry=float(th),
        entry=(float(P[0]), float(P[1])),
        exit=(float(-P[0]), float(-P[1])),
        tangent=(float(T[0]), float(T[1])),
        via=tuple((float(m[0]), float(m[1]), float(math.atan2(t[1], t[0]))) for m, t in used),
        segments=tuple(segs),
        length=float(sum(x.length for x in segs)),
        max_radius=max(_arc_max_radius(s) for s in segs),
    )


def s_curve_genes(pitch: float = 1.7, turn_radius: float = 4.5, ratio: float = 2.0, entry_radius=None) -> FloatArray:
    """Genes whose decoded curve is the two-arc S-curve of :func:`coilpath.turnaround.s_curve`.

    Via point 1 lies on arc 1 and via point 2 on arc 2, each a quarter of the common
    sweep from the join; the middle biarc then has ``d1/d2 = r1/r2 = k`` and the outer
    ones (single circles) ``d1/d2 = 1``.

    Returns
    -------
    ndarray, shape (10,)
    """
    turn = s_curve(pitch, turn_radius, ratio, entry_radius)
    R = turn.turn_radius
    P, T = np.array(turn.entry), np.array(turn.tangent)
    aP, aT = math.atan2(P[1], P[0]), math.atan2(T[1], T[0])
    (c1, c2), (r1, r2) = turn.centres, turn.radii
    phi = turn.sweep
    J = np.array(turn.join)
    a1 = math.atan2(J[1] - c1[1], J[0] - c1[0])
    a2 = math.atan2(J[1] - c2[1], J[0] - c2[0])
    # Arc 1 turns clockwise into J: the via point a quarter sweep before J; arc 2 counter-clockwise.
    m1 = np.array(c1) + r1 * np.array([math.cos(a1 + phi / 4), math.sin(a1 + phi / 4)])
    m2 = np.array(c2) + r2 * np.array([math.cos(a2 + phi / 4), math.sin(a2 + phi / 4)])
    h1 = aT - (phi - phi / 4)  # heading turned clockwise by 3φ/4
    h2 = aT - phi + phi / 4

    def wrap(x: float) -> float:
        return (x + math.pi) % (2.0 * math.pi) - math.pi

    genes = [turn.entry_radius / R]
    for m, h in ((m1, h1), (m2, h2)):
        genes += [float(np.hypot(*m)) / R, wrap(math.atan2(m[1], m[0]) - aP), wrap(h - aT)]
    genes += [0.0, math.log(r1 / r2), 0.0]
    return np.clip(np.array(genes), GENE_LOWER, GENE_UPPER)


def s_curve_design(pitch: float = 1.7, turn_radius: float = 4.5, ratio: float = 2.0, entry_radius=None) -> Design:
    """The S-curve as a :class:`Design` (decoded from :func:`s_curve_genes`)."""
    return decode(s_curve_genes(pitch, turn_radius, ratio, entry_radius), pitch=pitch, turn_radius=turn_radius)


# ----------------------------------------------------------------------------------------------
# Curve tables: exact knots, cubic Hermite in between
# ----------------------------------------------------------------------------------------------


class _Cubic:
    """Piecewise cubic Hermite interpolant, coefficients per interval (values (n,) or (n, c))."""

    __slots__ = ("c0", "c1", "c2", "c3", "xk")

    def __init__(self, xk: FloatArray, yk: FloatArray, dk: FloatArray) -> None:
        hh = np.diff(xk)
        if yk.ndim == 2:
            hh = hh[:, None]
        y0, y1, d0, d1 = yk[:-1], yk[1:], dk[:-1], dk[1:]
        m = (y1 - y0) / hh
        self.xk = xk
        self.c0, self.c1 = np.asfortranarray(y0), np.asfortranarray(d0)
        self.c2 = np.asfortranarray((3.0 * m - 2.0 * d0 - d1) / hh)
        self.c3 = np.asfortranarray((d0 + d1 - 2.0 * m) / (hh * hh))

    def __call__(self, x: FloatArray, deriv: bool = False):
        i = np.searchsorted(self.xk, x, side="right") - 1
        np.minimum(i, self.xk.size - 2, out=i)
        np.maximum(i, 0, out=i)
        t = x - self.xk[i]
        if self.c0.ndim == 2:  # columns separately: 1-D gathers are much faster
            out, der = [], []
            for k in range(self.c0.shape[1]):
                c1, c2, c3 = self.c1[:, k][i], self.c2[:, k][i], self.c3[:, k][i]
                out.append(self.c0[:, k][i] + t * (c1 + t * (c2 + t * c3)))
                if deriv:
                    der.append(c1 + t * (2.0 * c2 + 3.0 * t * c3))
            val = np.stack(out, -1)
            return (val, np.stack(der, -1)) if deriv else val
        c1, c2, c3 = self.c1[i], self.c2[i], self.c3[i]
        val = self.c0[i] + t * (c1 + t * (c2 + t * c3))
        if not deriv:
            return val
        return val, c1 + t * (2.0 * c2 + 3.0 * t * c3)


def _hermite(xk: FloatArray, yk: FloatArray, dk: FloatArray, x: FloatArray, deriv: bool = False):
    """Cubic Hermite interpolation of knot values ``yk`` with slopes ``dk`` at ``x`` (one-off)."""
    return _Cubic(xk, yk, dk)(x, deriv)


@dataclass
class _CurveTable:
    """Exact points and unit tangents of a path at knots (uniform spacing ``h`` plus the joints)."""

    s0: float
    h: float
    n: int  # uniform knots s0 + i h, i < n
    sk: FloatArray  # all knots (uniform + joints), sorted
    pk: FloatArray  # (K, 2)
    tk: FloatArray  # (K, 2)
    pu: FloatArray  # (n, 2) points at the uniform knots
    cubic: _Cubic = field(repr=False, default=None)

    @classmethod
    def build(cls, path: CompositePath, lo: float, hi: float, h: float) -> _CurveTable:
        n = math.ceil((hi - lo) / h) + 1
        su = lo + h * np.arange(n)
        su = su[su <= path.s_max]
        n = su.size
        j = path.joints
        j = j[(j > lo) & (j < su[-1])]
        sk = np.unique(np.concatenate((su, j)))
        seg, q = path.locate(sk)
        x, y, dx, dy = path.frame_q(seg, q)
        nrm = np.sqrt(dx * dx + dy * dy)
        pk = np.stack((x, y), -1)
        tk = np.stack((dx / nrm, dy / nrm), -1)
        iu = np.searchsorted(sk, su)
        return cls(float(lo), float(h), n, sk, pk, tk, pk[iu], _Cubic(sk, pk, tk))

    def point(self, s: FloatArray, deriv: bool = False):
        return self.cubic(s, deriv)


@dataclass
class _Follower:
    """Follower map ``s_rear = F(s_front)`` at chord ``L`` and link speed ratio ``ρ = F'``, tabulated."""

    sf: FloatArray  # front knots
    sr: FloatArray  # rear positions
    rho: FloatArray  # speed ratios v_rear / v_front
    ok: bool  # every knot found its first root behind within 2L of arc, F monotone
    min_rho: float
    cubic: _Cubic = field(repr=False, default=None)

    def __post_init__(self) -> None:
        self.cubic = _Cubic(self.sf, self.sr, self.rho)

    def __call__(self, s: FloatArray) -> FloatArray:
        return self.cubic(s)

    def ratio(self, s: FloatArray) -> FloatArray:
        return np.interp(s, self.sf, self.rho)

    def inverse(self, s: FloatArray) -> FloatArray:
        """Front position whose follower is at ``s`` (needs ``ok``)."""
        return _hermite(self.sr, self.sf, 1.0 / self.rho, s)


def _rear(ct: _CurveTable, sf: FloatArray, pf: FloatArray, L: float):
    """First point behind fronts ``sf`` (points ``pf``) at chord ``L``: positions, found mask."""
    h, s0 = ct.h, ct.s0
    jf = np.ceil((sf - L - s0) / h - 1e-12).astype(np.intp)  # arc <= L: certainly short
    K = math.ceil(L / h) + 2
    j = np.empty(sf.size, dtype=np.intp)
    found = np.zeros(sf.size, dtype=bool)
    rows = np.arange(sf.size)
    for lo_t, hi_t in ((1, min(4, K)), (1, K)):  # most roots are within a few knots
        if rows.size == 0:
            break
        idx = jf[rows, None] - np.arange(lo_t, hi_t + 1)[None, :]
        valid = idx >= 0
        ic = np.clip(idx, 0, ct.n - 1)
        dx = ct.pu[:, 0][ic] - pf[rows, 0, None]
        dy = ct.pu[:, 1][ic] - pf[rows, 1, None]
        far = (dx * dx + dy * dy >= L * L) & valid
        hit = far.any(axis=1)
        t = np.argmax(far, axis=1)
        j[rows[hit]] = idx[np.flatnonzero(hit), t[hit]]
        found[rows[hit]] = True
        rows = rows[~hit]
    a = s0 + h * np.clip(j, 0, ct.n - 1)
    b = np.minimum(a + h, sf)
    # Regula falsi start, then safeguarded Newton on the Hermite curve.
    pa, pb = ct.pu[np.clip(j, 0, ct.n - 1)], ct.pu[np.clip(j + 1, 0, ct.n - 1)]
    ga = np.sqrt(((pa - pf) ** 2).sum(-1)) - L
    gb = np.sqrt(((pb - pf) ** 2).sum(-1)) - L
    with np.errstate(divide="ignore", invalid="ignore"):
        x = np.where(ga - gb > 0, a + (b - a) * ga / (ga - gb), 0.5 * (a + b))
        for _ in range(3):
            p, d = ct.point(x, deriv=True)
            ex, ey = p[:, 0] - pf[:, 0], p[:, 1] - pf[:, 1]
            dist = np.sqrt(ex * ex + ey * ey)
            step = (dist - L) * dist / (ex * d[:, 0] + ey * d[:, 1])
            x = np.minimum(np.maximum(x - np.where(np.isfinite(step), step, 0.0), a), b)
    return x, found


def _follower(ct: _CurveTable, lo: float, hi: float, L: float) -> _Follower:
    su = ct.s0 + ct.h * np.arange(ct.n)
    sf = su[(su >= lo) & (su <= hi)]
    j = ct.sk[(ct.sk > sf[0]) & (ct.sk < sf[-1])]
    sf = np.unique(np.concatenate((sf, j)))
    pf, tf = ct.point(sf, deriv=True)
    sr, found = _rear(ct, sf, pf, L)
    # Knots where the rear handle crosses a joint (the map has a kink in F'' there).
    joints = ct.sk[~np.isin(ct.sk, su)]
    if joints.size:
        hit_i, hit_j = np.nonzero((sr[:-1, None] < joints[None, :]) & (sr[1:, None] >= joints[None, :]))
        if hit_i.size:
            sj = joints[hit_j]
            pj = ct.point(sj)
            a, b = sf[hit_i], sf[hit_i + 1]
            x = a + (b - a) * (sj - sr[hit_i]) / np.maximum(sr[hit_i + 1] - sr[hit_i], 1e-300)
            with np.errstate(divide="ignore", invalid="ignore"):
                for _ in range(4):
                    p, d = ct.point(x, deriv=True)
                    e = p - pj
                    dist = np.sqrt((e * e).sum(-1))
                    step = (dist - L) * dist / (e * d).sum(-1)
                    x = np.clip(x - np.where(np.isfinite(step), step, 0.0), a, b)
            keep = ~np.isin(x, sf)
            sf = np.concatenate((sf, x[keep]))
            sr = np.concatenate((sr, sj[keep]))
            found = np.concatenate((found, np.ones(int(keep.sum()), bool)))
            o = np.argsort(sf, kind="stable")
            sf, sr, found = sf[o], sr[o], found[o]
            pf, tf = ct.point(sf, deriv=True)
    pr, tr = ct.point(sr, deriv=True)
    u = (pf - pr) / L
    with np.errstate(divide="ignore", invalid="ignore"):
        rho = (tf * u).sum(-1) / (tr * u).sum(-1)
    ok = bool(found.all()) and bool(np.all(np.isfinite(rho)))
    if ok:
        # A jump of the first root behind shows as an increment inconsistent with F' = ρ.
        ds = np.diff(sf)
        inc = np.diff(sr)
        pred = 0.5 * (rho[:-1] + rho[1:]) * ds
        ok = bool(np.all(np.abs(inc - pred) <= 0.05 * ds + 1e-9)) and bool(np.all(inc >= 0))
    min_rho = float(np.min(rho)) if np.all(np.isfinite(rho)) else -math.inf
    rho = np.where(np.isfinite(rho), rho, 1e6)
    return _Follower(sf, sr, rho, ok, min_rho)


# ----------------------------------------------------------------------------------------------
# Fast evaluation
# ----------------------------------------------------------------------------------------------

_OBJECTIVES = ("length", "speed", "pareto")
_ALGORITHMS = ("paper", "default")
#: Number of constraints (see the module notes).
N_CONSTRAINTS = 4
# Constraint value used when the chain cannot be simulated at all (m or dimensionless).
_BROKEN = 1e3


@dataclass(frozen=True)
class DesignContext:
    """Everything the fast evaluation needs, scenario-wide and picklable (no global state).

    Build it with :func:`make_context`. Attributes are SI (m, m/s); ``prefactor[m, i]`` is
    the speed ratio ``v_m / v_lead`` when handle ``m`` is at ``steady_offsets[i]`` past the
    out-spiral's crossing of the region radius and everything ahead is on the out-spiral
    (design-independent), ``lead_offset[m, i]`` the lead's position there.
    """

    pitch: float
    turn_radius: float
    speed_limit: float
    lead_speed: float
    objective: str
    margin: float
    region_margin: float
    horizon: float
    clearance_margin: float
    ratio_floor: float
    screen: bool
    h: float
    n_bodies: int
    link0: float
    link1: float
    hole0: float
    hole1: float
    width0: float
    width1: float
    steady_offsets: FloatArray = field(repr=False)
    delta: float = 0.0
    prefactor: FloatArray = field(repr=False, default=None)
    lead_offset: FloatArray = field(repr=False, default=None)

    @property
    def region_radius(self) -> float:
        """Radius of the region whose bodies are checked for contact (m)."""
        return self.turn_radius + self.region_margin

    @property
    def n_objectives(self) -> int:
        return 2 if self.objective == "pareto" else 1


def _uniform_rest(formation: Formation) -> None:
    b = formation.bodies
    if len(b) < 3 or any(x != b[1] for x in b[2:]):
        raise InputError(
            "formation",
            "a lead body followed by >= 2 identical bodies (the fast evaluation tabulates one follower "
            "map per link length; use verify_design for other formations)",
            f"{len(b)} bodies",
        )


def make_context(
    formation: Formation | None = None,
    *,
    pitch: float = 1.7,
    turn_radius: float = 4.5,
    speed_limit: float = 2.0,
    lead_speed: float = 1.0,
    objective: str = "length",
    margin: float = 5.0,
    region_margin: float = 1.0,
    horizon: float = 0.5,
    clearance_margin: float = 0.0,
    ratio_floor: float = 0.0,
    screen: bool = True,
    table_step: float = 0.1,
    n_steady: int = 32,
) -> DesignContext:
    """Build the :class:`DesignContext` of a scenario (≈ 0.1 s: the out-spiral prefactor table).

    Parameters
    ----------
    formation : Formation, optional
        Default :func:`~coilpath.formation.bench_dragon`; bodies 1.. must be identical.
    pitch, turn_radius : float
        m.
    speed_limit : float, default 2
        Largest handle speed (m/s).
    lead_speed : float, default 1
        Lead speed at which the speed constraint is checked (m/s).
    objective : {"length", "speed", "pareto"}
    margin : float, default 5
        Traversal window margin before the entry / past the exit (m), as in
        :mod:`coilpath.studies.turn`.
    region_margin : float, default 1
        Bodies with a handle within ``turn_radius + region_margin`` of the centre are
        checked for contact. A body with both handles outside stays > 0.2 m from every
        body on the curve (default bodies, R = 4.5 m), so contacts (clearance < 0) are
        never missed; clearances above ~0.2 m may be overestimated by the fast model.
    horizon : float, default 0.5
        Clearances are saturated at this value (m).
    clearance_margin : float, default 0
        Required clearance (m).
    ratio_floor : float, default 0
        Smallest admissible link speed ratio.
    screen : bool, default True
        Do not simulate designs that leave the turning circle.
    table_step : float, default 0.1
        Knot spacing of the curve and follower tables (m).
    n_steady : int, default 32
        Chain configurations per period of the steady phase (lead-phase resolution
        ``≈ 1.65 m / n_steady`` of lead travel).
    """
    formation = bench_dragon() if formation is None else formation
    _uniform_rest(formation)
    if objective not in _OBJECTIVES:
        raise InputError("objective", "one of 'length', 'speed', 'pareto'", objective)
    p = check_positive("pitch", pitch, "m")
    R = check_positive("turn_radius", turn_radius, "m")
    limit = check_positive("speed_limit", speed_limit, "m/s")
    v = check_positive("lead_speed", lead_speed, "m/s")
    margin = check_positive("margin", margin, "m")
    rm = check_positive("region_margin", region_margin, "m")
    hz = check_positive("horizon", horizon, "m")
    h = check_positive("table_step", table_step, "m")
    if int(n_steady) != n_steady or n_steady < 4:
        raise InputError("n_steady", "an integer >= 4", n_steady)
    b0, b1 = formation.bodies[0], formation.bodies[1]
    N = formation.n_bodies
    # Universal out-spiral: s = 0 where it crosses the region radius.
    bb = p / (2.0 * math.pi)
    th_c = (R + rm) / bb
    ahead = 1.05 * formation.total_link_length + 20.0
    Sc = float(spiral_arc_length(th_c, bb))
    th_a = float(spiral_arc_length_inverse(max(Sc - 3.0 * b0.link - 2.0, 1e-3), bb))
    th_b = float(spiral_arc_length_inverse(Sc + ahead, bb))
    sp = ArchimedeanSpiral(p, th_a, th_b, clockwise=False)
    path = CompositePath([sp], s_start=-(Sc - float(spiral_arc_length(th_a, bb))))
    grid = np.arange(-0.5, ahead - 3.0 * b0.link, 0.05)
    t1 = place_chain(path, Formation([b1]), grid)
    t0 = place_chain(path, Formation([b0]), grid)
    f1r, r1 = t1.s[:, 1], t1.speed[:, 1]
    f0r, r0 = t0.s[:, 1], t0.speed[:, 1]
    delta = float(np.interp(0.0, f1r, grid))  # front whose follower is at 0
    offs = delta * np.arange(n_steady) / n_steady
    P = np.full((N + 1, n_steady), np.nan)
    Y = np.full((N + 1, n_steady), np.nan)
    y = offs.copy()
    cum = np.ones(n_steady)
    for m in range(1, N + 1):
        # Handle m at offs; y = position of handle 1 (after m - 1 forward steps).
        lead = np.interp(y, f0r, grid)
        P[m] = np.interp(lead, grid, r0) * cum
        Y[m] = lead
        y = np.interp(y, f1r, grid)
        cum = cum * np.interp(y, grid, r1)
    return DesignContext(
        pitch=p,
        turn_radius=R,
        speed_limit=limit,
        lead_speed=v,
        objective=objective,
        margin=margin,
        region_margin=rm,
        horizon=hz,
        clearance_margin=float(check_finite("clearance_margin", clearance_margin)),
        ratio_floor=float(check_finite("ratio_floor", ratio_floor)),
        screen=bool(screen),
        h=h,
        n_bodies=N,
        link0=b0.link,
        link1=b1.link,
        hole0=b0.hole,
        hole1=b1.hole,
        width0=b0.width,
        width1=b1.width,
        steady_offsets=offs,
        delta=delta,
        prefactor=P,
        lead_offset=Y,
    )


@dataclass(frozen=True)
class FastEvaluation:
    """Fast (tabulated) evaluation of one design.

    Attributes
    ----------
    length : float
        m.
    max_radius : float
        m.
    peak_ratio : float
        Largest handle speed ratio over the traversal (inf if the chain cannot follow).
    peak_lead_s : float
        Lead arc position of the peak (m, 0 at the entry).
    peak_handle : int
    min_clearance : float
        Smallest separation of non-neighbour bodies (m), saturated at the horizon.
    min_link_ratio : float
        Smallest link speed ratio ``v_{k+1}/v_k`` on the traversal.
    simulated : bool
        False when the design was screened out (outside the circle) or could not be followed.
    """

    length: float
    max_radius: float
    peak_ratio: float
    peak_lead_s: float
    peak_handle: int
    min_clearance: float
    min_link_ratio: float
    simulated: bool

    def admissible_speed(self, speed_limit: float) -> float:
        """``speed_limit / peak_ratio`` (m/s); 0 if the chain cannot follow."""
        return speed_limit / self.peak_ratio if math.isfinite(self.peak_ratio) and self.peak_ratio > 0 else 0.0


def _frames(pf: FloatArray, pr: FloatArray, hole: float | FloatArray):
    d = pf - pr
    n = np.sqrt((d * d).sum(-1))
    u = d / np.maximum(n, 1e-300)[..., None]
    return 0.5 * (pf + pr), u, 0.5 * n + hole


def _sat(cA, uA, aA, hA, cB, uB, aB, hB):
    """Signed SAT separation of rectangles (the exact model of :mod:`coilpath.collision`)."""
    dx = cB[..., 0] - cA[..., 0]
    dy = cB[..., 1] - cA[..., 1]
    uax, uay, ubx, uby = uA[..., 0], uA[..., 1], uB[..., 0], uB[..., 1]
    cs = np.abs(uax * ubx + uay * uby)
    sn = np.abs(uax * uby - uay * ubx)
    g = np.abs(dx * uax + dy * uay) - aA - aB * cs - hB * sn
    g = np.maximum(g, np.abs(dy * uax - dx * uay) - hA - aB * sn - hB * cs)
    g = np.maximum(g, np.abs(dx * ubx + dy * uby) - aB - aA * cs - hA * sn)
    return np.maximum(g, np.abs(dy * ubx - dx * uby) - hB - aA * sn - hA * cs)


def _min_sep(cA, uA, aA, hA, cB, uB, aB, hB, reach: float) -> float:
    """Smallest separation over broadcast pairs, broad phase on centre distance (inf if none near)."""
    cA, cB = np.broadcast_arrays(cA, cB)
    uA, uB = np.broadcast_arrays(uA, uB)
    aA, aB = np.broadcast_arrays(aA, aB)
    d2 = ((cA - cB) ** 2).sum(-1)
    lim = np.sqrt(aA * aA + hA * hA) + np.sqrt(aB * aB + hB * hB) + reach
    near = d2 < lim * lim
    if not near.any():
        return math.inf
    return float(_sat(cA[near], uA[near], aA[near], hA, cB[near], uB[near], aB[near], hB).min())


def _link_ratio(pf, tf, pr, tr):
    """``v_rear / v_front = (T_f·u)/(T_r·u)`` of links from their end points and unit tangents."""
    ux, uy = pf[..., 0] - pr[..., 0], pf[..., 1] - pr[..., 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        return (tf[..., 0] * ux + tf[..., 1] * uy) / (tr[..., 0] * ux + tr[..., 1] * uy)


def fast_evaluate(design: Design, ctx: DesignContext) -> FastEvaluation:
    """Evaluate one design with the tabulated follower maps (see ``docs/validation_design.md``).

    The state of the chain depends only on where its handles are along the path, and
    the rear hinge of a link only on its front hinge: per design, the follower map
    ``s_rear = F_L(s_front)`` and the link ratio ``ρ_L = F_L'`` are tabulated once per
    link length on knots every ``ctx.h`` m (plus the joints and the fronts whose rear is
    on a joint; exact first-root-behind solves on the exact curve, cubic Hermite
    between knots). Bodies 1.. are identical, so every configuration of the region
    around the turn is fixed by the position ``x`` of the first handle past the region on
    the out-spiral (one period of ``x``, ``ctx.n_steady`` samples), and the lead phase is
    read off the same chains with handle 1 at each sampled position. Speed ratios:
    products of link ratios times the out-spiral prefactor of ``ctx``; the peak is refined
    locally. Contacts: exact SAT on all non-neighbour pairs in the region (broad phase on
    centre distance).
    """
    R = ctx.turn_radius
    length, rmax = design.length, design.max_radius
    if ctx.screen and rmax > R * (1.0 + 1e-12):
        return FastEvaluation(length, rmax, math.inf, math.nan, -1, math.nan, math.nan, False)
    b = ctx.pitch / (2.0 * math.pi)
    E = float(spiral_arc_length((R + ctx.region_margin) / b, b) - spiral_arc_length(design.theta_entry, b))
    X0 = length + E
    L0, L1, h = ctx.link0, ctx.link1, ctx.h
    x_ref = X0 + ctx.steady_offsets
    lo = -E - 2.2 * max(L0, L1) - 2.0
    hi = X0 + ctx.delta + 2.2 * L0 + 2.0
    path = design.path(-lo + 1.0, hi - length + 1.0)
    ct = _CurveTable.build(path, lo, hi, h)
    try:
        f1 = _follower(ct, -E - h, X0 + ctx.delta + h, L1)
        f0 = _follower(ct, -ctx.margin - h, X0 + 1.5 * L0 + h, L0)
    except (CoilpathError, IndexError, ValueError):  # pragma: no cover - defensive
        f1 = f0 = None
    if f1 is None or not (f1.ok and f0.ok):
        mr = -math.inf if f1 is None else min(f1.min_rho, f0.min_rho)
        return FastEvaluation(length, rmax, math.inf, math.nan, -1, math.nan, mr, False)
    min_rho = min(f1.min_rho, f0.min_rho)
    # Virtual chain of identical links behind x (handle 0 at x), until all are behind the region.
    rows = [x_ref]
    while rows[-1].max() >= -E and len(rows) < 4 * ctx.n_bodies:
        rows.append(f1(rows[-1]))
    S = np.array(rows)  # (J, n)
    J, n = S.shape
    # Link ratios from the interpolated positions and tangents (more accurate than
    # interpolating the tabulated ratio, which flattens peaks).
    xy, tan = ct.point(S, deriv=True)  # (J, n, 2)
    rho = _link_ratio(xy[:-1], tan[:-1], xy[1:], tan[1:])  # (J-1, n)
    C = np.vstack((np.ones(n), np.cumprod(rho, axis=0)))  # v_j / v_x
    # Steady phase: handle x is m = N - j of the real chain (largest prefactor).
    N = ctx.n_bodies
    jj = np.arange(J)
    m = N - jj
    okm = m >= 1
    Pm = ctx.prefactor[np.clip(m, 1, N)]  # (J, n)
    steady = np.where(okm[:, None], Pm * C, -np.inf)
    k = int(np.argmax(steady))
    ks, ki = divmod(k, n)
    best = (float(steady[ks, ki]), float(X0 + ctx.lead_offset[N - ks, ki]), int(N))
    # Lead phase: handle 1 at S[j, i] (j >= 1) with the lead ahead of it.
    y = S[1:]
    s_lead = f0.inverse(y)
    lead_ok = (s_lead >= -ctx.margin) & (y <= X0)
    rm = np.maximum.accumulate(C[::-1], axis=0)[::-1]  # max over handles behind
    p_lead, t_lead = ct.point(s_lead, deriv=True)
    rho0 = _link_ratio(p_lead, t_lead, xy[1:], tan[1:])
    lead_ratio = rho0 * rm[1:] / C[1:]
    lead_ratio = np.where(lead_ok, lead_ratio, -np.inf)
    if lead_ratio.size and np.isfinite(lead_ratio).any():
        k = int(np.argmax(lead_ratio))
        kj, ki = divmod(k, n)
        if lead_ratio[kj, ki] > best[0]:
            # Refine by bracket shrinking (the envelope has kinks where a handle
            # crosses a joint, so the peak can be a cusp between samples).
            y0 = float(y[kj, ki])

            def lead_env(yy):
                sl = f0.inverse(yy)
                ok = (sl >= -ctx.margin) & (yy <= X0)
                env = np.ones_like(yy)
                cur = yy
                pc, tc = ct.point(cur, deriv=True)
                cum = np.ones_like(yy)
                handle = np.ones(yy.shape, dtype=np.intp)
                for t in range(1, 4 * ctx.n_bodies):
                    nxt = f1(cur)
                    pn, tn = ct.point(nxt, deriv=True)
                    cum = cum * _link_ratio(pc, tc, pn, tn)
                    better = cum > env * (1.0 + 1e-9)
                    env = np.where(better, cum, env)
                    handle = np.where(better, t + 1, handle)
                    cur, pc, tc = nxt, pn, tn
                    if cur.max() < 0.0:  # all links now on the in-spiral: ratios <= 1 (Vogt)
                        break
                pl, tl = ct.point(sl, deriv=True)
                pyy, tyy = ct.point(yy, deriv=True)
                tot = np.where(ok, _link_ratio(pl, tl, pyy, tyy) * env, -np.inf)
                return tot, sl, handle

            w = 1.5 * ctx.delta / n
            lo_y, hi_y = y0 - w, y0 + w
            while True:
                yy = np.linspace(lo_y, hi_y, 33)
                tot, sl, handle = lead_env(yy)
                q = int(np.argmax(tot))
                if np.isfinite(tot[q]) and tot[q] > best[0]:
                    best = (float(tot[q]), float(sl[q]), int(handle[q]))
                if hi_y - lo_y <= 2e-4:
                    break
                lo_y, hi_y = yy[max(q - 1, 0)], yy[min(q + 1, yy.size - 1)]
    if steady[ks, ki] >= 0.98 * best[0]:
        # The steady phase may hold the peak: refine it the same way over x.
        xo = ctx.steady_offsets

        def steady_env(xx):
            cur = xx
            pc, tc = ct.point(cur, deriv=True)
            cum = np.ones_like(xx)
            env = np.interp(xx - X0, xo, ctx.prefactor[N])
            for j in range(1, N):
                nxt = f1(cur)
                pn, tn = ct.point(nxt, deriv=True)
                cum = cum * _link_ratio(pc, tc, pn, tn)
                env = np.maximum(env, np.interp(xx - X0, xo, ctx.prefactor[N - j]) * cum)
                cur, pc, tc = nxt, pn, tn
                if cur.max() < 0.0:
                    break
            return env

        w = ctx.delta / n
        lo_x, hi_x = float(x_ref[ki]) - w, float(x_ref[ki]) + w
        while True:
            xx = np.linspace(lo_x, hi_x, 33)
            env = steady_env(xx)
            q = int(np.argmax(env))
            if env[q] > best[0]:
                best = (float(env[q]), best[1], int(N))
            if hi_x - lo_x <= 2e-4:
                break
            lo_x, hi_x = xx[max(q - 1, 0)], xx[min(q + 1, xx.size - 1)]
    peak, peak_s, peak_h = best
    # Contacts, steady phase: non-neighbour pairs of region bodies. Pairs of bodies that
    # stay on the same spiral are skipped (their clearance does not depend on the design:
    # consecutive turns are a pitch apart); the rest pass a bounding-box test over the
    # samples before the exact SAT at every sample.
    c, u, a = _frames(xy[:-1], xy[1:], ctx.hole1)  # bodies (J-1, n)
    nb = J - 1
    hw = 0.5 * ctx.width1
    reach = math.sqrt(2.0) * ctx.horizon
    inreg = (S[:-1] >= -E).any(axis=1)
    on_in = S[:-1].max(axis=1) < 0.0
    on_out = S[1:].min(axis=1) > length
    rad = np.sqrt(a.max(axis=1) ** 2 + hw * hw) + 0.5 * reach
    lo_b, hi_b = c.min(axis=1) - rad[:, None], c.max(axis=1) + rad[:, None]
    ia, ib = np.triu_indices(nb, 2)
    keep = inreg[ia] & inreg[ib] & ~(on_in[ia] & on_in[ib]) & ~(on_out[ia] & on_out[ib])
    keep &= np.all((lo_b[ia] <= hi_b[ib]) & (lo_b[ib] <= hi_b[ia]), axis=1)
    ia, ib = ia[keep], ib[keep]
    clear = _min_sep(c[ia], u[ia], a[ia], hw, c[ib], u[ib], a[ib], hw, reach) if ia.size else math.inf
    # Lead phase: body 0 (lead at s_lead, handle 1 at S[j]) against virtual bodies j+1 ...
    if lead_ok.any():
        jl, il = np.nonzero(lead_ok)  # jl is j - 1
        j1 = jl + 1
        p0 = ct.point(s_lead[jl, il])
        c0, u0, a0 = _frames(p0, xy[j1, il], ctx.hole0)
        r0 = math.sqrt(float(a0.max()) ** 2 + 0.25 * ctx.width0**2)
        off = np.arange(1, nb)
        bj = j1[:, None] + off[None, :]
        valid = bj < nb
        bjc = np.minimum(bj, nb - 1)
        ilc = np.broadcast_to(il[:, None], bjc.shape)
        cb = c[bjc, ilc]
        d2 = ((cb - c0[:, None, :]) ** 2).sum(-1)
        lim = r0 + rad[bjc] + 0.5 * reach
        near = valid & inreg[bjc] & (d2 < lim * lim)
        if near.any():
            q0, q1 = np.nonzero(near)
            bq, iq = bjc[q0, q1], ilc[q0, q1]
            cl = float(_sat(c0[q0], u0[q0], a0[q0], 0.5 * ctx.width0, c[bq, iq], u[bq, iq], a[bq, iq], hw).min())
            clear = min(clear, cl)
    clear = min(clear, ctx.horizon)
    return FastEvaluation(length, rmax, peak, peak_s, peak_h, clear, min_rho, True)


# ----------------------------------------------------------------------------------------------
# Chunk evaluation (pure, picklable: map it over population chunks, e.g. with Dask)
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ChunkResult:
    """Objectives and constraints of a chunk of designs.

    Attributes
    ----------
    F : ndarray, shape (n, n_obj)
        Minimised objectives: ``length`` (m) and/or ``−admissible lead speed`` (m/s).
    G : ndarray, shape (n, 4)
        Constraints, feasible when ``<= 0`` (see the module notes).
    info : ndarray, shape (n, 6)
        ``length, admissible speed, peak ratio, min clearance, min link ratio, max radius``.
    """

    F: FloatArray
    G: FloatArray
    info: FloatArray


def _objectives(ctx: DesignContext, length: float, v_adm: float) -> list[float]:
    if ctx.objective == "length":
        return [length]
    if ctx.objective == "speed":
        return [-v_adm]
    return [length, -v_adm]


def evaluate_chunk(genes: ArrayLike, ctx: DesignContext) -> ChunkResult:
    """Fast evaluation of a chunk of gene vectors (pure function of its arguments).

    Parameters
    ----------
    genes : array_like, shape (n, 10)
        Gene vectors within the bounds.
    ctx : DesignContext

    Returns
    -------
    ChunkResult
    """
    X = np.atleast_2d(np.asarray(genes, dtype=float))
    n = X.shape[0]
    F = np.empty((n, ctx.n_objectives))
    G = np.empty((n, N_CONSTRAINTS))
    info = np.empty((n, 6))
    R = ctx.turn_radius
    for i in range(n):
        d = decode(X[i], pitch=ctx.pitch, turn_radius=R)
        ev = fast_evaluate(d, ctx)
        v_adm = ev.admissible_speed(ctx.speed_limit)
        F[i] = _objectives(ctx, d.length, v_adm)
        g0 = d.max_radius - R * (1.0 + 1e-12)  # rounding: an S-curve touches the circle at P
        if not ev.simulated and ctx.screen and g0 > 0:
            G[i] = (g0, 0.0, 0.0, 0.0)  # staged: the cheap constraint alone ranks it
        elif not ev.simulated:  # the chain cannot follow the curve
            G[i] = (
                g0,
                _BROKEN,
                _BROKEN,
                _BROKEN if not math.isfinite(ev.min_link_ratio) else ctx.ratio_floor - ev.min_link_ratio + 1.0,
            )
        else:
            G[i] = (
                g0,
                ctx.clearance_margin - ev.min_clearance,
                ev.peak_ratio * ctx.lead_speed - ctx.speed_limit,
                ctx.ratio_floor - ev.min_link_ratio,
            )
        info[i] = (d.length, v_adm, ev.peak_ratio, ev.min_clearance, ev.min_link_ratio, d.max_radius)
    return ChunkResult(F, G, info)


# ----------------------------------------------------------------------------------------------
# Exact verification
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class DesignEvaluation:
    """Exact evaluation of one design (full resolution, exact kinematics and SAT collision).

    Attributes
    ----------
    design : Design
    length : float
        m.
    max_radius : float
        m.
    inside : bool
        Curve inside the turning circle.
    peak_ratio : float
        Largest handle speed ratio over the traversal.
    peak_lead_s : float
        Lead arc position of the peak (m, 0 at the entry; = time at 1 m/s).
    peak_handle : int
    admissible_speed : float
        ``speed_limit / peak_ratio`` (m/s).
    min_clearance : float
        Smallest separation between non-neighbour bodies over the traversal (m).
    clearance_lead_s : float
        Lead arc position of the minimum clearance (m).
    clearance_pair : tuple of 2 ints
    min_speed_ratio : float
        Smallest handle speed ratio (<= 0: the chain cannot follow).
    speed_limit, lead_speed : float
        m/s.
    window_m : tuple of 2 floats
        Lead window of the traversal (m).
    """

    design: Design
    length: float
    max_radius: float
    inside: bool
    peak_ratio: float
    peak_lead_s: float
    peak_handle: int
    admissible_speed: float
    min_clearance: float
    clearance_lead_s: float
    clearance_pair: tuple[int, int]
    min_speed_ratio: float
    speed_limit: float
    lead_speed: float
    window_m: tuple[float, float]

    @property
    def feasible(self) -> bool:
        """Inside, collision-free, chain can follow, all handles under the limit at the lead speed."""
        return (
            self.inside
            and self.min_clearance > 0.0
            and self.min_speed_ratio > 0.0
            and self.peak_ratio * self.lead_speed <= self.speed_limit
        )

    def summary(self) -> dict:
        return {
            "length_m": self.length,
            "admissible_lead_speed_mps": self.admissible_speed,
            "peak_ratio": self.peak_ratio,
            "peak_at_lead_s_m": self.peak_lead_s,
            "peak_handle": self.peak_handle,
            "min_clearance_m": self.min_clearance,
            "min_clearance_at_lead_s_m": self.clearance_lead_s,
            "min_clearance_pair": list(self.clearance_pair),
            "min_speed_ratio": self.min_speed_ratio,
            "max_radius_m": self.max_radius,
            "inside": self.inside,
            "feasible": self.feasible,
        }


def verify_design(
    design: Design,
    formation: Formation | None = None,
    *,
    speed_limit: float = 2.0,
    lead_speed: float = 1.0,
    margin: float = 5.0,
    scan_step: float = 0.1,
    speed_scan_step: float = 0.25,
    n_candidates: int = 4,
) -> DesignEvaluation:
    """Evaluate a design exactly, as :mod:`coilpath.studies.turn` evaluates the S-curve.

    Traversal: the lead from ``margin`` m before the entry until the last handle is
    ``margin`` m past the exit. Speed: scan of the envelope ``max_k v_k/v_lead`` every
    ``speed_scan_step`` m (front handles only, Vogt), best local maxima refined to 1e-9 m.
    Clearance: :func:`coilpath.collision.clearance` (exact SAT, broad phase) on every
    ``scan_step`` m of lead travel with all handles placed by
    :func:`~coilpath.kinematics.place_chain`, three lowest minima refined by Brent.
    Costs ~5 s for the default formation.
    """
    from .studies import turn as _turn  # the studies layer owns the scan machinery

    formation = bench_dragon() if formation is None else formation
    limit = check_positive("speed_limit", speed_limit, "m/s")
    v = check_positive("lead_speed", lead_speed, "m/s")
    margin = check_positive("margin", margin, "m")
    extent = _turn._chain_extent(formation)
    path = design.path(margin + extent, margin + extent + 10.0)
    inward = CompositePath(path.segments[:1], s_start=path.s_min)
    outward = CompositePath(path.segments[-1:], s_start=float(path.joints[-1]))
    paths = _turn.TurnPaths(None, path, inward, outward)  # type: ignore[arg-type]
    target = design.length + margin
    s_b = target + 1.02 * formation.total_link_length
    for _ in range(30):
        try:
            st = place_chain(outward, formation, [s_b])
        except CoilpathError:
            st = place_chain(path, formation, [s_b])
        step = (target - float(st.s[0, -1])) / float(st.speed[0, -1])
        s_b += step
        if abs(step) <= 1e-9 * (1.0 + abs(s_b)):
            break
    s_a = -margin
    # Speed envelope, exactly as max_lead_speed.
    peak, best_x, handle = _turn.peak_speed_ratio(
        paths, formation, s_a, s_b, step=speed_scan_step, n_candidates=n_candidates, xtol=1e-9
    )
    clear, at, pair, min_ratio = _turn._min_clearance(
        paths, formation, s_a, s_b, check_positive("scan_step", scan_step, "m"), _turn._default_clearance(), 3, 1e-6
    )
    return DesignEvaluation(
        design=design,
        length=design.length,
        max_radius=design.max_radius,
        inside=design.inside,
        peak_ratio=peak,
        peak_lead_s=float(best_x),
        peak_handle=handle,
        admissible_speed=limit / peak if peak > 0 else 0.0,
        min_clearance=float(clear),
        clearance_lead_s=float(at),
        clearance_pair=pair,
        min_speed_ratio=float(min_ratio),
        speed_limit=limit,
        lead_speed=v,
        window_m=(float(s_a), float(s_b)),
    )


# ----------------------------------------------------------------------------------------------
# The GA (pymoo)
# ----------------------------------------------------------------------------------------------

from pymoo.core.callback import Callback  # noqa: E402
from pymoo.core.problem import Problem  # noqa: E402
from pymoo.core.selection import Selection  # noqa: E402
from pymoo.core.survival import Survival  # noqa: E402

MapFn = Callable[[Callable[..., ChunkResult], list], Iterable[ChunkResult]]


class DesignProblem(Problem):
    """The design problem for pymoo: 10 real genes, 1 or 2 objectives, 4 inequality constraints.

    ``map_fn(func, chunks)`` (e.g. ``concurrent.futures.Executor.map`` or a Dask client's
    map + gather, order-preserving) evaluates :func:`evaluate_chunk` over population
    chunks; default: in process.
    """

    def __init__(self, ctx: DesignContext, map_fn: MapFn | None = None, chunk_size: int = 64) -> None:
        super().__init__(
            n_var=N_GENES, n_obj=ctx.n_objectives, n_ieq_constr=N_CONSTRAINTS, xl=GENE_LOWER, xu=GENE_UPPER
        )
        self.ctx = ctx
        self.map_fn = map_fn
        self.chunk_size = int(chunk_size)
        self.n_evaluated = 0

    def _evaluate(self, x, out, *args, **kwargs):
        X = np.clip(np.asarray(x, dtype=float), GENE_LOWER, GENE_UPPER)
        chunks = [X[i : i + self.chunk_size] for i in range(0, X.shape[0], self.chunk_size)]
        if self.map_fn is None:
            res = [evaluate_chunk(c, self.ctx) for c in chunks]
        else:
            from functools import partial

            res = list(self.map_fn(partial(evaluate_chunk, ctx=self.ctx), chunks))
        out["F"] = np.vstack([r.F for r in res])
        out["G"] = np.vstack([r.G for r in res])
        self.n_evaluated += X.shape[0]


def design_problem(ctx: DesignContext, map_fn: MapFn | None = None) -> DesignProblem:
    """The pymoo :class:`~pymoo.core.problem.Problem` of a context."""
    return DesignProblem(ctx, map_fn)


def _feasibility_first_order(F: FloatArray, cv: FloatArray) -> NDArray[np.intp]:
    """Indices best first: feasible by objective, then infeasible by constraint violation."""
    return np.lexsort((F[:, 0], cv))


class RouletteWheelSelection(Selection):
    """Fitness-proportionate (roulette-wheel) selection, as in the paper.

    Fitness under pymoo's feasibility-first rule (single objective, minimised): a
    feasible individual gets ``w = (f_worst − f) + 0.05 (f_worst − f_best) + ε`` (linear
    scaling, so the worst feasible still has a slice); an infeasible one gets
    ``w_floor · cv_min / cv`` with ``w_floor`` below the smallest feasible weight, so
    every feasible individual outweighs every infeasible one. Parents are drawn with
    replacement with probability ``w / Σw``.
    """

    def _do(self, problem, pop, n_select, n_parents, *args, random_state=None, **kwargs):
        F = pop.get("F")[:, 0].astype(float)
        cv = pop.get("CV")[:, 0].astype(float)
        feas = cv <= 0.0
        w = np.zeros(len(pop))
        floor = 1.0
        if feas.any():
            f = F[feas]
            span = float(f.max() - f.min())
            wf = (f.max() - f) + 0.05 * span + 1e-12 * (1.0 + abs(float(f.max())))
            w[feas] = wf
            floor = 0.5 * float(wf.min())
        if (~feas).any():
            c = cv[~feas]
            w[~feas] = floor * float(c.min()) / c
        p = w / w.sum()
        idx = random_state.choice(len(pop), size=n_select * n_parents, replace=True, p=p)
        return idx.reshape(n_select, n_parents)


class ElitistReplacement(Survival):
    """Generational replacement with elitism (the paper): the offspring replace the
    parents, except that the ``n_elite`` best parents (feasibility first) survive."""

    def __init__(self, n_elite: int = 1) -> None:
        super().__init__(filter_infeasible=False)
        self.n_elite = int(n_elite)

    def _do(self, problem, pop, *args, n_survive=None, algorithm=None, **kwargs):
        n_par = len(algorithm.pop) if algorithm is not None and algorithm.pop is not None else 0
        F, cv = pop.get("F"), pop.get("CV")[:, 0]
        if n_par == 0 or n_par >= len(pop):  # initial population
            return pop[_feasibility_first_order(F, cv)[:n_survive]]
        par = np.arange(n_par)
        off = np.arange(n_par, len(pop))
        elite = par[_feasibility_first_order(F[par], cv[par])[: self.n_elite]]
        rest = off[_feasibility_first_order(F[off], cv[off])[: max(n_survive - elite.size, 0)]]
        keep = np.concatenate((elite, rest))
        if keep.size < n_survive:  # too few offspring: fill with the next best parents
            more = [i for i in par[_feasibility_first_order(F[par], cv[par])] if i not in set(elite)]
            keep = np.concatenate((keep, np.array(more[: n_survive - keep.size], dtype=np.intp)))
        return pop[keep]


def initial_population(
    n: int, seed: int, *, pitch: float = 1.7, turn_radius: float = 4.5, seeded_fraction: float = 0.1
) -> FloatArray:
    """Initial genes: uniform random within the bounds, plus a fraction of S-curve variants.

    The variants are :func:`s_curve_genes` for random ``k = r1/r2`` in [0.5, 4] and
    ``R'/R`` in [0.9, 1] (``numpy.random.default_rng(seed)``, so deterministic); they give
    the feasibility-first search feasible individuals from the start (random curves
    are rarely traversable).

    Returns
    -------
    ndarray, shape (n, 10)
    """
    rng = np.random.default_rng(seed)
    X = GENE_LOWER + rng.random((n, N_GENES)) * (GENE_UPPER - GENE_LOWER)
    k = round(seeded_fraction * n)
    for i in range(k):
        ratio = float(np.exp(rng.uniform(math.log(0.5), math.log(4.0))))
        frac = float(rng.uniform(0.9, 1.0))
        X[i] = s_curve_genes(pitch, turn_radius, ratio, frac * turn_radius)
    return X


def _paper_algorithm(pop_size: int, sampling=None):
    from pymoo.algorithms.soo.nonconvex.ga import GA
    from pymoo.operators.crossover.pntx import TwoPointCrossover
    from pymoo.operators.mutation.gauss import GaussianMutation

    return GA(
        pop_size=pop_size,
        sampling=sampling,
        selection=RouletteWheelSelection(),
        crossover=TwoPointCrossover(prob=0.9),
        mutation=GaussianMutation(sigma=0.05, prob=0.1),
        survival=ElitistReplacement(n_elite=1),
        eliminate_duplicates=False,
    )


def _default_algorithm(pop_size: int, n_obj: int, sampling=None):
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.algorithms.soo.nonconvex.ga import GA
    from pymoo.operators.crossover.sbx import SBX
    from pymoo.operators.mutation.pm import PM

    if n_obj == 2:
        return NSGA2(
            pop_size=pop_size,
            sampling=sampling,
            crossover=SBX(prob=0.9, eta=15),
            mutation=PM(eta=20),
            eliminate_duplicates=True,
        )
    return GA(
        pop_size=pop_size,
        sampling=sampling,
        crossover=SBX(prob=0.9, eta=15),
        mutation=PM(eta=20),
        eliminate_duplicates=True,
    )


@dataclass(frozen=True)
class Progress:
    """What the per-generation callback receives.

    Attributes
    ----------
    generation, n_generations : int
        1-based generation and the total.
    best, mean : float
        Best and mean fitness of the feasible individuals in natural units (turn length in
        m for ``length``/``pareto``, admissible lead speed in m/s for ``speed``); NaN if none
        is feasible yet.
    n_feasible : int
    n_evaluations : int
        Evaluations so far.
    best_genes : tuple of floats
        Genes of the best individual (feasibility first), or () if unknown.
    """

    generation: int
    n_generations: int
    best: float
    mean: float
    n_feasible: int
    n_evaluations: int
    best_genes: tuple[float, ...]


def _natural(ctx: DesignContext, F: FloatArray) -> FloatArray:
    """Objective 0 in natural units (length m, or admissible speed m/s)."""
    return -F[:, 0] if ctx.objective == "speed" else F[:, 0]


class _Recorder(Callback):
    def __init__(self, ctx: DesignContext, n_gen: int, user: Callable[[Progress], Any] | None) -> None:
        super().__init__()
        self.ctx, self.n_gen, self.user = ctx, n_gen, user
        self.best: list[float] = []
        self.mean: list[float] = []
        self.genes: list[tuple[float, ...]] = []
        self.n_feasible: list[int] = []

    def notify(self, algorithm) -> None:
        pop = algorithm.pop
        F, cv, X = pop.get("F"), pop.get("CV")[:, 0], pop.get("X")
        feas = cv <= 0
        order = _feasibility_first_order(F, cv)
        nat = _natural(self.ctx, F)
        if feas.any():
            b = float(nat[order[0]])
            m = float(np.mean(nat[feas]))
        else:
            b = m = math.nan
        self.best.append(b)
        self.mean.append(m)
        self.genes.append(tuple(float(v) for v in X[order[0]]))
        self.n_feasible.append(int(feas.sum()))
        if self.user is not None:
            self.user(
                Progress(
                    generation=len(self.best),
                    n_generations=self.n_gen,
                    best=b,
                    mean=m,
                    n_feasible=int(feas.sum()),
                    n_evaluations=int(algorithm.evaluator.n_eval),
                    best_genes=self.genes[-1],
                )
            )


def _dominates(a: DesignEvaluation, b: DesignEvaluation) -> bool:
    """``a`` is shorter and at least as fast as ``b``, or faster and no longer (and feasible)."""
    if not a.feasible:
        return False
    return (a.length < b.length and a.admissible_speed >= b.admissible_speed) or (
        a.admissible_speed > b.admissible_speed and a.length <= b.length
    )


def _snapshot_generations(n: int, k: int = 6) -> list[int]:
    g = np.unique(np.round(np.geomspace(1, n, min(k, n))).astype(int))
    return [int(x) for x in g]


@dataclass(frozen=True)
class DesignResult:
    """Result of :func:`design_turnaround`.

    Attributes
    ----------
    best : DesignEvaluation
        The chosen design, re-verified exactly.
    best_fast : FastEvaluation
        Its fast evaluation (the GA's view).
    baseline : DesignEvaluation
        The two-arc S-curve (k = 2, R' = R), evaluated exactly the same way.
    baseline_fast : FastEvaluation
    verified : tuple of DesignEvaluation
        Every candidate verified exactly (best first as chosen).
    history_best, history_mean : tuple of floats
        Best and mean feasible fitness per generation (natural units, see :class:`Progress`).
    history_feasible : tuple of ints
        Feasible individuals per generation.
    generation_best : tuple of tuples
        Best genes of every generation.
    snapshots : tuple of (int, ndarray (M, 2))
        Best curve of several generations (the paper's Fig. 8).
    front : ndarray, shape (K, 2) or None
        ``pareto``: the feasible non-dominated ``(length m, admissible speed m/s)`` of the last
        population (fast evaluation).
    settings : dict
        Inputs of the run.
    n_evaluations : int
    """

    best: DesignEvaluation
    best_fast: FastEvaluation
    baseline: DesignEvaluation
    baseline_fast: FastEvaluation
    verified: tuple[DesignEvaluation, ...]
    history_best: tuple[float, ...]
    history_mean: tuple[float, ...]
    history_feasible: tuple[int, ...]
    generation_best: tuple[tuple[float, ...], ...]
    snapshots: tuple[tuple[int, FloatArray], ...] = field(repr=False)
    front: FloatArray | None = field(repr=False)
    settings: dict = field(repr=False)
    n_evaluations: int = 0

    @property
    def dominates_baseline(self) -> bool:
        """Whether the best design dominates the S-curve (exact values)."""
        return _dominates(self.best, self.baseline)

    def summary(self) -> dict:
        """Plain-number summary (the ``--json`` object)."""

        def finite(x):
            return None if not math.isfinite(x) else x

        return {
            "settings": dict(self.settings),
            "best": {**self.best.summary(), "design": self.best.design.summary()},
            "best_fast": {
                "length_m": self.best_fast.length,
                "peak_ratio": self.best_fast.peak_ratio,
                "min_clearance_m": self.best_fast.min_clearance,
            },
            "baseline_s_curve": self.baseline.summary(),
            "dominates_baseline": self.dominates_baseline,
            "history": {
                "best": [finite(x) for x in self.history_best],
                "mean": [finite(x) for x in self.history_mean],
                "feasible": list(self.history_feasible),
            },
            "n_evaluations": self.n_evaluations,
            "n_verified": len(self.verified),
        }


@functools.lru_cache(maxsize=8)
def _verified_baseline(pitch, turn_radius, formation, speed_limit, lead_speed, scan_step) -> DesignEvaluation:
    """Exact evaluation of the S-curve baseline (memoised: a pure function of its arguments)."""
    return verify_design(
        s_curve_design(pitch, turn_radius),
        formation,
        speed_limit=speed_limit,
        lead_speed=lead_speed,
        scan_step=scan_step,
    )


def _check_int(name: str, value: Any, lo: int) -> int:
    if isinstance(value, bool) or int(value) != value or value < lo:
        raise InputError(name, f"an integer >= {lo}", value)
    return int(value)


def design_turnaround(
    formation: Formation | None = None,
    *,
    pitch: float = 1.7,
    turn_radius: float = 4.5,
    speed_limit: float = 2.0,
    lead_speed: float = 1.0,
    objective: str = "length",
    algorithm: str = "paper",
    population: int = 1000,
    generations: int = 50,
    seed: int = 0,
    callback: Callable[[Progress], Any] | None = None,
    map_fn: MapFn | None = None,
    n_verify: int = 3,
    scan_step: float = 0.1,
    clearance_margin: float = 0.0,
    region_margin: float = 1.0,
    n_steady: int = 32,
    table_step: float = 0.1,
    seeded_fraction: float = 0.1,
    workers: int = 1,
) -> DesignResult:
    """Design a turnaround curve with a genetic algorithm (pymoo) and verify it exactly.

    Parameters
    ----------
    formation : Formation, optional
        Default: the 223-agent echelon (bodies 1.. must be identical).
    pitch, turn_radius : float, default 1.7, 4.5
        m.
    speed_limit : float, default 2
        Largest handle speed (m/s).
    lead_speed : float, default 1
        Lead speed at which every handle must stay under the limit (m/s).
    objective : {"length", "speed", "pareto"}
        Minimise the turn length, maximise the admissible lead speed, or both (NSGA-II
        front; with ``algorithm="paper"`` the paper's GA is single-objective, so
        ``pareto`` always uses NSGA-II).
    algorithm : {"paper", "default"}
        ``paper``: roulette-wheel selection, two-point crossover (p = 0.9), Gaussian
        mutation (σ = 5 % of the range, p = 0.1 per gene), generational replacement with
        one elite. ``default``: pymoo's GA (binary tournament on feasibility first, SBX
        η = 15, polynomial mutation η = 20, (μ + λ) survival) or NSGA-II.
    population : int, default 1000
        >= 2.
    generations : int, default 50
        >= 1 (the initial population is generation 1).
    seed : int, default 0
        Same seed → the same result, bit for bit (the evaluation is deterministic).
    callback : callable, optional
        Called with a :class:`Progress` after every generation.
    map_fn : callable, optional
        ``map_fn(func, chunks)`` evaluating population chunks (order-preserving), e.g.
        ``ProcessPoolExecutor(2).map``; default in process.
    n_verify : int, default 3
        Best distinct candidates (fast, feasibility first) verified exactly; the best
        exactly feasible one is returned.
    scan_step : float, default 0.1
        Lead-travel step of the exact clearance scan (m).
    clearance_margin, region_margin, n_steady, table_step
        See :func:`make_context`.
    workers : int, default 1
        With ``workers > 1`` and no ``map_fn``, chunks are evaluated in a
        :class:`concurrent.futures.ProcessPoolExecutor` of that many processes (the
        result is bit for bit the same as in process).
    seeded_fraction : float, default 0.1
        Fraction of the initial population that are S-curve variants
        (:func:`initial_population`); 0 for a purely random start as in the paper.

    Returns
    -------
    DesignResult

    Raises
    ------
    InputError
        ``population < 2``, ``generations < 1``, an unknown objective or algorithm, or
        another parameter out of range.
    """
    from pymoo.optimize import minimize

    pop = _check_int("population", population, 2)
    gens = _check_int("generations", generations, 1)
    n_verify = _check_int("n_verify", n_verify, 1)
    seed = _check_int("seed", seed, 0)
    if objective not in _OBJECTIVES:
        raise InputError("objective", "one of 'length', 'speed', 'pareto'", objective)
    if algorithm not in _ALGORITHMS:
        raise InputError("algorithm", "one of 'paper', 'default'", algorithm)
    formation = bench_dragon() if formation is None else formation
    ctx = make_context(
        formation,
        pitch=pitch,
        turn_radius=turn_radius,
        speed_limit=speed_limit,
        lead_speed=lead_speed,
        objective=objective,
        clearance_margin=clearance_margin,
        region_margin=region_margin,
        n_steady=n_steady,
        table_step=table_step,
    )
    workers = _check_int("workers", workers, 1)
    if workers > 1 and map_fn is None:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(workers) as pool:
            return design_turnaround(
                formation,
                pitch=pitch,
                turn_radius=turn_radius,
                speed_limit=speed_limit,
                lead_speed=lead_speed,
                objective=objective,
                algorithm=algorithm,
                population=population,
                generations=generations,
                seed=seed,
                callback=callback,
                map_fn=pool.map,
                n_verify=n_verify,
                scan_step=scan_step,
                clearance_margin=clearance_margin,
                region_margin=region_margin,
                n_steady=n_steady,
                table_step=table_step,
                seeded_fraction=seeded_fraction,
            )
    problem = DesignProblem(ctx, map_fn)
    X0 = initial_population(pop, seed, pitch=ctx.pitch, turn_radius=ctx.turn_radius, seeded_fraction=seeded_fraction)
    if algorithm == "paper" and ctx.n_objectives == 1:
        alg = _paper_algorithm(pop, X0)
    else:
        alg = _default_algorithm(pop, ctx.n_objectives, X0)
    rec = _Recorder(ctx, gens, callback)
    res = minimize(problem, alg, ("n_gen", gens), seed=seed, callback=rec, verbose=False, save_history=False)
    final = res.algorithm.pop
    F, cv, X = final.get("F"), final.get("CV")[:, 0], final.get("X")
    front = None
    if ctx.n_objectives == 2:
        from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

        feas = np.flatnonzero(cv <= 0)
        if feas.size:
            nd = feas[NonDominatedSorting().do(F[feas], only_non_dominated_front=True)]
            nd = nd[np.argsort(F[nd, 0], kind="stable")]
            front = np.column_stack((F[nd, 0], -F[nd, 1]))
            pick = np.unique(np.round(np.linspace(0, nd.size - 1, min(n_verify, nd.size))).astype(int))
            order = nd[pick]
        else:
            order = np.argsort(cv, kind="stable")
    else:
        order = _feasibility_first_order(F, cv)
    cands: list[FloatArray] = []
    for i in order:
        if not any(np.array_equal(X[i], c) for c in cands):
            cands.append(X[i])
        if len(cands) >= n_verify:
            break
    vopts = {"speed_limit": ctx.speed_limit, "lead_speed": ctx.lead_speed, "scan_step": scan_step}
    verified = [
        verify_design(decode(c, pitch=ctx.pitch, turn_radius=ctx.turn_radius), formation, **vopts) for c in cands
    ]
    feasible = [v for v in verified if v.feasible]
    if feasible:
        if objective == "speed":
            best = max(feasible, key=lambda v: v.admissible_speed)
        else:
            best = min(feasible, key=lambda v: v.length)
    else:
        best = verified[0]
    base_design = s_curve_design(ctx.pitch, ctx.turn_radius)
    baseline = _verified_baseline(ctx.pitch, ctx.turn_radius, formation, ctx.speed_limit, ctx.lead_speed, scan_step)
    if objective == "pareto":
        dom = [v for v in feasible if _dominates(v, baseline)]
        if dom:
            best = min(dom, key=lambda v: v.length)
    snaps = tuple(
        (g, decode(rec.genes[g - 1], pitch=ctx.pitch, turn_radius=ctx.turn_radius).polyline(300))
        for g in _snapshot_generations(len(rec.genes))
    )
    settings = {
        "pitch_m": ctx.pitch,
        "turn_radius_m": ctx.turn_radius,
        "speed_limit_mps": ctx.speed_limit,
        "lead_speed_mps": ctx.lead_speed,
        "objective": objective,
        "algorithm": algorithm,
        "population": pop,
        "generations": gens,
        "seed": seed,
    }
    return DesignResult(
        best=best,
        best_fast=fast_evaluate(best.design, ctx),
        baseline=baseline,
        baseline_fast=fast_evaluate(base_design, ctx),
        verified=tuple([best] + [v for v in verified if v is not best]),
        history_best=tuple(rec.best),
        history_mean=tuple(rec.mean),
        history_feasible=tuple(rec.n_feasible),
        generation_best=tuple(rec.genes),
        snapshots=snaps,
        front=front,
        settings=settings,
        n_evaluations=int(problem.n_evaluated),
    )
