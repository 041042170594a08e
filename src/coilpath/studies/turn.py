"""Turnaround studies: the S-curve geometry, motion through the turn, the clearance
through the turn and the entry-radius ("can the turn be shorter?") study. The
maximum lead speed through the turn is in :mod:`coilpath.studies.turn_speed`.

Each study validates its parameters, builds the S-curve
(:func:`coilpath.turn.geometry.s_curve`) and runs the traversal engine
(:mod:`coilpath.turn.traversal`) on it; each has a ``_cost`` twin with the same
parameters (see :mod:`coilpath.studies`).

Conventions
-----------
* Arc length ``s = 0`` at the entry point ``P``; the join of the two arcs is at
  ``turn.s_join`` and the exit ``−P`` at ``turn.s_exit = turn.length``.
* Time ``t = 0`` when the lead reaches ``P``.
* **Traversal window.** The formation "traverses the turn" while the lead goes from
  ``margin`` metres of arc before the entry point to the position at which the
  last handle (the tail's rear handle) is ``margin`` metres past the exit point
  (default ``margin = 5 m``; :func:`coilpath.turn.traversal.traversal`).

Examples
--------
>>> round(turnaround_geometry(1.7, 4.5, 2.0).length, 6)
13.621245
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..budget import Cost, arguments, require, same_parameters
from ..checks import check_bool, check_finite, check_int, check_positive, check_range
from ..errors import InputError
from ..formation import Formation
from ..kinematics import ChainState, format_count, placement_cost, time_grid, time_grid_size
from ..paths import CompositePath
from ..turn.geometry import Turnaround, check_turn, minimum_turn_radius, s_curve
from ..turn.traversal import (
    CLEARANCE_HORIZON,
    MAX_CANDIDATES,
    ClearanceFn,
    chain_extent,
    chain_extent_estimate,
    check_path_resolution,
    check_traversal_resolution,
    clearance_scan,
    default_clearance,
    place_on_turn,
    traversal,
    traversal_estimate,
    turn_paths,
)
from .trajectory import blame, check_formation, window_field

__all__ = [
    "DEFAULT_ENTRY_RADII",
    "EntryRadiusRow",
    "EntryRadiusStudy",
    "TurnClearanceResult",
    "TurnMotionResult",
    "entry_radius_study",
    "entry_radius_study_cost",
    "turn_clearance",
    "turn_clearance_cost",
    "turn_motion",
    "turn_motion_cost",
    "turnaround_geometry",
]

#: Default entry radii of :func:`entry_radius_study` (m).
DEFAULT_ENTRY_RADII = (4.5, 4.45, 4.4, 4.35, 4.3, 4.2815, 4.25, 4.2, 4.0)

_MAX_ENTRY_RADII = 10_000  # most entry radii of one study


# ---------------------------------------------------------------------------
# Geometry
# ---------------------------------------------------------------------------


def turnaround_geometry(
    pitch: float = 1.7,
    turn_radius: float = 4.5,
    ratio: float = 2.0,
    entry_radius: float | None = None,
) -> Turnaround:
    """The S-curve of the turnaround (see :func:`coilpath.turn.geometry.s_curve`).

    Parameters
    ----------
    pitch : float, default 1.7
        Spiral pitch (m), > 0.
    turn_radius : float, default 4.5
        Turning-circle radius ``R`` (m), > 0.
    ratio : float, default 2
        ``k = r1/r2``, > 0.
    entry_radius : float, optional
        Entry radius ``R'`` in ``(0, R]`` (m); default ``R``.

    Returns
    -------
    Turnaround
        Frozen; ``summary()`` gives ``length_m, radii_m, entry_m, exit_m, join_m,
        centres_m, sweeps_rad`` (and the entry and largest radius).

    Examples
    --------
    >>> g = turnaround_geometry(1.7, 4.5, 2.0)
    >>> round(g.length, 6), [round(r, 6) for r in g.radii]
    (13.621245, [3.005418, 1.502709])
    """
    return s_curve(pitch, turn_radius, ratio, entry_radius)


# ---------------------------------------------------------------------------
# Motion through the turn
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class TurnMotionResult:
    """Result of :func:`turn_motion`.

    Attributes
    ----------
    state : ChainState
        Positions ``(T, H, 2)`` (m) and exact speeds ``(T, H)`` (m/s); ``state.t`` (s)
        with ``t = 0`` when the lead reaches the entry point; ``state.segment`` is
        0 (in-spiral), 1 (arc 1), 2 (arc 2) or 3 (out-spiral) — the paper's four
        situations for the lead are ``state.segment[:, 0]``.
    formation : Formation
    turn : Turnaround
    path : CompositePath
    lead_speed : float
        m/s.

    Examples
    --------
    >>> from coilpath.formation import Formation, bench_dragon
    >>> r = turn_motion(Formation(bench_dragon().bodies[:5]), t_start=-2.0, t_end=2.0)
    >>> r.summary()["handles"], r.t.tolist()
    (6, [-2.0, -1.0, 0.0, 1.0, 2.0])
    """

    state: ChainState
    formation: Formation
    turn: Turnaround
    path: CompositePath
    lead_speed: float

    @property
    def t(self) -> np.ndarray:
        return self.state.t

    def summary(self) -> dict:
        """Plain-number summary."""
        t = self.state.t
        return {
            "t_start_s": float(t[0]),
            "t_end_s": float(t[-1]),
            "dt_s": float(t[1] - t[0]) if t.size > 1 else 0.0,
            "handles": int(self.state.n_handles),
            "lead_speed_mps": self.lead_speed,
            "exit_time_s": self.turn.length / self.lead_speed,
        }


def turn_motion(
    formation: Formation | None = None,
    *,
    turn: Turnaround | None = None,
    lead_speed: float = 1.0,
    t_start: float = -100.0,
    t_end: float = 100.0,
    dt: float = 1.0,
) -> TurnMotionResult:
    """Every handle's position and exact speed while the formation coils in, turns and coils out.

    Parameters
    ----------
    formation : Formation, optional
        Default: the 223-agent echelon.
    turn : Turnaround, optional
        The turn (:func:`turnaround_geometry`); default the contest's S-curve
        (pitch 1.7 m, R = 4.5 m, k = 2). Its tighter arc must hold the longest link.
    lead_speed : float, default 1
        Constant lead speed (m/s), > 0.
    t_start, t_end, dt : float
        Time grid (s), ``t = 0`` when the lead reaches the entry point.

    Returns
    -------
    TurnMotionResult

    Raises
    ------
    InputError
        On a parameter out of range, including a turning (entry) radius too small
        for the longest link (:func:`coilpath.turn.geometry.minimum_turn_radius`).

    Examples
    --------
    >>> from coilpath.formation import Formation, bench_dragon
    >>> r = turn_motion(Formation(bench_dragon().bodies[:5]), t_start=-1.0, t_end=20.0, dt=7.0)
    >>> r.state.segment[:, 0].tolist()  # the lead on the in-spiral, arc 1, arc 2, the out-spiral
    [0, 1, 2, 3]
    """
    formation, v, turn, cost = _turn_motion_plan(formation, turn, lead_speed, t_start, t_end, dt)
    require(cost)
    t = time_grid(t_start, t_end, dt)
    before = max(0.0, -float(t[0]) * v) + chain_extent(formation)
    after = max(0.0, float(t[-1]) * v - turn.length) + 5.0
    paths = turn_paths(turn, before, after)
    state = place_on_turn(paths, formation, v * t, lead_speed=v, t=t)
    return TurnMotionResult(state, formation, turn, paths.path, v)


def _turn_motion_plan(formation, turn, lead_speed, t_start, t_end, dt):
    formation = check_formation(formation)
    v = check_positive("lead_speed", lead_speed, "m/s")
    turn = check_turn(turn, link=formation.longest_link)
    t0, step, n = time_grid_size(t_start, t_end, dt)
    t_last = t0 + step * (n - 1.0)
    H = formation.n_handles
    cost = placement_cost(n, H, field="formation" if H > n else window_field(step, 1.0, t0, float(t_end)))
    chain = chain_extent_estimate(formation)
    before = max(0.0, -t0 * v) + chain
    after = max(0.0, t_last * v - turn.length) + 5.0
    field, value = ("t_start", t0) if before > after else ("t_end", t_end)
    if chain > max(before - chain, after):  # the chain itself is what makes the path long
        field, value = "formation", f"{formation.n_bodies:,} bodies"
    check_path_resolution(formation, turn, max(before, after), field, value)
    return formation, v, turn, cost


@same_parameters(turn_motion)
def turn_motion_cost(*args, **kwargs) -> Cost:
    """What :func:`turn_motion` with the same arguments would cost, without doing it.

    The same validation (and errors) as :func:`turn_motion`; the estimate is the
    handle-steps ``times × handles`` at the measured placement throughput.
    ``field`` is ``"dt"`` (below 1 s) or the window end further from the entry
    (``"t_start"`` / ``"t_end"``) for too many times, ``"formation"`` for too many bodies.

    Examples
    --------
    >>> c = turn_motion_cost()
    >>> c.field, c.what
    ('formation', 'placing 201 times × 224 handles')
    >>> turn_motion_cost(dt=0.01).field
    'dt'
    """
    return _turn_motion_plan(**arguments(turn_motion, args, kwargs))[-1]


# ---------------------------------------------------------------------------
# Clearance through the turn and the entry-radius study
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class TurnClearanceResult:
    """Result of :func:`turn_clearance`.

    Attributes
    ----------
    min_clearance_m : float
        Smallest signed separation between non-neighbour bodies over the traversal
        (m); negative means overlap.
    at_lead_s_m : float
        Lead arc position of the minimum (m, 0 at the entry); equals the time at 1 m/s.
    pair : tuple of 2 ints
        Bodies of the minimum.
    min_speed_ratio : float
        Smallest handle speed ratio over the scan; <= 0 means the follower model
        breaks down (a handle would have to move backwards or jump).
    window_m : tuple of 2 floats
        Lead arc window (m).
    turn : Turnaround

    Examples
    --------
    >>> from coilpath.turn.geometry import s_curve
    >>> c = TurnClearanceResult(0.279, 18.5, (0, 16), 0.88, (-5.0, 340.0), s_curve(1.7))
    >>> c.collision_free, c.summary()["pair"]
    (True, [0, 16])
    """

    min_clearance_m: float
    at_lead_s_m: float
    pair: tuple[int, int]
    min_speed_ratio: float
    window_m: tuple[float, float]
    turn: Turnaround

    @property
    def collision_free(self) -> bool:
        return self.min_clearance_m > 0.0

    def summary(self) -> dict:
        return {
            "min_clearance_m": self.min_clearance_m,
            "at_time_s": self.at_lead_s_m,
            "pair": list(self.pair),
            "collision_free": self.collision_free,
        }


def turn_clearance(
    formation: Formation | None = None,
    *,
    turn: Turnaround | None = None,
    margin: float = 5.0,
    scan_step: float = 0.1,
    n_refine: int = 3,
    xtol: float = 1e-6,
    clearance_fn: ClearanceFn | None = None,
) -> TurnClearanceResult:
    """Minimum clearance between bodies while the formation traverses the turn.

    Coarse scan of lead positions over the traversal window (``scan_step``), then
    bounded Brent on the ``n_refine`` smallest local minima (±1 step brackets).

    Parameters
    ----------
    formation : Formation, optional
        Default: the 223-agent echelon.
    turn : Turnaround, optional
        The turn (:func:`turnaround_geometry`); default the contest's S-curve
        (pitch 1.7 m, R = 4.5 m, k = 2). Its entry radius is *not* checked
        against the link bound, so that the study can report infeasible turns.
    margin : float, default 5
        Window margin (m).
    scan_step : float, default 0.1
        Lead-position spacing of the scan (m).
    n_refine : int, default 3
        Local minima refined.
    xtol : float, default 1e-6
        Tolerance on the lead position of the minimum (m).
    clearance_fn : callable, optional
        ``clearance_fn(state, formation)`` returning an object with ``.value (T,)``
        (m) and ``.pair (T, 2)``; default :func:`coilpath.collision.clearance`.

    Returns
    -------
    TurnClearanceResult

    Examples
    --------
    >>> from coilpath.formation import Formation, bench_dragon
    >>> c = turn_clearance(Formation(bench_dragon().bodies[:10]), scan_step=0.5)
    >>> c.collision_free, c.min_speed_ratio > 0
    (True, True)
    """
    formation, turn, step, margin, n_refine, xtol, clearance_fn, cost = _clearance_plan(
        formation, turn, margin, scan_step, n_refine, xtol, clearance_fn
    )
    require(cost)
    paths, s_a, s_b = traversal(turn, formation, margin)
    c = clearance_scan(paths, formation, s_a, s_b, step=step, clearance_fn=clearance_fn, n_refine=n_refine, xtol=xtol)
    return TurnClearanceResult(c.min_clearance, c.at_lead_s, c.pair, c.min_speed_ratio, (s_a, s_b), turn)


def _clearance_plan(formation, turn, margin, scan_step, n_refine, xtol, clearance_fn):
    formation = check_formation(formation)
    fn = clearance_fn
    if fn is not None and not callable(fn):
        raise InputError("clearance_fn", "a function (state, formation) -> clearance", type(fn).__name__)
    fn = default_clearance() if fn is None else fn
    step = check_positive("scan_step", scan_step, "m")
    margin = check_positive("margin", margin, "m")
    n_refine = check_int("n_refine", n_refine, 1, MAX_CANDIDATES)
    xtol = check_positive("xtol", xtol, "m")
    turn = check_turn(turn)
    check_traversal_resolution(formation, turn, margin)
    cost = _turn_clearance_cost(formation, turn, margin, step, n_refine)
    return formation, turn, step, margin, n_refine, xtol, fn, cost


def _turn_clearance_cost(formation: Formation, turn: Turnaround, margin: float, step: float, n_refine: int) -> Cost:
    """The whole formation placed and its clearance taken at every scan position, plus ~30 per refined minimum."""
    from ..collision import clearance_cost

    s_a, s_b = traversal_estimate(formation, turn.s_exit, margin)
    with np.errstate(over="ignore", invalid="ignore"):
        n = max(3.0, float(np.ceil((s_b - s_a) / step)) + 1.0) + 30.0 * n_refine
    H = formation.n_handles
    place = placement_cost(min(n, 501.0), H)
    cl = clearance_cost(min(n, 501.0), formation.n_bodies, CLEARANCE_HORIZON)
    field = blame(formation=H / 224.0, scan_step=0.1 / step, margin=margin / 5.0, n_refine=n_refine / 3.0)
    return Cost(
        bytes=place.bytes + cl.bytes,
        seconds=(place.seconds + cl.seconds) * (n / min(n, 501.0)),
        what=f"a clearance scan of {format_count(n)} lead positions × {H:,} handles",
        field=field,
    )


@same_parameters(turn_clearance)
def turn_clearance_cost(*args, **kwargs) -> Cost:
    """What :func:`turn_clearance` with the same arguments would cost, without doing it.

    The same validation (and errors) as :func:`turn_clearance`; placements and exact
    clearances (:func:`coilpath.collision.clearance_cost`) of the whole formation at
    every scan position and about 30 per refined minimum.

    Examples
    --------
    >>> turn_clearance_cost().field
    'formation'
    """
    return _clearance_plan(**arguments(turn_clearance, args, kwargs))[-1]


@dataclass(frozen=True)
class EntryRadiusRow:
    """One entry radius of :func:`entry_radius_study`.

    Attributes
    ----------
    entry_radius : float
        m.
    length : float
        S-curve length (m).
    radii : tuple of 2 floats
        ``r1, r2`` (m).
    max_radius : float
        Largest distance of the S-curve from the origin (m).
    inside : bool
        S-curve inside the turning circle.
    link_fits : bool
        Entry radius >= :func:`~coilpath.turn.geometry.minimum_turn_radius` for the longest link.
    min_speed_ratio : float
        Smallest speed ratio over the traversal; <= 0 means the chain cannot follow.
    min_clearance : float
        m (negative: overlap).
    at_lead_s : float
        Lead arc position of the minimum clearance (m).
    pair : tuple of 2 ints
        Bodies of the minimum clearance.

    Examples
    --------
    >>> row = EntryRadiusRow(4.3, 12.99, (2.87, 1.44), 4.3, True, True, 0.5, -0.01, 20.0, (0, 9))
    >>> row.collision_free, row.feasible  # the bodies overlap: not feasible
    (False, False)
    """

    entry_radius: float
    length: float
    radii: tuple[float, float]
    max_radius: float
    inside: bool
    link_fits: bool
    min_speed_ratio: float
    min_clearance: float
    at_lead_s: float
    pair: tuple[int, int]

    @property
    def collision_free(self) -> bool:
        return self.min_clearance > 0.0

    @property
    def feasible(self) -> bool:
        """Inside the circle, link fits the tighter arc, chain can follow, collision-free."""
        return self.inside and self.link_fits and self.min_speed_ratio > 0.0 and self.collision_free

    def summary(self) -> dict:
        return {
            "entry_radius_m": self.entry_radius,
            "length_m": self.length,
            "radii_m": list(self.radii),
            "max_radius_m": self.max_radius,
            "inside": self.inside,
            "link_fits": self.link_fits,
            "min_speed_ratio": self.min_speed_ratio,
            "min_clearance_m": self.min_clearance,
            "at_time_s": self.at_lead_s,
            "pair": list(self.pair),
            "collision_free": self.collision_free,
            "feasible": self.feasible,
        }


@dataclass(frozen=True)
class EntryRadiusStudy:
    """Result of :func:`entry_radius_study`.

    Attributes
    ----------
    rows : tuple of EntryRadiusRow
        One per entry radius, in the order given.
    link_bound : float
        :func:`~coilpath.turn.geometry.minimum_turn_radius` for the longest link (m).
    shortest : EntryRadiusRow or None
        Shortest feasible turn of the family (refined between the grid points that
        bracket the feasibility boundary), None if no entry radius is feasible.

    Examples
    --------
    >>> from coilpath.formation import Formation, bench_dragon
    >>> s = entry_radius_study(Formation(bench_dragon().bodies[:6]), entry_radii=(4.3,), scan_step=1.0)
    >>> [r.feasible for r in s.rows], round(s.link_bound, 6), s.shortest.entry_radius
    ([True], 4.281459, 4.3)
    """

    rows: tuple[EntryRadiusRow, ...]
    link_bound: float
    shortest: EntryRadiusRow | None

    def summary(self) -> dict:
        return {
            "rows": [r.summary() for r in self.rows],
            "link_bound_m": self.link_bound,
            "shortest": None if self.shortest is None else self.shortest.summary(),
        }


def _with_entry(turn: Turnaround, entry_radius: float) -> Turnaround:
    """``turn``'s S-curve (pitch, turning radius, arc ratio) with another entry radius."""
    return s_curve(turn.pitch, turn.turn_radius, turn.ratio, entry_radius)


