"""Turnaround studies: the S-curve geometry, motion through the turn, the maximum
lead speed, and the entry-radius ("can the turn be shorter?") study.

Conventions
-----------
* Arc length ``s = 0`` at the entry point ``P``; the join of the two arcs is at
  ``turn.s_join`` and the exit ``−P`` at ``turn.s_exit = turn.length``.
* Time ``t = 0`` when the lead reaches ``P``.
* **Traversal window.** The formation "traverses the turn" while the lead goes from
  ``margin`` metres of arc before the entry point to the position at which the
  last handle (the tail's rear handle) is ``margin`` metres past the exit point
  (default ``margin = 5 m``). Outside it every handle is on a spiral, where all
  speed ratios are within ~1e-3 of one (below any peak of interest).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import minimize_scalar

from ..budget import Cost, require
from ..checks import check_array, check_bool, check_finite, check_int, check_positive, check_range
from ..errors import CoilpathError, InputError
from ..formation import Formation
from ..kinematics import (
    PLACEMENT_BYTES_PER_HANDLE_STEP,
    PLACEMENT_SECONDS_PER_HANDLE_STEP,
    ChainState,
    format_count,
    place_chain,
    placement_cost,
    time_grid,
    time_grid_size,
)
from ..paths import CompositePath
from ..turnaround import Turnaround, minimum_turn_radius, s_curve, turnaround_path
from .trajectory import check_formation, window_field

__all__ = [
    "CLEARANCE_HORIZON",
    "DEFAULT_ENTRY_RADII",
    "EntryRadiusRow",
    "EntryRadiusStudy",
    "MaxLeadSpeedResult",
    "TurnClearanceResult",
    "TurnMotionResult",
    "TurnPaths",
    "entry_radius_study",
    "entry_radius_study_cost",
    "max_lead_speed",
    "max_lead_speed_cost",
    "peak_speed_ratio",
    "place_on_turn",
    "turn_clearance",
    "turn_clearance_cost",
    "turn_motion",
    "turn_motion_cost",
    "turn_paths",
    "turnaround_geometry",
]

#: Default entry radii of :func:`entry_radius_study` (m).
DEFAULT_ENTRY_RADII = (4.5, 4.45, 4.4, 4.35, 4.3, 4.2815, 4.25, 4.2, 4.0)

_ENVELOPE_CHUNK = 80.0  # m of lead travel per placement call of the speed envelope
_MAX_CANDIDATES = 10_000  # most local maxima / minima refined
_MAX_ENTRY_RADII = 10_000  # most entry radii of one study
#: Time of the speed scans over the bare placement time of the handle-steps they place
#: (speed ratios, envelopes, Python overhead of small calls): max_lead_speed measured at
#: 0.6–0.8 of the estimate with factor 1 on the default run and on 1,002 handles; 1.2 keeps
#: the estimate above the measured time.
_SPEED_SCAN_FACTOR = 1.2


def _blame(**factors: float) -> str:
    """The parameter whose factor (its size over the default's) is largest: the one a user would change."""
    return max(factors.items(), key=lambda kv: kv[1])[0]


# ---------------------------------------------------------------------------
# Paths and fast placement
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class TurnPaths:
    """The composite path of a turnaround and its spirals alone.

    Attributes
    ----------
    turn : Turnaround
    path : CompositePath
        In-spiral + arc 1 + arc 2 + out-spiral, ``s = 0`` at the entry.
    inward : CompositePath
        The in-spiral segment of ``path`` alone (same ``s``), ending at the entry.
    outward : CompositePath
        The out-spiral segment of ``path`` alone (same ``s``), from the exit.

    Notes
    -----
    A one-segment path is evaluated with scalar coefficients and never crosses a
    joint, so handles known to be on one spiral are placed about twice as fast on it.
    """

    turn: Turnaround
    path: CompositePath
    inward: CompositePath
    outward: CompositePath


def turn_paths(turn: Turnaround, before: float, after: float) -> TurnPaths:
    """Build :class:`TurnPaths` with ``before`` m of in-spiral and ``after`` m of out-spiral."""
    path = turnaround_path(turn, before, after)
    inward = CompositePath(path.segments[:1], s_start=path.s_min)
    outward = CompositePath(path.segments[3:], s_start=float(path.joints[2]))
    return TurnPaths(turn, path, inward, outward)


def _chain_extent(formation: Formation) -> float:
    """Generous arc length (m) the formation occupies behind its lead (arc/chord slack included)."""
    return 1.1 * formation.total_link_length + 5.0


def _chain_extent_estimate(formation: Formation) -> float:
    """:func:`_chain_extent` from the runs (to rounding), without expanding the per-body arrays."""
    return 1.1 * float(np.sum(formation.run_counts * formation.run_links)) + 5.0


def _sub(formation: Formation, start: int, stop: int | None = None) -> Formation:
    return formation.sub(start, stop)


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
    """First handle certainly behind the entry (s < 0) when the lead is at most at ``s_max``.

    Handle k is at ``s <= s_lead − sum(links[:k])`` because a chord is never longer
    than its arc. None if even the last handle may be past the entry.
    """
    reach = s_max - np.concatenate(([0.0], np.cumsum(formation.links)))
    behind = np.flatnonzero(reach < -1e-9)
    return int(behind[0]) if behind.size else None


def place_on_turn(
    paths: TurnPaths,
    formation: Formation,
    s_lead: ArrayLike,
    lead_speed: float = 1.0,
    t: ArrayLike | None = None,
) -> ChainState:
    """:func:`~coilpath.kinematics.place_chain` on the turnaround path, split for speed.

    The front of the chain (handles that may be past the entry at some lead
    position) is placed on the full path, the rest — certainly behind the entry —
    on the in-spiral alone, starting from the last front handle. The result equals
    ``place_chain(paths.path, formation, s_lead, ...)`` to rounding (~1e-13 m).

    Parameters
    ----------
    paths : TurnPaths
    formation : Formation
    s_lead : array_like, shape (T,)
        Lead arc positions (m).
    lead_speed : float, default 1
        Lead speed (m/s).
    t : array_like, shape (T,), optional
        Times (s) carried into the result.

    Returns
    -------
    ChainState
    """
    if not isinstance(paths, TurnPaths):
        raise InputError("paths", "a TurnPaths (see turn_paths)", type(paths).__name__)
    formation = check_formation(formation)
    s_lead = np.atleast_1d(check_array("s_lead", s_lead, ndim=(0, 1), min_size=1))
    k = _first_behind(formation, float(s_lead.max()))
    if k is None or k >= formation.n_bodies:
        return place_chain(paths.path, formation, s_lead, lead_speed, t)
    k = max(k, 1)
    front = place_chain(paths.path, _sub(formation, 0, k), s_lead, lead_speed, t)
    back = place_chain(paths.inward, _sub(formation, k), front.s[:, -1], 1.0, t)
    return _concat(front, back)


def _front_ratios(paths: TurnPaths, formation: Formation, s_lead: np.ndarray) -> np.ndarray:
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
    sub = formation if k is None or k >= formation.n_bodies else _sub(formation, 0, max(k, 1))
    return place_chain(paths.path, sub, s_lead).speed


def _envelope(paths: TurnPaths, formation: Formation, s_lead: np.ndarray, chunk: float = _ENVELOPE_CHUNK):
    """``max_k v_k/v_lead`` and its first arg-max handle at sorted lead positions ``s_lead``.

    Chunks of ``chunk`` m of lead travel, so that each chunk places only the handles
    that may be past the entry (see :func:`_front_ratios`).
    """
    env = np.empty(s_lead.shape)
    arg = np.empty(s_lead.shape, dtype=np.intp)
    edges = np.searchsorted(s_lead, np.arange(s_lead[0], s_lead[-1] + chunk, chunk), side="left")
    edges = np.unique(np.concatenate((edges, [s_lead.size])))
    for i0, i1 in itertools.pairwise(edges):
        if i1 > i0:
            r = _front_ratios(paths, formation, s_lead[i0:i1])
            env[i0:i1] = r.max(axis=1)
            arg[i0:i1] = r.argmax(axis=1)
    return env, arg


# ---------------------------------------------------------------------------
# Geometry
# ---------------------------------------------------------------------------


def turnaround_geometry(
    pitch: float = 1.7,
    turn_radius: float = 4.5,
    ratio: float = 2.0,
    entry_radius: float | None = None,
) -> Turnaround:
    """The S-curve of the turnaround (see :func:`coilpath.turnaround.s_curve`).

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
    """
    return s_curve(pitch, turn_radius, ratio, entry_radius)


def _checked_turn(formation: Formation, pitch: float, turn_radius: float, ratio: float, entry_radius=None):
    """S-curve that the formation can traverse (longest link fits the tighter arc)."""
    return s_curve(pitch, turn_radius, ratio, entry_radius, link=formation.longest_link)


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
    pitch: float = 1.7,
    lead_speed: float = 1.0,
    turn_radius: float = 4.5,
    ratio: float = 2.0,
    entry_radius: float | None = None,
    t_start: float = -100.0,
    t_end: float = 100.0,
    dt: float = 1.0,
) -> TurnMotionResult:
    """Every handle's position and exact speed while the formation coils in, turns and coils out.

    Parameters
    ----------
    formation : Formation, optional
        Default: the 223-agent echelon.
    pitch : float, default 1.7
        m, > 0.
    lead_speed : float, default 1
        Constant lead speed (m/s), > 0.
    turn_radius, ratio, entry_radius : float
        The S-curve (see :func:`turnaround_geometry`).
    t_start, t_end, dt : float
        Time grid (s), ``t = 0`` when the lead reaches the entry point.

    Returns
    -------
    TurnMotionResult

    Raises
    ------
    InputError
        On a parameter out of range, including a turning (entry) radius too small
        for the longest link (:func:`coilpath.turnaround.minimum_turn_radius`).
    """
    formation, v, turn, cost = _turn_motion_plan(
        formation, pitch, lead_speed, turn_radius, ratio, entry_radius, t_start, t_end, dt
    )
    require(cost)
    t = time_grid(t_start, t_end, dt)
    before = max(0.0, -float(t[0]) * v) + _chain_extent(formation)
    after = max(0.0, float(t[-1]) * v - turn.length) + 5.0
    paths = turn_paths(turn, before, after)
    state = place_on_turn(paths, formation, v * t, lead_speed=v, t=t)
    return TurnMotionResult(state, formation, turn, paths.path, v)


