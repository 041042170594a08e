"""Geometry of the turn: coil in, an S-curve of two tangent arcs, coil out.

The in-spiral is the clockwise Archimedean spiral ``r = bθ`` (``b = pitch/2π``,
point ``bθ(cos θ, sin θ)``) travelled inward (θ decreasing). The out-spiral is the
in-spiral rotated by π about the origin (central symmetry), travelled outward, so
it turns counter-clockwise.

The S-curve (the paper's Section IV A–B) starts at the entry point
``P`` on the in-spiral, at radius ``R'`` (the turning radius ``R`` by default),
with travel tangent ``T`` and the unit normal ``N ⟂ T`` on the centre side
(``N·P < 0``). The exit point is ``−P``, where the out-spiral has the same travel
tangent ``T``. Two arcs with radii ``r1 = k r2`` and centres ``C1 = P + r1 N``,
``C2 = −P − r2 N`` touch when ``|C1 − C2| = r1 + r2``, which gives

    r2 = −|P|² / ((k + 1)(P·N)),     r1 + r2 = −|P|² / (P·N) = √(R'² + b²).

Arc 1 turns clockwise about ``C1`` from ``P`` to the join point
``J = (r2 C1 + r1 C2)/(r1 + r2)``, arc 2 counter-clockwise about ``C2`` from ``J``
to ``−P``; both sweep the same angle φ.

**The length does not depend on k.** With ``D = r1 + r2``, the direction of the
line of centres ``u = (C2 − C1)/D = −2P/D − N`` depends on ``k`` only through
``D``, and ``D = −|P|²/(P·N)`` does not depend on ``k``. Arc 1 turns clockwise from
``−N`` (the direction ``P − C1``) to ``u`` (the direction ``J − C1``), through φ;
rotating both by π, arc 2 turns counter-clockwise from ``−u`` (``J − C2``) to ``N``
(``−P − C2``) through the same φ. So φ and the length ``(r1 + r2)φ = Dφ`` are the
same for every ``k > 0``; only the split of the length between the arcs changes.

The S-curve always stays inside the circle of radius ``R'`` (``|Γ|`` is largest at
``P`` and ``−P``), hence inside the turning circle for any ``R' <= R``; this is
checked numerically and reported as :attr:`Turnaround.max_radius`.

A formation can traverse the turn only if its longest link fits as a chord of the
tighter arc, ``2 min(r1, r2) > L``: otherwise the rigid-link speed formula becomes
singular. With ``min(r1, r2) = min(k, 1) √(R'² + b²)/(k + 1)`` this gives the
bound :func:`minimum_turn_radius`, which the studies enforce.

The entry frame (:func:`entry_frame`), the spiral legs on either side of a turn
(:func:`spiral_legs`) and the largest radius of an arc (:func:`arc_max_radius`) are
shared with the genetic designer (:mod:`coilpath.turn.design`), whose curves start
and end at the same points with the same tangents.

Examples
--------
>>> turn = s_curve(1.7)
>>> round(turn.length, 6), [round(r, 6) for r in turn.radii]
(13.621245, [3.005418, 1.502709])
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..checks import check_finite, check_positive
from ..errors import InputError
from ..paths import (
    ArchimedeanSpiral,
    CircularArc,
    CompositePath,
    check_length,
    spiral_arc_length,
    spiral_arc_length_inverse,
)

__all__ = [
    "Turnaround",
    "arc_max_radius",
    "check_turn",
    "entry_frame",
    "minimum_turn_radius",
    "s_curve",
    "spiral_legs",
    "turn_polylines",
    "turnaround_path",
]

Vec = tuple[float, float]


@dataclass(frozen=True)
class Turnaround:
    """Geometry of one S-curve turnaround (all lengths in m, angles in rad).

    Attributes
    ----------
    pitch : float
        Spiral pitch ``p`` (m).
    turn_radius : float
        Radius ``R`` of the turning circle (m).
    ratio : float
        ``k = r1 / r2``.
    entry_radius : float
        Radius ``R' <= R`` of the entry point (m).
    theta_entry : float
        Spiral angle of the entry point on the in-spiral, ``R'/b`` (rad).
    entry, exit : tuple of 2 floats
        Entry point ``P`` and exit point ``−P`` (m).
    tangent : tuple of 2 floats
        Unit travel tangent ``T`` at both the entry and the exit.
    normal : tuple of 2 floats
        Unit normal ``N`` at the entry, on the centre side (``N·P < 0``).
    centres : tuple of two points
        ``C1`` and ``C2`` (m).
    radii : tuple of 2 floats
        ``r1`` and ``r2`` (m), ``r1 = k r2``.
    join : tuple of 2 floats
        Tangent point of the two arcs (m).
    sweeps : tuple of 2 floats
        Signed sweeps of arc 1 and arc 2 (rad, positive counter-clockwise): ``(−φ, +φ)``.
    arc_lengths : tuple of 2 floats
        ``r1 φ`` and ``r2 φ`` (m).
    length : float
        ``(r1 + r2) φ`` (m).
    max_radius : float
        Largest distance of the S-curve from the origin (m).
    inside : bool
        Whether the S-curve stays inside the turning circle, ``max_radius <= R``
        (to 1e-12 relative).

    Examples
    --------
    >>> t = s_curve(1.7)
    >>> [round(s, 6) for s in t.joints], t.summary()["radii_m"] == list(t.radii)
    ([0.0, 9.08083, 13.621245], True)
    """

    pitch: float
    turn_radius: float
    ratio: float
    entry_radius: float
    theta_entry: float
    entry: Vec
    exit: Vec
    tangent: Vec
    normal: Vec
    centres: tuple[Vec, Vec]
    radii: Vec
    join: Vec
    sweeps: Vec
    arc_lengths: Vec
    length: float
    max_radius: float
    inside: bool

    @property
    def sweep(self) -> float:
        """Common sweep angle φ of both arcs (rad)."""
        return abs(self.sweeps[1])

    @property
    def s_join(self) -> float:
        """Arc-length coordinate of the join point on :func:`turnaround_path` (m); s = 0 at the entry."""
        return self.arc_lengths[0]

    @property
    def s_exit(self) -> float:
        """Arc-length coordinate of the exit point on :func:`turnaround_path` (m)."""
        return self.arc_lengths[0] + self.arc_lengths[1]

    @property
    def joints(self) -> tuple[float, float, float]:
        """Arc-length coordinates of the entry, join and exit (m)."""
        return (0.0, self.s_join, self.s_exit)

    def path(self, before: float, after: float) -> CompositePath:
        """:func:`turnaround_path` of this turn: the turn path the traversal engine places a formation on."""
        return turnaround_path(self, before, after)

    def summary(self) -> dict:
        """Plain-number summary (m, rad)."""
        return {
            "length_m": self.length,
            "radii_m": list(self.radii),
            "entry_m": list(self.entry),
            "exit_m": list(self.exit),
            "join_m": list(self.join),
            "centres_m": [list(c) for c in self.centres],
            "sweeps_rad": list(self.sweeps),
            "entry_radius_m": self.entry_radius,
            "max_radius_m": self.max_radius,
        }


def arc_max_radius(center: Vec, radius: float, start_angle: float, sweep: float) -> float:
    """Largest distance from the origin of a circular arc.

    The distance ``|C + r e(a)|`` is largest at an end of the arc or where ``e(a)``
    points along ``C``, if the arc passes that angle.

    Parameters
    ----------
    center : tuple of 2 floats
        Centre ``C`` (m).
    radius : float
        Radius ``r`` (m).
    start_angle : float
        Angle of the first point seen from the centre (rad).
    sweep : float
        Signed sweep (rad, positive counter-clockwise).

    Returns
    -------
    float
        m.

    Examples
    --------
    >>> import math
    >>> arc_max_radius((1.0, 0.0), 1.0, -math.pi / 2, math.pi)  # passes (2, 0)
    2.0
    >>> round(arc_max_radius((1.0, 0.0), 1.0, math.pi / 2, math.pi / 2), 12)  # from (1, 1) to (0, 0)
    1.414213562373
    """
    c = np.asarray(center, dtype=float)
    ends = [start_angle, start_angle + sweep]
    best = max(float(np.hypot(c[0] + radius * math.cos(a), c[1] + radius * math.sin(a))) for a in ends)
    ac = math.atan2(c[1], c[0])  # |Γ| is largest where e(a) points along C
    lo = min(start_angle, start_angle + sweep)
    off = (ac - lo) % (2.0 * math.pi)
    if off <= abs(sweep):
        best = max(best, float(np.hypot(c[0], c[1])) + radius)
    return best


def entry_frame(pitch: float, entry_radius: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Entry point, travel tangent and spiral angle of a turn entered at radius ``entry_radius``.

    The in-spiral ``r = bθ`` (``b = pitch/2π``) is travelled inward, so the unit
    travel tangent is ``−dΓ/dθ / |dΓ/dθ|``. No argument checks: :func:`s_curve` and
    :func:`coilpath.turn.design.decode` validate first.

    Parameters
    ----------
    pitch : float
        Spiral pitch (m), > 0.
    entry_radius : float
        ``R'`` (m), > 0.

    Returns
    -------
    point : ndarray, shape (2,)
        ``P`` (m).
    tangent : ndarray, shape (2,)
        Unit travel tangent ``T`` at ``P``.
    theta : float
        Spiral angle of ``P``, ``R'/b`` (rad).

    Examples
    --------
    >>> P, T, th = entry_frame(1.7, 4.5)
    >>> [round(float(v), 6) for v in P], round(th, 6)
    ([-2.711856, -3.591078], 16.631961)
    """
    b = pitch / (2.0 * math.pi)
    th = entry_radius / b
    c, s = math.cos(th), math.sin(th)
    P = np.array([entry_radius * c, entry_radius * s])
    # Travel (θ decreasing) tangent: −dΓ/dθ = −b((cos θ, sin θ) + θ(−sin θ, cos θ)).
    T = -np.array([c - th * s, s + th * c])
    T /= math.hypot(T[0], T[1])
    return P, T, th