def _row(formation, turn, Re, bound, opts) -> EntryRadiusRow:
    c = turn_clearance(formation, turn=_with_entry(turn, Re), **opts)
    t = c.turn
    return EntryRadiusRow(
        entry_radius=t.entry_radius,
        length=t.length,
        radii=t.radii,
        max_radius=t.max_radius,
        inside=t.inside,
        link_fits=t.entry_radius >= bound,
        min_speed_ratio=c.min_speed_ratio,
        min_clearance=c.min_clearance_m,
        at_lead_s=c.at_lead_s_m,
        pair=c.pair,
    )


def entry_radius_study(
    formation: Formation | None = None,
    *,
    turn: Turnaround | None = None,
    entry_radii: Sequence[float] = DEFAULT_ENTRY_RADII,
    refine: bool = True,
    rtol: float = 1e-6,
    scan_step: float = 0.1,
    clearance_fn: ClearanceFn | None = None,
) -> EntryRadiusStudy:
    """Length, minimum clearance and feasibility of the S-curve for entry radii ``R' <= R``.

    The length ``√(R'² + b²) φ`` falls with ``R'``, so the shortest feasible turn is
    at the smallest feasible entry radius. With ``refine``, the boundary between the
    smallest feasible grid radius and the next smaller infeasible one is located by
    bisection on feasibility (to ``rtol`` relative in ``R'``); the link bound
    :func:`~coilpath.turn.geometry.minimum_turn_radius` is used exactly when it is the
    active constraint. Feasibility need not be monotone in ``R'``: only the bracket
    found by the grid is refined.

    Parameters
    ----------
    formation : Formation, optional
        Default: the 223-agent echelon.
    turn : Turnaround, optional
        The turn (:func:`turnaround_geometry`); default the contest's S-curve
        (pitch 1.7 m, R = 4.5 m, k = 2). Its pitch, turning radius and
        arc ratio are kept; its entry radius is replaced by each of ``entry_radii``.
    entry_radii : sequence of float
        Entry radii (m), each in ``(0, turn.turn_radius]``.
    refine : bool, default True
        Refine the shortest feasible turn between grid points.
    rtol : float, default 1e-6
        Relative tolerance of the refined entry radius.
    scan_step : float, default 0.1
        Lead-position spacing of the clearance scans (m).
    clearance_fn : callable, optional
        See :func:`turn_clearance`.

    Returns
    -------
    EntryRadiusStudy

    Raises
    ------
    InputError
        An entry radius outside ``(0, R]`` or another parameter out of range.

    Examples
    --------
    >>> from coilpath.formation import Formation, bench_dragon
    >>> s = entry_radius_study(Formation(bench_dragon().bodies[:6]), entry_radii=(4.5, 4.2), scan_step=1.0, rtol=1e-3)
    >>> [r.link_fits for r in s.rows], round(s.shortest.entry_radius, 6)  # the link bound decides
    ([True, False], 4.281459)
    """
    formation, turn, radii, rtol, cost = _entry_plan(
        formation, turn, entry_radii, refine, rtol, scan_step, clearance_fn
    )
    require(cost)
    bound = minimum_turn_radius(turn.pitch, turn.ratio, formation.longest_link)
    opts = {"scan_step": scan_step, "clearance_fn": clearance_fn}
    rows = tuple(_row(formation, turn, Re, bound, opts) for Re in radii)
    feas = sorted((r for r in rows if r.feasible), key=lambda r: r.entry_radius)
    shortest = feas[0] if feas else None
    if refine and shortest is not None:
        below = [r for r in rows if r.entry_radius < shortest.entry_radius]
        if below:
            lo_row = max(below, key=lambda r: r.entry_radius)
            lo, hi = lo_row.entry_radius, shortest.entry_radius
            best = shortest
            if lo < bound <= hi:  # the link bound cuts the bracket: nothing below it is feasible
                lo = bound
                row = _row(formation, turn, bound, bound, opts)
                if row.feasible:
                    best, hi = row, bound
            while hi - lo > rtol * hi:
                mid = 0.5 * (lo + hi)
                if not lo < mid < hi:  # the bracket is down to adjacent floats
                    break
                row = _row(formation, turn, mid, bound, opts)
                if row.feasible:
                    best, hi = row, mid
                else:
                    lo = mid
            shortest = best
    return EntryRadiusStudy(rows, bound, shortest)