def _turn_motion_plan(formation, pitch, lead_speed, turn_radius, ratio, entry_radius, t_start, t_end, dt):
    formation = check_formation(formation)
    v = check_positive("lead_speed", lead_speed, "m/s")
    turn = _checked_turn(formation, pitch, turn_radius, ratio, entry_radius)
    t0, step, n = time_grid_size(t_start, t_end, dt)
    t_last = t0 + step * (n - 1.0)
    H = formation.n_handles
    cost = placement_cost(n, H, field="formation" if H > n else window_field(step, 1.0, t0, float(t_end)))
    chain = _chain_extent_estimate(formation)
    before = max(0.0, -t0 * v) + chain
    after = max(0.0, t_last * v - turn.length) + 5.0
    field, value = ("t_start", t0) if before > after else ("t_end", t_end)
    if chain > max(before - chain, after):  # the chain itself is what makes the path long
        field, value = "formation", f"{formation.n_bodies:,} bodies"
    _check_turn_resolution(formation, turn, max(before, after), field, value)
    return formation, v, turn, cost


def turn_motion_cost(
    formation: Formation | None = None,
    *,
    pitch: float = 1.7,
    lead_speed: float = 1.0,
    turn_radius: float = 4.5,
    ratio: float = 2.0,
    entry_radius: float | None = None,
    t_start: float = -100.0,
    t_end: float = 100.0,
    dt: float = 1.0,
) -> Cost:
    """What :func:`turn_motion` with the same arguments would cost, without doing it.

    The same validation (and errors) as :func:`turn_motion`; the estimate is the
    handle-steps ``times × handles`` at the measured placement throughput.
    ``field`` is ``"dt"`` (below 1 s) or the window end further from the entry
    (``"t_start"`` / ``"t_end"``) for too many times, ``"formation"`` for too many bodies.
    """
    return _turn_motion_plan(formation, pitch, lead_speed, turn_radius, ratio, entry_radius, t_start, t_end, dt)[-1]