def _check_link_fits(pitch: float, ratio: float, entry_radius: float, name: str, link: float) -> None:
    bound = minimum_turn_radius(pitch, ratio, link)
    if entry_radius < bound:
        raise InputError(
            name,
            f">= {bound:.6f} m for pitch {pitch:g} m and ratio {ratio:g}: the tighter arc, radius "
            f"min(k, 1)·√(R² + b²)/(k + 1), must hold the longest link ({link:g} m) as a chord",
            entry_radius,
        )


def check_turn(turn: Turnaround | None, link: float | None = None) -> Turnaround:
    """``turn`` if it is a :class:`Turnaround` (default: the paper's contest S-curve) whose arcs hold ``link``.

    The studies of a turn take the turn as one argument; this is their check of it.

    Parameters
    ----------
    turn : Turnaround or None
        ``None`` gives ``s_curve(1.7, 4.5, 2.0)``, the contest's turn.
    link : float, optional
        Longest link of the formation that will traverse the turn (m): the entry radius
        must be at least :func:`minimum_turn_radius` for it, as in :func:`s_curve`.

    Returns
    -------
    Turnaround
        ``turn`` itself (or the contest's), checked.

    Raises
    ------
    InputError
        ``turn`` is not a Turnaround (field ``turn``), or its tighter arc cannot hold the
        link (field ``turn_radius``, or ``entry_radius`` when the entry radius is not R).

    Examples
    --------
    >>> round(check_turn(None).length, 6)
    13.621245
    >>> check_turn(s_curve(1.7, 4.5, 2.0, 1.0), link=1.65)
    Traceback (most recent call last):
    ...
    coilpath.errors.InputError: entry_radius = 1.0 is out of range: allowed >= 2.460167 m ...as a chord
    """
    if turn is None:
        turn = s_curve(1.7, 4.5, 2.0)
    elif not isinstance(turn, Turnaround):
        raise InputError("turn", "a Turnaround (coilpath.turn.geometry.s_curve)", type(turn).__name__)
    if link is not None:
        name = "turn_radius" if turn.entry_radius == turn.turn_radius else "entry_radius"
        _check_link_fits(turn.pitch, turn.ratio, turn.entry_radius, name, link)
    return turn


