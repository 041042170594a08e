"""The traversal engine: a formation placed along any turn path, its speed peak and its clearance.

A *turn path* is a composite path whose first segment is the in-spiral (ending at
the entry point, ``s = 0``) and whose last segment is the out-spiral (starting at
the exit, ``s = s_exit``); anything may lie between them. The S-curve
(:class:`~coilpath.turn.geometry.Turnaround`) and every design of the genetic
designer (:class:`~coilpath.turn.design.Design`) are turn curves: they give their
turn path with ``curve.path(before, after)`` and the exit with ``curve.s_exit``.

Conventions
-----------
* Arc length ``s = 0`` at the entry point; time ``t = 0`` when the lead reaches it.
* **Traversal window.** The formation "traverses the turn" while the lead goes from
  ``margin`` metres of arc before the entry point to the position at which the
  last handle (the tail's rear handle) is ``margin`` metres past the exit
  (:func:`traversal`). Outside it every handle is on a spiral, where all speed
  ratios are within ~1e-3 of one (below any peak of interest).
* Speeds are ratios to the lead speed: every handle speed is the lead speed times a
  ratio that depends only on the lead's arc position.

The studies of :mod:`coilpath.studies.turn` and the designer's exact verification
(:func:`coilpath.turn.design.verify_design`) both run on these functions; the studies
size their work beforehand with :mod:`coilpath.turn.sizing`.

Examples
--------
>>> from coilpath.formation import Formation
>>> from coilpath.turn.geometry import s_curve
>>> paths, s_a, s_b = traversal(s_curve(1.7), Formation.uniform(4, 2.0, 0.3, 0.275), 5.0)
>>> s_a, round(s_b, 3)  # the lead's window: from 5 m before the entry until the tail is 5 m past the exit
(-5.0, 24.442)
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike

from ..checks import check_array, check_finite, check_int, check_positive
from ..errors import CoilpathError, InputError
from ..formation import Formation, bench_dragon
from ..kinematics import ChainState, place_chain
from ..paths import CompositePath
from ..ratios import ORBITS_AVAILABLE, chain_tail, chains_ahead, front_ratios, speed_envelope
from .geometry import Turnaround, turnaround_path

__all__ = [
    "CLEARANCE_HORIZON",
    "ENVELOPE_CHUNK",
    "MAX_CANDIDATES",
    "ORBIT_BODIES",
    "ORBIT_BODIES_NUMPY",
    "ClearanceFn",
    "ClearanceScan",
    "PeakSearch",
    "TurnCurve",
    "TurnPaths",
    "chain_extent",
    "chain_extent_estimate",
    "check_search",
    "clearance_scan",
    "default_clearance",
    "peak_speed_ratio",
    "place_on_turn",
    "speed_profile",
    "traversal",
    "traversal_legs",
    "traversal_window",
    "turn_paths",
]

#: Clearances are exact up to this level (m) and saturate above it (collision broad phase).
CLEARANCE_HORIZON = 2.0
#: Metres of lead travel per placement call of the speed envelope.
ENVELOPE_CHUNK = 80.0
#: Most local maxima / minima a scan refines.
MAX_CANDIDATES = 10_000
#: Bodies from which the peak search's coarse scan follows chains forward along the out-spiral (compiled;
#: ORBIT_BODIES_NUMPY with the numpy solver, whose placements cost per handle and call more than per position).
ORBIT_BODIES = 2000
ORBIT_BODIES_NUMPY = 64
_WINDOW_STEPS = 30  # Newton steps of the window's far end (converges in 2–3)

#: ``clearance_fn(state, formation)`` returning an object with ``.value (T,)`` (m) and ``.pair (T, 2)``.
ClearanceFn = Callable[[ChainState, Formation], Any]


class TurnCurve(Protocol):
    """What the engine needs of a turn curve (a Turnaround or a Design).

    Examples
    --------
    >>> from coilpath.turn.design.genes import s_curve_design
    >>> from coilpath.turn.geometry import s_curve
    >>> [round(c.s_exit, 6) for c in (s_curve(1.7), s_curve_design())]  # both are turn curves
    [13.621245, 13.621245]
    """

    @property
    def s_exit(self) -> float: ...

    def path(self, before: float, after: float) -> CompositePath: ...


def _formation(formation: Formation | None) -> Formation:
    if formation is None:
        return bench_dragon()
    if isinstance(formation, Formation):
        return formation
    raise InputError("formation", "a Formation (or None for the 223-agent echelon)", type(formation).__name__)


# ---------------------------------------------------------------------------
# Paths and fast placement
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class TurnPaths:
    """A turn path and its two spirals alone.

    Build it with :meth:`along` (any turn path) or :func:`turn_paths` (an S-curve).

    Attributes
    ----------
    path : CompositePath
        In-spiral + the turn + out-spiral, ``s = 0`` at the entry.
    inward : CompositePath
        The in-spiral segment of ``path`` alone (same ``s``), ending at the entry.
    outward : CompositePath
        The out-spiral segment of ``path`` alone (same ``s``), from the exit.
    s_exit : float
        Arc-length coordinate of the exit (m).
    curve : Turnaround, Design or None
        The turn curve the path was built from, if known.

    Notes
    -----
    A one-segment path is evaluated with scalar coefficients and never crosses a
    joint, so handles known to be on one spiral are placed about twice as fast on it.

    Examples
    --------
    >>> from coilpath.turn.geometry import s_curve, turnaround_path
    >>> turn = s_curve(1.7)
    >>> paths = TurnPaths.along(turnaround_path(turn, 10.0, 10.0), turn.s_exit, turn)
    >>> round(paths.inward.s_max, 9), round(paths.outward.s_min, 6), len(paths.path.segments)
    (0.0, 13.621245, 4)
    """

    path: CompositePath
    inward: CompositePath
    outward: CompositePath
    s_exit: float
    curve: Any = None

    @classmethod
    def along(cls, path: CompositePath, s_exit: float, curve: Any = None) -> TurnPaths:
        """Split a turn path: its first segment is the in-spiral, its last the out-spiral.

        Parameters
        ----------
        path : CompositePath
            At least three segments, ``s = 0`` at the entry.
        s_exit : float
            Exit arc position (m), the start of the last segment (to rounding).
        curve : optional
            Carried along as :attr:`curve`.
        """
        if not isinstance(path, CompositePath) or len(path.segments) < 3:
            raise InputError("path", "a CompositePath of in-spiral, turn and out-spiral (>= 3 segments)", path)
        s_exit = check_finite("s_exit", s_exit)
        inward = CompositePath(path.segments[:1], s_start=path.s_min)
        outward = CompositePath(path.segments[-1:], s_start=float(path.joints[-1]))
        return cls(path, inward, outward, s_exit, curve)


def turn_paths(turn: Turnaround, before: float, after: float) -> TurnPaths:
    """:class:`TurnPaths` of an S-curve with ``before`` m of in-spiral and ``after`` m of out-spiral.

    Examples
    --------
    >>> from coilpath.turn.geometry import s_curve
    >>> paths = turn_paths(s_curve(1.7), 20.0, 20.0)
    >>> round(paths.path.s_min, 9), round(paths.path.s_max, 6)
    (-20.0, 33.621245)
    """
    if not isinstance(turn, Turnaround):
        raise InputError("turn", "a Turnaround (see s_curve)", type(turn).__name__)
    return TurnPaths.along(turnaround_path(turn, before, after), turn.s_exit, turn)


def chain_extent(formation: Formation) -> float:
    """Generous arc length (m) the formation occupies behind its lead (arc/chord slack included).

    Examples
    --------
    >>> from coilpath.formation import Formation
    >>> round(chain_extent(Formation.uniform(10, 2.0, 0.3, 0.275)), 9)  # 10 links of 1.45 m
    20.95
    """
    return 1.1 * formation.total_link_length + 5.0


def chain_extent_estimate(formation: Formation) -> float:
    """:func:`chain_extent` from the runs (to rounding), without expanding the per-body arrays.

    Examples
    --------
    >>> from coilpath.formation import Formation
    >>> round(chain_extent_estimate(Formation.uniform(10, 2.0, 0.3, 0.275)), 9)
    20.95
    """
    return 1.1 * float(np.sum(formation.run_counts * formation.run_links)) + 5.0


def _concat(a: ChainState, b: ChainState) -> ChainState:
    """Join two states along the handle axis (``b`` starts with ``a``'s last handle)."""
    return ChainState(
        t=a.t,
        s=np.concatenate((a.s, b.s[:, 1:]), axis=1),
        xy=np.concatenate((a.xy, b.xy[:, 1:]), axis=1),
        tangent=np.concatenate((a.tangent, b.tangent[:, 1:]), axis=1),
        speed=np.concatenate((a.speed, b.speed[:, 1:] * a.speed[:, -1:]), axis=1),
        segment=np.concatenate((a.segment, b.segment[:, 1:]), axis=1),
    )


def _first_behind(formation: Formation, s_max: float) -> int | None:
    """First handle certainly behind the entry (s < 0) when the lead is at most at ``s_max``; None if even the
    last may be past it. Handle k is at ``s <= s_lead − sum(links[:k])``: a chord is never longer than its arc.
    """
    reach = s_max - np.concatenate(([0.0], np.cumsum(formation.links)))
    behind = np.flatnonzero(reach < -1e-9)
    return int(behind[0]) if behind.size else None


def _check_paths(paths: TurnPaths) -> TurnPaths:
    if not isinstance(paths, TurnPaths):
        raise InputError("paths", "a TurnPaths (see turn_paths)", type(paths).__name__)
    return paths


def _check_scan(paths: TurnPaths, formation: Formation | None, s_a: float, s_b: float, step: float):
    """The arguments every scan of lead positions shares, checked: paths, formation, window, spacing."""
    s_a, s_b = check_finite("s_a", s_a), check_finite("s_b", s_b)
    if not s_a < s_b:
        raise InputError("s_b", f"> s_a = {s_a:g} m", s_b)
    return _check_paths(paths), _formation(formation), s_a, s_b, check_positive("step", step, "m")


def place_on_turn(
    paths: TurnPaths,
    formation: Formation | None,
    s_lead: ArrayLike,
    lead_speed: float = 1.0,
    t: ArrayLike | None = None,
    *,
    vectorised: bool | None = None,
) -> ChainState:
    """:func:`~coilpath.kinematics.place_chain` on a turn path, split for speed.

    The front of the chain (handles that may be past the entry at some lead
    position) is placed on the full path, the rest — certainly behind the entry —
    on the in-spiral alone, starting from the last front handle. The result equals
    ``place_chain(paths.path, formation, s_lead, ...)`` to rounding (~1e-13 m).

    Parameters
    ----------
    paths : TurnPaths
    formation : Formation or None
        None: the 223-agent echelon.
    s_lead : array_like, shape (T,)
        Lead arc positions (m).
    lead_speed : float, default 1
        Lead speed (m/s).
    t : array_like, shape (T,), optional
        Times (s) carried into the result.
    vectorised : bool, optional
        Every placement's solver, as :func:`~coilpath.kinematics.place_chain` (a study's choice:
        :func:`~coilpath.kinematics.vectorised_formation`); default each by its size.

    Returns
    -------
    ChainState

    Examples
    --------
    >>> from coilpath.formation import Formation
    >>> from coilpath.turn.geometry import s_curve
    >>> f = Formation.uniform(20, 2.0, 0.3, 0.275)
    >>> st = place_on_turn(turn_paths(s_curve(1.7), 40.0, 10.0), f, [-1.0, 5.0])
    >>> st.xy.shape, st.segment[:, 0].tolist()  # the lead on the in-spiral, then on arc 1
    ((2, 21, 2), [0, 1])
    """
    paths = _check_paths(paths)
    formation = _formation(formation)
    s_lead = np.atleast_1d(check_array("s_lead", s_lead, ndim=(0, 1), min_size=1))
    k = _first_behind(formation, float(s_lead.max()))
    vec = vectorised
    if k is None or k >= formation.n_bodies:
        return place_chain(paths.path, formation, s_lead, lead_speed, t, vectorised=vec)
    k = max(k, 1)
    front = place_chain(paths.path, formation.sub(0, k), s_lead, lead_speed, t, vectorised=vec)
    back = place_chain(paths.inward, formation.sub(k), front.s[:, -1], 1.0, t, vectorised=vec)
    return _concat(front, back)


def speed_profile(
    paths: TurnPaths, formation: Formation | None, s_lead: ArrayLike, *, vectorised: bool | None = None
) -> np.ndarray:
    """Speed ratio ``v_k / v_lead`` of every handle at lead positions ``s_lead``.

    Parameters
    ----------
    paths : TurnPaths
    formation : Formation or None
    s_lead : array_like, shape (M,)
        Lead arc positions (m).
    vectorised : bool, optional
        The placements' solver, as :func:`place_on_turn`.

    Returns
    -------
    ndarray, shape (M, H)

    Examples
    --------
    >>> from coilpath.formation import Formation
    >>> from coilpath.turn.geometry import s_curve
    >>> r = speed_profile(turn_paths(s_curve(1.7), 20.0, 10.0), Formation.uniform(3, 2.0, 0.3, 0.275), [-1.0, 2.0])
    >>> r.shape, r[:, 0].tolist()
    ((2, 4), [1.0, 1.0])
    """
    return place_on_turn(paths, formation, s_lead, vectorised=vectorised).speed


def _front_ratios(paths: TurnPaths, formation: Formation, s_lead: np.ndarray, vec: bool | None) -> np.ndarray:
    """Speed ratios of the handles that can hold the envelope ``max_k v_k/v_lead``.

    Behind the first handle that is certainly on the in-spiral, every link lies on
    the in-spiral, whose curvature increases along travel; by Vogt's theorem the
    chord then makes the larger angle with the tangent at the leading end, so
    ``v_{k+1}/v_k = (T_k·u)/(T_{k+1}·u) <= 1`` and no later handle can exceed that
    one. Only handles up to it are placed.

    Returns
    -------
    ndarray, shape (T, K + 1)
    """
    k = _first_behind(formation, float(np.max(s_lead)))
    sub = formation if k is None or k >= formation.n_bodies else formation.sub(0, max(k, 1))
    if vec:  # numpy's placement's ratios bit for bit (in scalars where few)
        return front_ratios(paths.path, sub, s_lead, np.full(s_lead.shape, sub.n_bodies))
    return place_chain(paths.path, sub, s_lead, vectorised=vec).speed


def _front_links(formation: Formation, s_lead: np.ndarray) -> np.ndarray:
    """Per lead position, the links up to the first handle certainly behind the entry (see :func:`_front_ratios`)."""
    ahead = np.concatenate(([0.0], np.cumsum(formation.links)))  # arc of links in front of each handle
    k = np.searchsorted(ahead, s_lead + 1e-9, side="right")  # first handle with s_lead - ahead < -1e-9
    return np.where(k >= formation.n_bodies, formation.n_bodies, np.maximum(k, 1))


def _envelope(paths: TurnPaths, formation: Formation, s_lead: np.ndarray, vec: bool | None = None):
    """``max_k v_k/v_lead`` and its first arg-max handle at sorted lead positions ``s_lead``.

    Chunks of ``chunk`` m of lead travel; at each position only the handles that may be
    past the entry are followed (see :func:`_front_ratios`), and the maximum is taken
    as they are placed (:func:`coilpath.ratios.speed_envelope`, compiled on all cores; with ``vec``
    numpy, in one call: each handle is solved at every position that follows it).
    """
    if vec:
        return speed_envelope(paths.path, formation, s_lead, _front_links(formation, s_lead), vectorised=True)
    chunk = ENVELOPE_CHUNK
    env = np.empty(s_lead.shape)
    arg = np.empty(s_lead.shape, dtype=np.intp)
    edges = np.searchsorted(s_lead, np.arange(s_lead[0], s_lead[-1] + chunk, chunk), side="left")
    edges = np.unique(np.concatenate((edges, [s_lead.size])))
    for i0, i1 in itertools.pairwise(edges):
        if i1 > i0:
            part = s_lead[i0:i1]
            env[i0:i1], arg[i0:i1] = speed_envelope(paths.path, formation, part, _front_links(formation, part))
    return env, arg


# ---------------------------------------------------------------------------
# Traversal window
# ---------------------------------------------------------------------------


def traversal_legs(formation: Formation, margin: float) -> tuple[float, float]:
    """Arc lengths of in-spiral and out-spiral (m) a traversal with window margin ``margin`` needs.

    Examples
    --------
    >>> from coilpath.formation import Formation
    >>> [round(x, 9) for x in traversal_legs(Formation.uniform(10, 2.0, 0.3, 0.275), 5.0)]
    [25.95, 35.95]
    """
    extent = chain_extent(formation)
    return margin + extent, margin + extent + 10.0


def traversal_window(
    paths: TurnPaths, formation: Formation, margin: float, *, vectorised: bool | None = None
) -> tuple[float, float]:
    """The lead window ``[s_a, s_b]`` of a full traversal of a turn path (see the module notes).

    ``s_a = −margin``; ``s_b`` puts the last handle at ``paths.s_exit + margin``, found
    by Newton's method with the exact derivative ``ds_tail/ds_lead = v_tail/v_lead``.
    There every handle is on the out-spiral, so the chain is placed on it alone.
    ``paths`` must reach that far (:func:`traversal_legs`). ``vectorised``: the placements'
    solver, as :func:`place_on_turn`.

    Returns
    -------
    s_a, s_b : float
        m.

    Examples
    --------
    >>> from coilpath.formation import Formation
    >>> from coilpath.turn.geometry import s_curve
    >>> f = Formation.uniform(4, 2.0, 0.3, 0.275)
    >>> paths = turn_paths(s_curve(1.7), *traversal_legs(f, 5.0))
    >>> s_a, s_b = traversal_window(paths, f, 5.0)
    >>> round(float(place_on_turn(paths, f, [s_b]).s[0, -1] - paths.s_exit), 9)  # the tail 5 m past the exit
    5.0
    """
    target = paths.s_exit + margin
    s_b = target + 1.02 * formation.total_link_length
    for _ in range(_WINDOW_STEPS):
        tail = chain_tail(paths.outward, formation, s_b) if vectorised else None  # numpy's placement, in scalars
        if tail is None:
            try:
                st = place_chain(paths.outward, formation, [s_b], vectorised=vectorised)
            except CoilpathError:  # the tail would still be in the turn: use the whole path
                st = place_chain(paths.path, formation, [s_b], vectorised=vectorised)
            tail = float(st.s[0, -1]), float(st.speed[0, -1])
        step = (target - tail[0]) / tail[1]
        s_b += step
        if abs(step) <= 1e-9 * (1.0 + abs(s_b)):
            break
    return -margin, s_b


def traversal(
    curve: TurnCurve, formation: Formation, margin: float, *, vectorised: bool | None = None
) -> tuple[TurnPaths, float, float]:
    """Paths and lead window ``[s_a, s_b]`` of a full traversal of a turn curve.

    Parameters
    ----------
    curve : Turnaround or Design
        Anything with ``curve.path(before, after)`` and ``curve.s_exit``.
    formation : Formation
    margin : float
        Window margin before the entry and past the exit (m), > 0.
    vectorised : bool, optional
        The placements' solver, as :func:`place_on_turn`.

    Returns
    -------
    paths : TurnPaths
    s_a, s_b : float
        m.

    Examples
    --------
    >>> from coilpath.formation import Formation
    >>> from coilpath.turn.geometry import s_curve
    >>> paths, s_a, s_b = traversal(s_curve(1.7), Formation.uniform(4, 2.0, 0.3, 0.275), 5.0)
    >>> round(paths.s_exit, 6), s_a
    (13.621245, -5.0)
    """
    paths = TurnPaths.along(curve.path(*traversal_legs(formation, margin)), curve.s_exit, curve)
    return (paths, *traversal_window(paths, formation, margin, vectorised=vectorised))


# ---------------------------------------------------------------------------
# Peak speed ratio
# ---------------------------------------------------------------------------


def _zoom_max(f: Callable[[np.ndarray], np.ndarray], lo: float, hi: float, xtol: float, m: int = 33):
    """Maximise ``f`` (vectorised over its argument) on ``[lo, hi]`` by bracket shrinking.

    Each iteration evaluates ``m`` evenly spaced points and keeps the two grid
    intervals around the best one, so the bracket shrinks by ``(m - 1)/2`` per
    call of ``f``; for a unimodal function (kinks allowed) it always holds the maximum.

    Returns
    -------
    x, f(x) : float, float
    """
    # 16× per call: 300 calls shrink any finite bracket below the float spacing (a cap, never reached).
    for _ in range(300):
        xs = np.linspace(lo, hi, m)
        v = f(xs)
        j = int(np.argmax(v))
        new_lo, new_hi = xs[max(j - 1, 0)], xs[min(j + 1, m - 1)]
        # Done at the tolerance, or when the bracket no longer shrinks (adjacent floats).
        if hi - lo <= 2.0 * xtol or not new_hi - new_lo < hi - lo:
            break
        lo, hi = new_lo, new_hi
    return float(xs[j]), float(v[j])


def _orbit_scan(paths: TurnPaths, formation: Formation, s_a: float, s_b: float, step: float, vec: bool | None = None):
    """The envelope of a long chain of equal links at lead positions about ``step`` apart: ``(s, env)``, or None.

    While the lead is on the out-spiral, one handle of the chain lies in the first link's
    worth of it, ``[σ0, σ1)`` past the exit. Every link ahead of that handle is on the
    out-spiral, faster at its rear (Vogt), so the envelope is that handle's ratio to the
    lead times the largest ratio behind it, which depends only on where it is. For
    ``step``-spaced handle positions ``σ`` in ``[σ0, σ1)`` the chain behind is placed once
    and the chain ahead forward, one handle per lead position (:func:`coilpath.ratios.chains_ahead`):
    every lead position costs one step instead of a placement of thousands of handles.
    Before (the lead not yet a link past ``σ0``) and after (the tail past ``σ1``) the grid
    is the plain one. None for a chain shorter than :data:`ORBIT_BODIES` bodies (numpy, ``vec``:
    :data:`ORBIT_BODIES_NUMPY`) or of unequal followers, or an out-spiral of no polar segment.
    """
    links, N, out = formation.links, formation.n_bodies, paths.outward
    fewest = ORBIT_BODIES_NUMPY if vec else ORBIT_BODIES
    if N < fewest or not (vec or ORBITS_AVAILABLE) or not out.table.polar or not np.all(links[1:] == links[1]):
        return None
    L, sigma0 = float(links[1]), max(float(out.s_min), paths.s_exit)
    sigma1 = float(chains_ahead(out, [sigma0], L, L, 1, vectorised=vec)[0][0, 0])
    J = max(1, math.ceil((sigma1 - sigma0) / step))
    sigma = sigma0 + (sigma1 - sigma0) * np.arange(J) / J
    lead, ratio = chains_ahead(out, sigma, L, float(links[0]), N + 1, vectorised=vec)  # σ: handle m + 1 = 1 … N + 1
    s1, s2 = float(lead[0, 0]), float(lead[0, N])  # σ0 is handle 1 / the tail is at σ1
    if not (s_a < s1 < s_b) or not np.isfinite(lead).all():
        return None
    behind = formation.sub(1)  # the equal links behind σ, through the turn, up to one certainly behind the entry
    n = _front_links(behind, sigma)
    sub = behind.sub(0, int(n.max()))  # with vec numpy's placement's ratios (bit for bit) where each is followed
    r = front_ratios(paths.path, sub, sigma, n) if vec else place_chain(paths.path, sub, sigma, vectorised=vec).speed
    r = np.maximum.accumulate(np.where(np.arange(r.shape[1]) <= n[:, None], r, -np.inf), axis=1)
    m = np.arange(N)
    env_b = ratio[:, :N] * r[:, np.minimum(N - 1 - m, r.shape[1] - 1)]  # handles behind σ: N − (m + 1)
    s_orb, env_b = lead[:, :N].ravel(), env_b.ravel()
    keep = (s_orb >= s_a) & (s_orb <= s_b)
    ends = [np.linspace(s_a, s1, max(2, math.ceil((s1 - s_a) / step) + 1))[:-1]]
    if s2 < s_b:
        ends.append(np.linspace(s2, s_b, max(2, math.ceil((s_b - s2) / step) + 1)))
    s_ends = np.concatenate(ends)
    grid = np.concatenate((s_ends, s_orb[keep]))
    env = np.concatenate((_envelope(paths, formation, s_ends, vec)[0], env_b[keep]))
    order = np.argsort(grid, kind="stable")
    return grid[order], env[order]


@dataclass(frozen=True)
class PeakSearch:
    """How :func:`peak_speed_ratio` finds the peak of the speed-ratio envelope: a scan, then brackets.

    One object for the maximum-lead-speed study and the designer's exact verification,
    which search the same way.

    Parameters
    ----------
    step : float, default 0.25
        Coarse-scan spacing of lead positions (m), > 0.
    n_candidates : int, default 4
        Local maxima of the envelope refined, 1 … :data:`MAX_CANDIDATES`.
    xtol : float, default 1e-9
        Tolerance on the lead position of the peak (m), > 0.

    Examples
    --------
    >>> PeakSearch(step=0.5).n_candidates
    4
    >>> PeakSearch(xtol=0.0)
    Traceback (most recent call last):
    ...
    coilpath.errors.InputError: xtol = 0.0 is out of range: allowed > 0 m
    """

    step: float = 0.25
    n_candidates: int = 4
    xtol: float = 1e-9

    def __post_init__(self) -> None:
        object.__setattr__(self, "step", check_positive("step", self.step, "m"))
        object.__setattr__(self, "n_candidates", check_int("n_candidates", self.n_candidates, 1, MAX_CANDIDATES))
        object.__setattr__(self, "xtol", check_positive("xtol", self.xtol, "m"))


def check_search(search: PeakSearch | None) -> PeakSearch:
    """``search`` if it is a :class:`PeakSearch`; the default search for ``None``."""
    if search is None:
        return PeakSearch()
    if not isinstance(search, PeakSearch):
        raise InputError("search", "a PeakSearch (coilpath.turn.traversal)", type(search).__name__)
    return search


def peak_speed_ratio(
    paths: TurnPaths,
    formation: Formation | None,
    s_a: float,
    s_b: float,
    search: PeakSearch | None = None,
    *,
    vectorised: bool | None = None,
) -> tuple[float, float, int]:
    """Largest speed ratio ``max_k v_k / v_lead`` for lead positions in ``[s_a, s_b]``.

    Coarse scan of the envelope over all handles every ``search.step`` m of lead travel,
    then bracket shrinking on the envelope around the ``search.n_candidates`` best local
    maxima (the peak may switch handles inside a bracket), to ``search.xtol`` in lead
    position (:class:`PeakSearch`; its defaults when ``None``). With ``vectorised`` (a study's
    choice, :func:`~coilpath.kinematics.vectorised_formation`) every envelope is the numpy one
    (:func:`~coilpath.ratios.front_ratios`; no numba), equal to the compiled one to rounding.

    Returns
    -------
    peak : float
    at_lead_s : float
        Lead arc position of the peak (m).
    handle : int
        First handle attaining it.

    Examples
    --------
    >>> from coilpath.formation import Formation
    >>> from coilpath.turn.geometry import s_curve
    >>> f = Formation.uniform(4, 2.0, 0.3, 0.275)
    >>> paths, s_a, s_b = traversal(s_curve(1.7), f, 5.0)
    >>> peak, at, handle = peak_speed_ratio(paths, f, s_a, s_b)
    >>> round(peak, 6), round(at, 6), handle
    (1.074291, 13.936284, 4)
    """
    search = check_search(search)
    paths, formation, s_a, s_b, step = _check_scan(paths, formation, s_a, s_b, search.step)
    n_candidates, xtol = search.n_candidates, search.xtol
    vec = vectorised
    scan = _orbit_scan(paths, formation, s_a, s_b, step, vec)
    if scan is None:
        grid = np.linspace(s_a, s_b, max(3, math.ceil((s_b - s_a) / step) + 1))
        env, _ = _envelope(paths, formation, grid, vec)
    else:  # a long chain: lead positions about a step apart, each from a chain followed forward
        grid, env = scan
    n = grid.size
    # Local maxima of the envelope (plateaus count once), best first.
    padded = np.concatenate(([-np.inf], env, [-np.inf]))
    is_max = (padded[1:-1] >= padded[:-2]) & (padded[1:-1] > padded[2:])
    cand = np.flatnonzero(is_max)
    cand = cand[np.argsort(-env[cand], kind="stable")][: max(1, int(n_candidates))]
    # Skip a candidate when even a Lipschitz-style bound (grid value + twice the
    # largest neighbouring change) cannot reach the best peak found so far.
    best_v, best_x = -np.inf, float(grid[cand[0]])
    for i in cand:
        near = max(abs(env[i] - env[max(i - 1, 0)]), abs(env[min(i + 1, n - 1)] - env[i]))
        if env[i] + 2.0 * near < best_v:
            continue
        lo, hi = float(grid[max(i - 1, 0)]), float(grid[min(i + 1, n - 1)])
        x, v = _zoom_max(lambda x: _envelope(paths, formation, x, vec)[0], lo, hi, xtol)
        if v > best_v:
            best_v, best_x = v, x
    r = _front_ratios(paths, formation, np.array([best_x]), vec)[0]
    peak = float(r.max())
    handle = int(np.flatnonzero(r >= peak * (1.0 - 1e-9))[0])
    return peak, best_x, handle


# ---------------------------------------------------------------------------
# Clearance
# ---------------------------------------------------------------------------


def default_clearance() -> ClearanceFn:
    """The clearance of the collision layer (exact SAT model), saturated at :data:`CLEARANCE_HORIZON`.

    Examples
    --------
    >>> from coilpath.formation import Formation
    >>> from coilpath.turn.geometry import s_curve
    >>> f = Formation.uniform(4, 2.0, 0.3, 0.275)
    >>> c = default_clearance()(place_on_turn(turn_paths(s_curve(1.7), 20.0, 10.0), f, [-1.0]), f)
    >>> round(float(c.value[0]), 6) > 0.0
    True
    """
    from ..collision import clearance  # the collision layer, loaded only when a clearance is taken

    return lambda state, formation: clearance(state, formation, horizon=CLEARANCE_HORIZON)


@dataclass(frozen=True)
class ClearanceScan:
    """Result of :func:`clearance_scan`.

    Attributes
    ----------
    min_clearance : float
        Smallest signed separation between non-neighbour bodies (m); negative: overlap.
    at_lead_s : float
        Lead arc position of the minimum (m).
    pair : tuple of 2 ints
        Bodies of the minimum.
    min_speed_ratio : float
        Smallest handle speed ratio over the scan (<= 0: the chain cannot follow).

    Examples
    --------
    >>> ClearanceScan(0.28, 18.7, (0, 16), 0.9).pair
    (0, 16)
    """

    min_clearance: float
    at_lead_s: float
    pair: tuple[int, int]
    min_speed_ratio: float


def clearance_scan(
    paths: TurnPaths,
    formation: Formation | None,
    s_a: float,
    s_b: float,
    *,
    step: float = 0.1,
    clearance_fn: ClearanceFn | None = None,
    n_refine: int = 3,
    xtol: float = 1e-6,
) -> ClearanceScan:
    """Minimum clearance between bodies for lead positions in ``[s_a, s_b]``.

    Coarse scan every ``step`` m of lead travel (the whole formation placed, 500
    positions per call), then bounded Brent on the ``n_refine`` smallest local minima
    (±1 step brackets) to ``xtol`` in lead position.

    Parameters
    ----------
    paths : TurnPaths
    formation : Formation or None
    s_a, s_b : float
        Lead window (m), ``s_a < s_b``.
    step : float, default 0.1
        Scan spacing (m), > 0.
    clearance_fn : callable, optional
        See :data:`ClearanceFn`; default :func:`default_clearance`.
    n_refine : int, default 3
    xtol : float, default 1e-6
        m.

    Returns
    -------
    ClearanceScan

    Examples
    --------
    >>> from coilpath.turn.geometry import s_curve
    >>> from coilpath.formation import Formation, bench_dragon
    >>> head = Formation(bench_dragon().bodies[:8])
    >>> paths, s_a, s_b = traversal(s_curve(1.7), head, 5.0)
    >>> c = clearance_scan(paths, head, s_a, s_b, step=0.5)
    >>> c.min_clearance > 0.0, c.min_speed_ratio > 0.0
    (True, True)
    """
    paths, formation, s_a, s_b, step = _check_scan(paths, formation, s_a, s_b, step)
    n_refine = check_int("n_refine", n_refine, 1, MAX_CANDIDATES)
    xtol = check_positive("xtol", xtol, "m")
    fn = default_clearance() if clearance_fn is None else clearance_fn
    grid = np.linspace(s_a, s_b, max(3, math.ceil((s_b - s_a) / step) + 1))
    h = grid[1] - grid[0]
    values = []
    min_ratio = np.inf
    for chunk in np.array_split(grid, max(1, grid.size // 500)):
        st = place_on_turn(paths, formation, chunk)
        min_ratio = min(min_ratio, float(st.speed.min()))
        values.append(np.asarray(fn(st, formation).value, dtype=float))
    val = np.concatenate(values)
    padded = np.concatenate(([np.inf], val, [np.inf]))
    is_min = (padded[1:-1] <= padded[:-2]) & (padded[1:-1] < padded[2:])
    cand = np.flatnonzero(is_min)
    cand = cand[np.argsort(val[cand], kind="stable")][:n_refine]

    def f(x: float) -> float:
        return float(np.asarray(fn(place_on_turn(paths, formation, [x]), formation).value)[0])

    from scipy.optimize import minimize_scalar  # here: scipy.optimize is ~0.2 s of start-up

    best_x, best_v = float(grid[cand[0]]), float(val[cand[0]])
    for i in cand:
        lo, hi = max(s_a, grid[i] - h), min(s_b, grid[i] + h)
        res = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": xtol})
        if float(res.fun) < best_v:
            best_x, best_v = float(res.x), float(res.fun)
    c = fn(place_on_turn(paths, formation, [best_x]), formation)
    pair = tuple(int(v) for v in np.asarray(c.pair)[0])
    return ClearanceScan(best_v, best_x, pair, min_ratio)