def _check_traversal_resolution(formation: Formation, turn: Turnaround, margin: float) -> None:
    """The resolution check of the traversal window's paths, naming the margin or the formation (the longer)."""
    s_a, s_b = _traversal_estimate(formation, turn, margin)
    chain = _chain_extent_estimate(formation)
    field, value = ("formation", f"{formation.n_bodies:,} bodies") if chain > margin else ("margin", margin)
    _check_turn_resolution(formation, turn, max(-s_a, s_b) + chain + 10.0, field, value)


def _check_turn_resolution(formation: Formation, turn: Turnaround, extent: float, field: str, value: float) -> None:
    """Refuse a turnaround path ``extent`` m of spiral long whose far end float precision cannot resolve.

    The far end of a spiral ``extent`` metres of arc beyond the entry is at
    ``S(φ) ≈ S(θ_entry) + extent`` with ``S ≈ bφ²/2``; one ulp there (in angle, arc
    length and position, :func:`coilpath.paths.spiral_resolution`) must be at most
    :data:`~coilpath.kinematics.RESOLUTION_FRACTION` of the shortest link.
    """
    from ..kinematics import RESOLUTION_FRACTION
    from ..paths import spiral_resolution

    b = turn.pitch / (2.0 * math.pi)
    far = math.sqrt(2.0 * (0.5 * b * turn.theta_entry**2 + extent + 1.0) / b) + turn.theta_entry
    res = spiral_resolution(turn.pitch, far) if math.isfinite(far) else math.inf
    L = formation.shortest_link
    if not res <= RESOLUTION_FRACTION * L:
        raise InputError(
            field,
            f"a window whose path float precision can resolve: {extent:.3g} m of spiral beyond the turn is "
            f"resolved only to {res:.3g} m, over {RESOLUTION_FRACTION:g} of the {L:g} m link",
            value,
        )