def _check_ratio(ratio: float) -> float:
    # k = r1/r2 within 1e-9 … 1e9: beyond, one arc is below the float resolution of the other.
    k = check_positive("ratio", ratio)
    if not 1e-9 <= k <= 1e9:
        raise InputError("ratio", "[1e-09, 1e+09] (r1/r2)", ratio)
    return k


def minimum_turn_radius(pitch: float, ratio: float, link: float) -> float:
    """Smallest entry radius for which a link of length ``link`` fits on the tighter arc.

    The S-curve from entry radius ``R'`` has ``min(r1, r2) = min(k, 1)√(R'² + b²)/(k + 1)``;
    a formation traverses it with finite speeds only if ``2 min(r1, r2) > L``.

    Parameters
    ----------
    pitch : float
        Spiral pitch (m), > 0.
    ratio : float
        ``k = r1/r2``, > 0.
    link : float
        Longest link of the formation (m), > 0.

    Returns
    -------
    float
        The bound (m); 0 when every entry radius works.

    Examples
    --------
    >>> round(minimum_turn_radius(1.7, 2.0, 3.0), 6)
    4.491859
    >>> minimum_turn_radius(1.7, 1.0, 0.1)
    0.0
    """
    b = check_length("pitch", pitch) / (2.0 * math.pi)
    k = _check_ratio(ratio)
    L = check_length("link", link)
    d_min = L * (k + 1.0) / (2.0 * min(k, 1.0))  # required r1 + r2
    return math.sqrt(max(d_min * d_min - b * b, 0.0))