def _entry_plan(formation, turn, entry_radii, refine, rtol, scan_step, clearance_fn):
    formation = check_formation(formation)
    turn = check_turn(turn)
    R = turn.turn_radius
    if isinstance(entry_radii, str | bytes) or not hasattr(entry_radii, "__len__"):
        raise InputError("entry_radii", "a sequence of entry radii in (0, turn_radius] m", entry_radii)
    if not 1 <= len(entry_radii) <= _MAX_ENTRY_RADII:
        raise InputError("entry_radii", f"1 to {_MAX_ENTRY_RADII} entry radii in (0, turn_radius] m", entry_radii)
    radii = [check_finite(f"entry_radii[{i}]", r) for i, r in enumerate(entry_radii)]
    for r in radii:
        if not 0.0 < r <= R:
            raise InputError("entry_radius", f"(0, {R:g}] m (inside the turning circle, R = turn_radius)", r)
    check_bool("refine", refine)
    rtol = check_range("rtol", rtol, 1e-12, 0.5, unit="(relative)")
    # Each row is one turn_clearance: validate it (and its turn) as that would, and size it; the
    # smallest and the largest entry radius bound the others (the turn's length grows with it).
    rows = [
        _clearance_plan(formation, _with_entry(turn, Re), 5.0, scan_step, 3, 1e-6, clearance_fn)
        for Re in sorted({min(radii), max(radii)})
    ]
    n_rows = len(radii)
    if refine and n_rows > 1:
        gaps = np.diff(np.sort(radii))
        n_rows += math.ceil(math.log2(max(float(gaps.max()) / (rtol * min(radii)), 1.0))) + 1
    each = max((r[-1] for r in rows), key=lambda c: c.seconds)
    field = "entry_radii" if len(radii) > 2 * len(DEFAULT_ENTRY_RADII) else ("rtol" if rtol < 1e-9 else each.field)
    cost = Cost(each.bytes, each.seconds * n_rows, f"{n_rows} clearance scans ({each.what})", field)
    return formation, turn, radii, rtol, cost


@same_parameters(entry_radius_study)
def entry_radius_study_cost(*args, **kwargs) -> Cost:
    """What :func:`entry_radius_study` with the same arguments would cost, without doing it.

    The same validation (and errors) as :func:`entry_radius_study`: one
    :func:`turn_clearance` per entry radius, and with ``refine`` the bisection
    steps down to ``rtol`` on the widest gap between radii.

    Examples
    --------
    >>> c = entry_radius_study_cost(entry_radii=(4.5, 4.3), refine=False)
    >>> c.what.startswith("2 clearance scans")
    True
    """
    return _entry_plan(**arguments(entry_radius_study, args, kwargs))[-1]