# ---------------------------------------------------------------------------
# Traversal window
# ---------------------------------------------------------------------------


def _traversal(formation: Formation, turn: Turnaround, margin: float) -> tuple[TurnPaths, float, float]:
    """Paths and the lead window ``[s_a, s_b]`` of a full traversal (see module notes).

    ``s_a = −margin``; ``s_b`` puts the last handle at ``s_exit + margin``, found by
    Newton's method with the exact derivative ``ds_tail/ds_lead = v_tail/v_lead``.
    There every handle is on the out-spiral, so the chain is placed on it alone.
    """
    extent = _chain_extent(formation)
    paths = turn_paths(turn, margin + extent, margin + extent + 10.0)
    target = turn.s_exit + margin
    s_b = target + 1.02 * formation.total_link_length
    for _ in range(20):
        try:
            st = place_chain(paths.outward, formation, [s_b])
        except CoilpathError:  # the tail would still be in the turn: use the whole path
            st = place_chain(paths.path, formation, [s_b])
        step = (target - float(st.s[0, -1])) / float(st.speed[0, -1])
        s_b += step
        if abs(step) <= 1e-9 * (1.0 + abs(s_b)):
            break
    return paths, -margin, s_b


# ---------------------------------------------------------------------------
# Maximum lead speed
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class MaxLeadSpeedResult:
    """Result of :func:`max_lead_speed`.

    Attributes
    ----------
    speed_mps : float
        Largest constant lead speed keeping every handle at or below the limit (m/s).
    peak_ratio : float
        Largest speed ratio ``v_k / v_lead`` over the traversal.
    at_lead_s_m : float
        Lead arc position at the peak (m, 0 at the entry).
    at_time_s : float
        Time of the peak at 1 m/s lead speed, ``at_lead_s_m / (1 m/s)`` (s, 0 at entry).
        (At the maximum speed the same instant is ``at_lead_s_m / speed_mps``.)
    handle : int
        First handle attaining the peak (handles on the same arc share it exactly).
    speed_limit : float
        m/s.
    window_m : tuple of 2 floats
        Lead arc window of the traversal (m).
    turn : Turnaround
    """

    speed_mps: float
    peak_ratio: float
    at_lead_s_m: float
    at_time_s: float
    handle: int
    speed_limit: float
    window_m: tuple[float, float]
    turn: Turnaround

    def summary(self) -> dict:
        """The ``"max_lead_speed"`` entry of summary.json."""
        return {
            "speed_mps": self.speed_mps,
            "peak_ratio": self.peak_ratio,
            "at_time_s": self.at_time_s,
            "handle": self.handle,
        }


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


def peak_speed_ratio(
    paths: TurnPaths,
    formation: Formation,
    s_a: float,
    s_b: float,
    *,
    step: float = 0.25,
    n_candidates: int = 4,
    xtol: float = 1e-9,
) -> tuple[float, float, int]:
    """Largest speed ratio ``max_k v_k / v_lead`` for lead positions in ``[s_a, s_b]``.

    Coarse scan of the envelope over all handles every ``step`` m of lead travel, then
    bracket shrinking on the envelope around the ``n_candidates`` best local maxima (the
    peak may switch handles inside a bracket), to ``xtol`` in lead position.

    Returns
    -------
    peak : float
    at_lead_s : float
        Lead arc position of the peak (m).
    handle : int
        First handle attaining it.
    """
    if not isinstance(paths, TurnPaths):
        raise InputError("paths", "a TurnPaths (see turn_paths)", type(paths).__name__)
    formation = check_formation(formation)
    s_a, s_b = check_finite("s_a", s_a), check_finite("s_b", s_b)
    if not s_a < s_b:
        raise InputError("s_b", f"> s_a = {s_a:g} m", s_b)
    step = check_positive("step", step, "m")
    n_candidates = check_int("n_candidates", n_candidates, 1, _MAX_CANDIDATES)
    xtol = check_positive("xtol", xtol, "m")
    n = max(3, math.ceil((s_b - s_a) / step) + 1)
    grid = np.linspace(s_a, s_b, n)
    env, _ = _envelope(paths, formation, grid)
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
        x, v = _zoom_max(lambda x: _front_ratios(paths, formation, x).max(axis=1), lo, hi, xtol)
        if v > best_v:
            best_v, best_x = v, x
    r = _front_ratios(paths, formation, np.array([best_x]))[0]
    peak = float(r.max())
    handle = int(np.flatnonzero(r >= peak * (1.0 - 1e-9))[0])
    return peak, best_x, handle