def s_curve(
    pitch: float,
    turn_radius: float = 4.5,
    ratio: float = 2.0,
    entry_radius: float | None = None,
    *,
    link: float | None = None,
    require_inside: bool = True,
) -> Turnaround:
    """Construct the two-arc S-curve between the in-spiral and the out-spiral.

    Parameters
    ----------
    pitch : float
        Spiral pitch ``p`` (m), > 0.
    turn_radius : float, default 4.5
        Turning-circle radius ``R`` (m), > 0.
    ratio : float, default 2
        ``k = r1/r2`` (radius of the first arc over the second), > 0.
    entry_radius : float, optional
        Radius ``R'`` of the entry point on the in-spiral (m), in ``(0, R]``; default ``R``.
    link : float, optional
        Longest link of the formation that will traverse the turn (m). When given,
        the entry radius must be at least :func:`minimum_turn_radius` so that the
        link fits as a chord of the tighter arc.
    require_inside : bool, default True
        Raise if the S-curve leaves the turning circle (it never does for ``R' <= R``;
        the check guards the construction).

    Returns
    -------
    Turnaround

    Raises
    ------
    InputError
        ``pitch <= 0``, ``turn_radius <= 0``, ``ratio <= 0``, ``entry_radius`` outside
        ``(0, R]``, an entry (or turning) radius below :func:`minimum_turn_radius`
        when ``link`` is given, or (with ``require_inside``) an S-curve outside the
        turning circle.

    Examples
    --------
    >>> turn = s_curve(1.7, 4.5, 2.0)
    >>> round(turn.length, 6), round(turn.sweep, 6), turn.inside
    (13.621245, 3.021487, True)
    >>> round(s_curve(1.7, 4.5, 2.0, 4.3).length, 6)  # a smaller entry radius: a shorter turn
    12.994081
    """
    p = check_length("pitch", pitch)
    R = check_length("turn_radius", turn_radius)
    k = _check_ratio(ratio)
    if entry_radius is None:
        Re = R
    else:
        Re = check_finite("entry_radius", entry_radius)
        if not 0.0 < Re <= R:
            raise InputError("entry_radius", f"(0, {R:g}] m (inside the turning circle, R = turn_radius)", entry_radius)
    if Re < 1e-9:
        raise InputError("entry_radius", "[1e-09, turn_radius] m", entry_radius)
    if link is not None:
        _check_link_fits(p, k, Re, "turn_radius" if entry_radius is None else "entry_radius", link)
    P, T, th = entry_frame(p, Re)
    N = np.array([T[1], -T[0]])  # right-hand normal: the centre side of a clockwise spiral
    pn = float(P @ N)
    if not pn < 0:  # pragma: no cover - impossible for θ > 0
        raise InputError("entry_radius", "> 0 m (the normal must point to the centre side)", Re)
    D = -float(P @ P) / pn  # r1 + r2, independent of k
    r2 = D / (k + 1.0)
    r1 = k * r2
    C1 = P + r1 * N
    C2 = -P - r2 * N
    J = (r2 * C1 + r1 * C2) / D
    u = (C2 - C1) / float(np.hypot(*(C2 - C1)))
    a = -N
    phi = math.atan2(-(a[0] * u[1] - a[1] * u[0]), float(a @ u)) % (2.0 * math.pi)
    a1 = math.atan2(-N[1], -N[0])
    a2 = math.atan2(-u[1], -u[0])
    rmax = max(arc_max_radius(C1, r1, a1, -phi), arc_max_radius(C2, r2, a2, phi))
    inside = rmax <= R * (1.0 + 1e-12)
    if require_inside and not inside:  # pragma: no cover - guarded by the geometry (see module notes)
        raise InputError(
            "entry_radius", f"an entry radius whose S-curve stays inside R = {R:g} m (it reaches {rmax:.6g} m)", Re
        )

    def vec(v: np.ndarray) -> Vec:
        return (float(v[0]), float(v[1]))

    return Turnaround(
        pitch=p,
        turn_radius=R,
        ratio=k,
        entry_radius=Re,
        theta_entry=th,
        entry=vec(P),
        exit=vec(-P),
        tangent=vec(T),
        normal=vec(N),
        centres=(vec(C1), vec(C2)),
        radii=(r1, r2),
        join=vec(J),
        sweeps=(-phi, phi),
        arc_lengths=(r1 * phi, r2 * phi),
        length=D * phi,
        max_radius=rmax,
        inside=bool(inside),
    )


