"""The clearance through the turn and the entry-radius ("can the turn be shorter?") study.

The formation traverses the turn (the window of :mod:`coilpath.studies.turn`); the
clearance is the exact one of :mod:`coilpath.collision`, scanned and refined by the
traversal engine (:func:`coilpath.turn.traversal.clearance_scan`). The entry-radius
study repeats it for S-curves that start further in, ``R' <= R``. Each study has a
``_cost`` twin with the same parameters (see :mod:`coilpath.studies`).

Examples
--------
>>> from coilpath.formation import Formation, bench_dragon
>>> c = turn_clearance(Formation(bench_dragon().bodies[:10]), scan_step=0.5)
>>> c.collision_free
True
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
from ..kinematics import format_count, placement_cost
from ..turn.geometry import Turnaround, check_turn, minimum_turn_radius, s_curve
from ..turn.sizing import check_traversal_resolution, traversal_estimate
from ..turn.traversal import (
    CLEARANCE_HORIZON,
    MAX_CANDIDATES,
    ClearanceFn,
    clearance_scan,
    default_clearance,
    traversal,
)
from .trajectory import blame, check_formation

__all__ = [
    "DEFAULT_ENTRY_RADII",
    "EntryRadiusRow",
    "EntryRadiusStudy",
    "TurnClearanceResult",
    "entry_radius_study",
    "entry_radius_study_cost",
    "turn_clearance",
    "turn_clearance_cost",
]

#: Default entry radii of :func:`entry_radius_study` (m).
DEFAULT_ENTRY_RADII = (4.5, 4.45, 4.4, 4.35, 4.3, 4.2815, 4.25, 4.2, 4.0)

_MAX_ENTRY_RADII = 10_000  # most entry radii of one study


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
        return _clearance_summary(self.min_clearance_m, self.at_lead_s_m, self.pair)


def _clearance_summary(min_clearance: float, at_lead_s: float, pair: tuple[int, int]) -> dict:
    """The clearance keys of summary.json, shared by the clearance study and each entry-radius row."""
    return {
        "min_clearance_m": min_clearance,
        "at_time_s": at_lead_s,  # the lead's arc position is the time at 1 m/s
        "pair": list(pair),
        "collision_free": min_clearance > 0.0,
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
        The S-curve whose traversal is scanned (:func:`~coilpath.studies.turn.turnaround_geometry`;
        default the contest's). Its entry radius is *not* checked against the link
        bound, so that the study can report infeasible turns.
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
            **_clearance_summary(self.min_clearance, self.at_lead_s, self.pair),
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
        The S-curve to start further in (default the contest's): its pitch, turning
        radius and arc ratio are kept, its entry radius is replaced by each of
        ``entry_radii``.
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