@dataclass(frozen=True)
class _SpeedPlan:
    formation: Formation
    turn: Turnaround
    limit: float
    margin: float
    step: float
    cost: Cost


def _handles_within(formation: Formation, reach: np.ndarray) -> np.ndarray:
    """Handles ``k`` whose links in front of them add up to at most ``reach`` (m), from the runs: (len(reach),)."""
    counts, links = formation.run_counts.astype(float), formation.run_links
    ends = np.cumsum(counts * links)  # arc of chain behind the lead at each run's end
    starts = ends - counts * links
    r = np.maximum(np.asarray(reach, dtype=float), 0.0)[:, None]
    inside = np.clip(np.floor((r - starts[None, :]) / links[None, :]) + 1.0, 0.0, counts[None, :])
    return np.minimum(1.0 + inside.sum(axis=1), formation.n_handles)


def _traversal_estimate(formation: Formation, turn: Turnaround, margin: float) -> tuple[float, float]:
    """The lead window ``[s_a, s_b]`` of :func:`_traversal`, estimated without placing anything."""
    total = float(np.sum(formation.run_counts * formation.run_links))
    return -margin, turn.s_exit + margin + 1.05 * total


def _speed_scan_cost(formation, turn, margin, step, n_candidates, xtol, field_step) -> Cost:
    """Placements of :func:`peak_speed_ratio` over the traversal window: coarse scan and refinement."""
    s_a, s_b = _traversal_estimate(formation, turn, margin)
    with np.errstate(over="ignore", invalid="ignore"):
        n_grid = max(3.0, float(np.ceil((s_b - s_a) / step)) + 1.0)
    # Each 80 m chunk of lead positions places the handles that may be past the entry.
    xs = np.linspace(s_a, s_b, 257)
    front = _handles_within(formation, xs + _ENVELOPE_CHUNK)
    iters = max(1.0, math.ceil(math.log(max(step / xtol, 1.0)) / math.log(16.0)) + 1.0)
    refine = n_candidates * iters * 33.0 * float(front[-1])
    steps = n_grid * float(front.mean()) + refine + 20.0 * formation.n_handles
    per_chunk = min(n_grid, _ENVELOPE_CHUNK / step + 1.0) * float(front.max())
    H = formation.n_handles
    field = _blame(
        formation=H / 224.0,
        **{field_step: 0.25 / step},
        margin=margin / 5.0,
        xtol=iters / 8.0,
        n_candidates=n_candidates / 4.0,
    )
    return Cost(
        bytes=PLACEMENT_BYTES_PER_HANDLE_STEP * max(per_chunk, 33.0 * float(front[-1])),
        seconds=_SPEED_SCAN_FACTOR * PLACEMENT_SECONDS_PER_HANDLE_STEP * steps,
        what=f"a speed scan of {format_count(n_grid)} lead positions × up to {H:,} handles",
        field=field,
    )


def _max_speed_plan(formation, pitch, turn_radius, ratio, speed_limit, entry_radius, margin, scan_step, n_cand, xtol):
    formation = check_formation(formation)
    limit = check_positive("speed_limit", speed_limit, "m/s")
    margin = check_positive("margin", margin, "m")
    step = check_positive("scan_step", scan_step, "m")
    n_cand = check_int("n_candidates", n_cand, 1, _MAX_CANDIDATES)
    xtol = check_positive("xtol", xtol, "m")
    turn = _checked_turn(formation, pitch, turn_radius, ratio, entry_radius)
    _check_traversal_resolution(formation, turn, margin)
    cost = _speed_scan_cost(formation, turn, margin, step, n_cand, xtol, "scan_step")
    return _SpeedPlan(formation, turn, limit, margin, step, cost)