def spiral_legs(pitch: float, theta_entry: float, before: float, after: float):
    """The in-spiral up to a turn's entry and the out-spiral from its exit.

    The in-spiral runs from ``before`` metres of arc outside the entry point
    (spiral angle ``theta_entry``) inward to it; the out-spiral (the in-spiral rotated
    by π) from the exit point outward for ``after`` metres.

    Parameters
    ----------
    pitch : float
        Spiral pitch (m), > 0.
    theta_entry : float
        Spiral angle of the entry point (rad), > 0.
    before, after : float
        Arc lengths of the two legs (m), > 0.

    Returns
    -------
    spiral_in, spiral_out : ArchimedeanSpiral

    Raises
    ------
    InputError
        ``before`` or ``after`` not positive, or so long that its spiral angle is not a
        finite number.

    Examples
    --------
    >>> spiral_in, spiral_out = spiral_legs(1.7, 16.6, 10.0, 20.0)
    >>> round(spiral_in.length, 9), round(spiral_out.length, 9)
    (10.0, 20.0)
    """
    before = check_positive("before", before, "m")
    after = check_positive("after", after, "m")
    b = pitch / (2.0 * math.pi)
    S0 = float(spiral_arc_length(theta_entry, b))
    ends = []
    for name, extent in (("before", before), ("after", after)):
        try:
            ends.append(float(spiral_arc_length_inverse(S0 + extent, b)))
        except InputError:  # beyond the float range: no spiral angle that far out
            raise InputError(name, "an arc length whose spiral angle is a finite number (m)", extent) from None
    th_in, th_out = ends
    spiral_in = ArchimedeanSpiral(pitch, th_in, theta_entry, clockwise=True)
    spiral_out = ArchimedeanSpiral(pitch, theta_entry, th_out, clockwise=False, rotation=math.pi)
    return spiral_in, spiral_out


