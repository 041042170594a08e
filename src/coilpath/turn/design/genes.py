"""Genes of the turnaround designer: a 10-gene space of tangent curves and its decoding.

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
composite path of a design is evaluated on the fast vectorised code path. A
:class:`Design` is a turn curve of the traversal engine (:mod:`coilpath.turn.traversal`):
it has ``path(before, after)`` and ``s_exit``.

Examples
--------
>>> d = s_curve_design()
>>> round(d.length, 6), d.n_via, len(d.segments)
(13.621245, 2, 6)
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...checks import check_positive
from ...errors import CoilpathError, InputError
from ...paths import CircularArc, CompositePath
from ..geometry import arc_max_radius, entry_frame, s_curve, spiral_legs

__all__ = [
    "GENE_LOWER",
    "GENE_NAMES",
    "GENE_UPPER",
    "N_GENES",
    "Design",
    "decode",
    "s_curve_design",
    "s_curve_genes",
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


def _arc_to(a: np.ndarray, t: np.ndarray, e: np.ndarray) -> CircularArc | None:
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

    Examples
    --------
    >>> d = decode([0.87, 0.3, -0.2, 2.9, 0.9, -0.2, -0.8, -1.2, 1.8, 0.5])
    >>> d.n_via, len(d.segments), d.inside, round(d.length, 6) == round(d.s_exit, 6)
    (2, 6, True, True)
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

    @property
    def s_exit(self) -> float:
        """Arc-length coordinate of the exit ``−P`` on :meth:`path` (m): the length."""
        return self.length

    def path(self, before: float, after: float) -> CompositePath:
        """In-spiral (``before`` m of arc up to ``P``) + the curve + out-spiral (``after`` m from ``−P``).

        ``s = 0`` at ``P``; the exit ``−P`` is at ``s = length``.
        """
        spiral_in, spiral_out = spiral_legs(self.pitch, self.theta_entry, before, after)
        return CompositePath([spiral_in, *self.segments, spiral_out], s_start=-spiral_in.length)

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

    Examples
    --------
    >>> d = decode(s_curve_genes())
    >>> round(d.length, 6), round(d.max_radius, 9)
    (13.621245, 4.5)
    >>> decode(GENE_UPPER + 1.0)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    coilpath.errors.InputError: genes[0] (entry_radius_fraction) = 2.0 is out of range: allowed [0.6, 1]
    """
    g = _check_genes(genes)
    p = check_positive("pitch", pitch, "m")
    R = check_positive("turn_radius", turn_radius, "m")
    Re = g[0] * R
    P, T, th = entry_frame(p, Re)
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
        max_radius=max(arc_max_radius(s.center, s.radius, s.start_angle, s.sweep) for s in segs),
    )


def s_curve_genes(pitch: float = 1.7, turn_radius: float = 4.5, ratio: float = 2.0, entry_radius=None) -> FloatArray:
    """Genes whose decoded curve is the two-arc S-curve of :func:`coilpath.turn.geometry.s_curve`.

    Via point 1 lies on arc 1 and via point 2 on arc 2, each a quarter of the common
    sweep from the join; the middle biarc then has ``d1/d2 = r1/r2 = k`` and the outer
    ones (single circles) ``d1/d2 = 1``.

    Returns
    -------
    ndarray, shape (10,)

    Examples
    --------
    >>> g = s_curve_genes(ratio=2.0)
    >>> round(float(g[0]), 6), round(float(g[8]), 6)  # R'/R, and ln k on the middle biarc
    (1.0, 0.693147)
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
    """The S-curve as a :class:`Design` (decoded from :func:`s_curve_genes`).

    Examples
    --------
    >>> sorted({round(s.radius, 6) for s in s_curve_design().segments})  # the six arcs lie on the two circles
    [1.502709, 3.005418]
    """
    return decode(s_curve_genes(pitch, turn_radius, ratio, entry_radius), pitch=pitch, turn_radius=turn_radius)