def max_lead_speed_cost(
    formation: Formation | None = None,
    *,
    pitch: float = 1.7,
    turn_radius: float = 4.5,
    ratio: float = 2.0,
    speed_limit: float = 2.0,
    entry_radius: float | None = None,
    margin: float = 5.0,
    scan_step: float = 0.25,
    n_candidates: int = 4,
    xtol: float = 1e-9,
) -> Cost:
    """What :func:`max_lead_speed` with the same arguments would cost, without doing it.

    The same validation (and errors) as :func:`max_lead_speed`. The estimate counts
    the handle placements of the coarse scan (only the handles that may be past the
    entry, per 80 m chunk of lead positions) and of the refinement (33 points per
    bracket shrink of 16×, ``n_candidates`` brackets) at the measured placement
    throughput.
    """
    return _max_speed_plan(
        formation, pitch, turn_radius, ratio, speed_limit, entry_radius, margin, scan_step, n_candidates, xtol
    ).cost


def max_lead_speed(
    formation: Formation | None = None,
    *,
    pitch: float = 1.7,
    turn_radius: float = 4.5,
    ratio: float = 2.0,
    speed_limit: float = 2.0,
    entry_radius: float | None = None,
    margin: float = 5.0,
    scan_step: float = 0.25,
    n_candidates: int = 4,
    xtol: float = 1e-9,
) -> MaxLeadSpeedResult:
    """Largest constant lead speed for which no handle exceeds ``speed_limit`` in the turn.

    Every speed is the lead speed times a ratio that depends only on the lead's arc
    position, so the answer is ``speed_limit / peak_ratio`` with the peak taken over
    all handles and the traversal window (module notes). The peak is found by a
    coarse scan of lead positions (``scan_step``), then each of the best
    ``n_candidates`` local maxima of the envelope ``max_k ratio_k`` is refined on the
    bracket of ±1 scan step around it by vectorised bracket shrinking (33 points
    per placement call, the bracket shrinks 16× per call) on the envelope of the
    handles up to the last one within 5 % of the envelope there — the peak may
    switch handles inside the bracket, and one call serves all of them. This
    converges like golden section (kinks allowed) at a fraction of the calls that
    per-handle Brent would need. Candidates whose grid value plus twice the largest
    neighbouring change cannot reach the best refined peak are skipped.

    Parameters
    ----------
    formation : Formation, optional
        Default: the 223-agent echelon.
    pitch, turn_radius, ratio, entry_radius : float
        The turnaround (m, m, -, m).
    speed_limit : float, default 2
        Largest admissible handle speed (m/s), > 0.
    margin : float, default 5
        Window margin before the entry and past the exit (m), > 0.
    scan_step : float, default 0.25
        Coarse-scan spacing of lead positions (m), > 0.
    n_candidates : int, default 4
        Local maxima refined.
    xtol : float, default 1e-9
        Absolute tolerance on the lead position of the peak (m).

    Returns
    -------
    MaxLeadSpeedResult

    Raises
    ------
    InputError
        ``speed_limit <= 0`` or another parameter out of range.
    """
    plan = _max_speed_plan(
        formation, pitch, turn_radius, ratio, speed_limit, entry_radius, margin, scan_step, n_candidates, xtol
    )
    require(plan.cost)
    formation, turn, limit, margin, step = plan.formation, plan.turn, plan.limit, plan.margin, plan.step
    paths, s_a, s_b = _traversal(formation, turn, margin)
    peak, x, handle = peak_speed_ratio(paths, formation, s_a, s_b, step=step, n_candidates=n_candidates, xtol=xtol)
    return MaxLeadSpeedResult(
        speed_mps=limit / peak,
        peak_ratio=float(peak),
        at_lead_s_m=x,
        at_time_s=x / 1.0,
        handle=handle,
        speed_limit=limit,
        window_m=(s_a, s_b),
        turn=turn,
    )


# ---------------------------------------------------------------------------
# Clearance through the turn and the entry-radius study
# ---------------------------------------------------------------------------

ClearanceFn = Callable[[ChainState, Formation], Any]


#: Clearances are exact up to this level (m) and saturate above it (collision broad phase).
CLEARANCE_HORIZON = 2.0


def _default_clearance() -> ClearanceFn:
    from ..collision import clearance  # the collision layer (exact SAT model)

    return lambda state, formation: clearance(state, formation, horizon=CLEARANCE_HORIZON)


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