def turnaround_path(turn: Turnaround, before: float, after: float) -> CompositePath:
    """The whole coil-in / S-curve / coil-out path as one composite path.

    Segments: in-spiral (from ``before`` metres of arc outside the entry point, inward
    to ``P``), arc 1, arc 2, out-spiral (from ``−P`` outward for ``after`` metres).
    Arc length ``s = 0`` at the entry point; the join is at ``turn.s_join`` and the
    exit at ``turn.s_exit``. All segments are polar, so evaluation is vectorised.

    Parameters
    ----------
    turn : Turnaround
    before : float
        Arc length of in-spiral before the entry (m), > 0; e.g. the formation's
        total link length plus the lead's travel before the entry, with some slack.
    after : float
        Arc length of out-spiral after the exit (m), > 0.

    Returns
    -------
    CompositePath
        ``s`` in ``[−before, turn.length + after]`` (to rounding).

    Examples
    --------
    >>> path = turnaround_path(s_curve(1.7), 30.0, 30.0)
    >>> len(path.segments), round(path.s_min, 9), [round(float(j), 6) for j in path.joints]
    (4, -30.0, [0.0, 9.08083, 13.621245])
    """
    if not isinstance(turn, Turnaround):
        raise InputError("turn", "a Turnaround (see s_curve)", type(turn).__name__)
    spiral_in, spiral_out = spiral_legs(turn.pitch, turn.theta_entry, before, after)
    (c1, c2), (r1, r2) = turn.centres, turn.radii
    N, J = turn.normal, turn.join
    arc1 = CircularArc(c1, r1, math.atan2(-N[1], -N[0]), turn.sweeps[0])
    arc2 = CircularArc(c2, r2, math.atan2(J[1] - c2[1], J[0] - c2[0]), turn.sweeps[1])
    return CompositePath([spiral_in, arc1, arc2, spiral_out], s_start=-spiral_in.length)


def turn_polylines(turn: Turnaround, before: float = 30.0, after: float = 30.0) -> dict:
    """Plain geometry of a turn for drawing: its points, centres and sampled pieces.

    Parameters
    ----------
    turn : Turnaround
    before, after : float, default 30
        Arc lengths of in-spiral and out-spiral drawn (m), > 0.

    Returns
    -------
    dict
        ``turn_radius`` (m), ``entry``, ``exit``, ``join`` (2,), ``centres`` (2, 2),
        ``radii`` (2,) as arrays (m); ``arc1_xy``, ``arc2_xy`` (200 points each),
        ``in_spiral_xy``, ``out_spiral_xy`` (400 points each), shape (n, 2) (m), evenly
        spaced in arc length; ``length`` (m).

    Examples
    --------
    >>> g = turn_polylines(s_curve(1.7))
    >>> g["arc1_xy"].shape, g["in_spiral_xy"].shape, round(g["length"], 6)
    ((200, 2), (400, 2), 13.621245)
    >>> bool(np.allclose(g["arc1_xy"][-1], g["join"]))
    True
    """
    path = turnaround_path(turn, before, after)
    j = path.joints  # entry (0), join, exit
    return {
        "turn_radius": turn.turn_radius,
        "entry": np.asarray(turn.entry),
        "exit": np.asarray(turn.exit),
        "centres": np.asarray(turn.centres),
        "radii": np.asarray(turn.radii),
        "join": np.asarray(turn.join),
        "arc1_xy": path.point(np.linspace(j[0], j[1], 200)),
        "arc2_xy": path.point(np.linspace(j[1], j[2], 200)),
        "in_spiral_xy": path.point(np.linspace(path.s_min, j[0], 400)),
        "out_spiral_xy": path.point(np.linspace(j[2], path.s_max, 400)),
        "length": turn.length,
    }