def _min_clearance(paths, formation, s_a, s_b, step, clearance_fn, n_refine, xtol):
    grid = np.linspace(s_a, s_b, max(3, math.ceil((s_b - s_a) / step) + 1))
    h = grid[1] - grid[0]
    values = []
    min_ratio = np.inf
    for chunk in np.array_split(grid, max(1, grid.size // 500)):
        st = place_on_turn(paths, formation, chunk)
        min_ratio = min(min_ratio, float(st.speed.min()))
        values.append(np.asarray(clearance_fn(st, formation).value, dtype=float))
    val = np.concatenate(values)
    padded = np.concatenate(([np.inf], val, [np.inf]))
    is_min = (padded[1:-1] <= padded[:-2]) & (padded[1:-1] < padded[2:])
    cand = np.flatnonzero(is_min)
    cand = cand[np.argsort(val[cand], kind="stable")][: max(1, int(n_refine))]

    def f(x: float) -> float:
        return float(np.asarray(clearance_fn(place_on_turn(paths, formation, [x]), formation).value)[0])

    best_x, best_v = float(grid[cand[0]]), float(val[cand[0]])
    for i in cand:
        lo, hi = max(s_a, grid[i] - h), min(s_b, grid[i] + h)
        res = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": xtol})
        if float(res.fun) < best_v:
            best_x, best_v = float(res.x), float(res.fun)
    c = clearance_fn(place_on_turn(paths, formation, [best_x]), formation)
    pair = tuple(int(v) for v in np.asarray(c.pair)[0])
    return best_v, best_x, pair, min_ratio


def turn_clearance(
    formation: Formation | None = None,
    *,
    pitch: float = 1.7,
    turn_radius: float = 4.5,
    ratio: float = 2.0,
    entry_radius: float | None = None,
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
    pitch, turn_radius, ratio, entry_radius : float
        The turnaround. The entry radius is *not* checked against the link bound, so
        that the study can report infeasible turns.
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
    """
    formation, turn, step, margin, n_refine, xtol, clearance_fn, cost = _clearance_plan(
        formation, pitch, turn_radius, ratio, entry_radius, margin, scan_step, n_refine, xtol, clearance_fn
    )
    require(cost)
    paths, s_a, s_b = _traversal(formation, turn, margin)
    v, x, pair, min_ratio = _min_clearance(paths, formation, s_a, s_b, step, clearance_fn, n_refine, xtol)
    return TurnClearanceResult(v, x, pair, min_ratio, (s_a, s_b), turn)


def _clearance_plan(formation, pitch, turn_radius, ratio, entry_radius, margin, scan_step, n_refine, xtol, fn):
    formation = check_formation(formation)
    if fn is not None and not callable(fn):
        raise InputError("clearance_fn", "a function (state, formation) -> clearance", type(fn).__name__)
    fn = _default_clearance() if fn is None else fn
    step = check_positive("scan_step", scan_step, "m")
    margin = check_positive("margin", margin, "m")
    n_refine = check_int("n_refine", n_refine, 1, _MAX_CANDIDATES)
    xtol = check_positive("xtol", xtol, "m")
    turn = s_curve(pitch, turn_radius, ratio, entry_radius)
    _check_traversal_resolution(formation, turn, margin)
    cost = _turn_clearance_cost(formation, turn, margin, step, n_refine)
    return formation, turn, step, margin, n_refine, xtol, fn, cost


def _turn_clearance_cost(formation: Formation, turn: Turnaround, margin: float, step: float, n_refine: int) -> Cost:
    """The whole formation placed and its clearance taken at every scan position, plus ~30 per refined minimum."""
    from ..collision import clearance_cost

    s_a, s_b = _traversal_estimate(formation, turn, margin)
    with np.errstate(over="ignore", invalid="ignore"):
        n = max(3.0, float(np.ceil((s_b - s_a) / step)) + 1.0) + 30.0 * n_refine
    H = formation.n_handles
    place = placement_cost(min(n, 501.0), H)
    cl = clearance_cost(min(n, 501.0), formation.n_bodies, CLEARANCE_HORIZON)
    field = _blame(formation=H / 224.0, scan_step=0.1 / step, margin=margin / 5.0, n_refine=n_refine / 3.0)
    return Cost(
        bytes=place.bytes + cl.bytes,
        seconds=(place.seconds + cl.seconds) * (n / min(n, 501.0)),
        what=f"a clearance scan of {format_count(n)} lead positions × {H:,} handles",
        field=field,
    )


def turn_clearance_cost(
    formation: Formation | None = None,
    *,
    pitch: float = 1.7,
    turn_radius: float = 4.5,
    ratio: float = 2.0,
    entry_radius: float | None = None,
    margin: float = 5.0,
    scan_step: float = 0.1,
    n_refine: int = 3,
    xtol: float = 1e-6,
    clearance_fn: ClearanceFn | None = None,
) -> Cost:
    """What :func:`turn_clearance` with the same arguments would cost, without doing it.

    The same validation (and errors) as :func:`turn_clearance`; placements and exact
    clearances (:func:`coilpath.collision.clearance_cost`) of the whole formation at
    every scan position and about 30 per refined minimum.
    """
    return _clearance_plan(
        formation, pitch, turn_radius, ratio, entry_radius, margin, scan_step, n_refine, xtol, clearance_fn
    )[-1]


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
        Entry radius >= :func:`~coilpath.turnaround.minimum_turn_radius` for the longest link.
    min_speed_ratio : float
        Smallest speed ratio over the traversal; <= 0 means the chain cannot follow.
    min_clearance : float
        m (negative: overlap).
    at_lead_s : float
        Lead arc position of the minimum clearance (m).
    pair : tuple of 2 ints
        Bodies of the minimum clearance.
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
        :func:`~coilpath.turnaround.minimum_turn_radius` for the longest link (m).
    shortest : EntryRadiusRow or None
        Shortest feasible turn of the family (refined between the grid points that
        bracket the feasibility boundary), None if no entry radius is feasible.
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


def _row(formation, pitch, turn_radius, ratio, Re, bound, opts) -> EntryRadiusRow:
    c = turn_clearance(formation, pitch=pitch, turn_radius=turn_radius, ratio=ratio, entry_radius=Re, **opts)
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
    pitch: float = 1.7,
    turn_radius: float = 4.5,
    ratio: float = 2.0,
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
    :func:`~coilpath.turnaround.minimum_turn_radius` is used exactly when it is the
    active constraint. Feasibility need not be monotone in ``R'``: only the bracket
    found by the grid is refined.

    Parameters
    ----------
    formation : Formation, optional
        Default: the 223-agent echelon.
    pitch, turn_radius, ratio : float
        m, m, -.
    entry_radii : sequence of float
        Entry radii (m), each in ``(0, turn_radius]``.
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
    """
    formation, radii, rtol, cost = _entry_plan(
        formation, pitch, turn_radius, ratio, entry_radii, refine, rtol, scan_step, clearance_fn
    )
    require(cost)
    bound = minimum_turn_radius(pitch, ratio, formation.longest_link)
    opts = {"scan_step": scan_step, "clearance_fn": clearance_fn}
    rows = tuple(_row(formation, pitch, turn_radius, ratio, Re, bound, opts) for Re in radii)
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
                row = _row(formation, pitch, turn_radius, ratio, bound, bound, opts)
                if row.feasible:
                    best, hi = row, bound
            while hi - lo > rtol * hi:
                mid = 0.5 * (lo + hi)
                if not lo < mid < hi:  # the bracket is down to adjacent floats
                    break
                row = _row(formation, pitch, turn_radius, ratio, mid, bound, opts)
                if row.feasible:
                    best, hi = row, mid
                else:
                    lo = mid
            shortest = best
    return EntryRadiusStudy(rows, bound, shortest)


def _entry_plan(formation, pitch, turn_radius, ratio, entry_radii, refine, rtol, scan_step, clearance_fn):
    formation = check_formation(formation)
    R = check_positive("turn_radius", turn_radius, "m")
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
        _clearance_plan(formation, pitch, R, ratio, Re, 5.0, scan_step, 3, 1e-6, clearance_fn)
        for Re in sorted({min(radii), max(radii)})
    ]
    n_rows = len(radii)
    if refine and n_rows > 1:
        gaps = np.diff(np.sort(radii))
        n_rows += math.ceil(math.log2(max(float(gaps.max()) / (rtol * min(radii)), 1.0))) + 1
    each = max((r[-1] for r in rows), key=lambda c: c.seconds)
    field = "entry_radii" if len(radii) > 2 * len(DEFAULT_ENTRY_RADII) else ("rtol" if rtol < 1e-9 else each.field)
    cost = Cost(each.bytes, each.seconds * n_rows, f"{n_rows} clearance scans ({each.what})", field)
    return formation, radii, rtol, cost


def entry_radius_study_cost(
    formation: Formation | None = None,
    *,
    pitch: float = 1.7,
    turn_radius: float = 4.5,
    ratio: float = 2.0,
    entry_radii: Sequence[float] = DEFAULT_ENTRY_RADII,
    refine: bool = True,
    rtol: float = 1e-6,
    scan_step: float = 0.1,
    clearance_fn: ClearanceFn | None = None,
) -> Cost:
    """What :func:`entry_radius_study` with the same arguments would cost, without doing it.

    The same validation (and errors) as :func:`entry_radius_study`: one
    :func:`turn_clearance` per entry radius, and with ``refine`` the bisection
    steps down to ``rtol`` on the widest gap between radii.
    """
    return _entry_plan(formation, pitch, turn_radius, ratio, entry_radii, refine, rtol, scan_step, clearance_fn)[-1]
