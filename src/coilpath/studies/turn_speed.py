"""The maximum lead speed through the turn: the largest constant lead speed at which no
handle exceeds the speed limit while the formation coils in, turns and coils out.

Every handle speed is the lead speed times a ratio that depends only on the lead's
arc position, so the answer is ``speed_limit / peak ratio``; the peak is found by the
traversal engine (:func:`coilpath.turn.traversal.peak_speed_ratio`) over the
traversal window of :mod:`coilpath.studies.turn`. The result also carries the
speed-ratio profile of every handle that the speed-ratio figure draws.

Examples
--------
>>> from coilpath.formation import Formation, bench_dragon
>>> head = Formation(bench_dragon().bodies[:8])  # the echelon's first links hold its peak
>>> r = max_lead_speed(head, speed_limit=2.0, n_profile=0)
>>> round(r.speed_mps, 6), round(r.peak_ratio, 6), r.handle
(1.246266, 1.604793, 3)
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..budget import Cost, arguments, require, same_parameters
from ..checks import check_int, check_positive
from ..formation import Formation
from ..kinematics import (
    PLACEMENT_BYTES_PER_HANDLE_STEP,
    PLACEMENT_SECONDS_PER_HANDLE_STEP,
    format_count,
    placement_cost,
)
from ..turn.geometry import Turnaround, check_turn
from ..turn.sizing import check_traversal_resolution, handles_within, traversal_estimate
from ..turn.traversal import (
    ENVELOPE_CHUNK,
    PeakSearch,
    TurnPaths,
    check_search,
    peak_speed_ratio,
    speed_profile,
    traversal,
)
from .trajectory import blame, check_formation

__all__ = ["MaxLeadSpeedResult", "max_lead_speed", "max_lead_speed_cost"]

_MAX_PROFILE = 100_000  # most lead positions of the speed-ratio profile
_PROFILE_CHUNK = 100  # lead positions per placement call of the profile

#: Time of the speed scans over the bare placement time of the handle-steps they place
#: (speed ratios, envelopes, Python overhead of small calls): max_lead_speed measured at
#: 0.6–0.8 of the estimate with factor 1 on the default run and on 1,002 handles; 1.2 keeps
#: the estimate above the measured time.
_SPEED_SCAN_FACTOR = 1.2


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
    profile_s : ndarray, shape (M,)
        Lead arc positions of the speed-ratio profile (m; = time at 1 m/s): ``n_profile``
        points evenly spaced on ``[−0.25, 3] × turn.length``, clipped to the window.
    profile_ratio : ndarray, shape (M, H)
        Speed ratio ``v_k / v_lead`` of every handle at ``profile_s`` (what the
        speed-ratio figure draws).

    Examples
    --------
    >>> from coilpath.formation import Formation, bench_dragon
    >>> r = max_lead_speed(Formation(bench_dragon().bodies[:8]), n_profile=50)
    >>> r.summary()["handle"], r.profile_s.shape, r.profile_ratio.shape
    (3, (50,), (50, 9))
    """

    speed_mps: float
    peak_ratio: float
    at_lead_s_m: float
    at_time_s: float
    handle: int
    speed_limit: float
    window_m: tuple[float, float]
    turn: Turnaround
    profile_s: np.ndarray = dataclasses.field(default_factory=lambda: np.empty(0), repr=False, compare=False)
    profile_ratio: np.ndarray = dataclasses.field(default_factory=lambda: np.empty((0, 0)), repr=False, compare=False)

    def summary(self) -> dict:
        """The ``"max_lead_speed"`` entry of summary.json."""
        return {
            "speed_mps": self.speed_mps,
            "peak_ratio": self.peak_ratio,
            "at_time_s": self.at_time_s,
            "handle": self.handle,
        }


@dataclass(frozen=True)
class _SpeedPlan:
    formation: Formation
    turn: Turnaround
    limit: float
    margin: float
    search: PeakSearch
    n_profile: int
    cost: Cost


def _speed_scan_cost(formation, turn, margin, search: PeakSearch) -> Cost:
    """Placements of :func:`peak_speed_ratio` over the traversal window: coarse scan and refinement."""
    step, n_candidates, xtol = search.step, search.n_candidates, search.xtol
    s_a, s_b = traversal_estimate(formation, turn.s_exit, margin)
    with np.errstate(over="ignore", invalid="ignore"):
        n_grid = max(3.0, float(np.ceil((s_b - s_a) / step)) + 1.0)
    # Each 80 m chunk of lead positions places the handles that may be past the entry.
    xs = np.linspace(s_a, s_b, 257)
    front = handles_within(formation, xs + ENVELOPE_CHUNK)
    iters = max(1.0, math.ceil(math.log(max(step / xtol, 1.0)) / math.log(16.0)) + 1.0)
    refine = n_candidates * iters * 33.0 * float(front[-1])
    steps = n_grid * float(front.mean()) + refine + 20.0 * formation.n_handles
    per_chunk = min(n_grid, ENVELOPE_CHUNK / step + 1.0) * float(front.max())
    H = formation.n_handles
    field = blame(
        formation=H / 224.0,
        **{"search.step": 0.25 / step, "search.xtol": iters / 8.0, "search.n_candidates": n_candidates / 4.0},
        margin=margin / 5.0,
    )
    return Cost(
        bytes=PLACEMENT_BYTES_PER_HANDLE_STEP * max(per_chunk, 33.0 * float(front[-1])),
        seconds=_SPEED_SCAN_FACTOR * PLACEMENT_SECONDS_PER_HANDLE_STEP * steps,
        what=f"a speed scan of {format_count(n_grid)} lead positions × up to {H:,} handles",
        field=field,
    )


def _profile_cost(scan: Cost, n_profile: int, n_handles: int) -> Cost:
    """``scan`` plus the speed-ratio profile: placements in chunks and the (M, H) table it keeps."""
    chunk = min(n_profile, _PROFILE_CHUNK)
    place = placement_cost(n_profile, n_handles)
    kept = 8.0 * n_profile * n_handles
    return Cost(
        bytes=max(scan.bytes, PLACEMENT_BYTES_PER_HANDLE_STEP * chunk * n_handles + kept),
        seconds=scan.seconds + _SPEED_SCAN_FACTOR * place.seconds,
        what=scan.what,
        field=scan.field,
    )


def _max_speed_plan(formation, turn, speed_limit, margin, search, n_profile):
    formation = check_formation(formation)
    limit = check_positive("speed_limit", speed_limit, "m/s")
    margin = check_positive("margin", margin, "m")
    search = check_search(search)
    n_profile = check_int("n_profile", n_profile, 0, _MAX_PROFILE)
    turn = check_turn(turn, link=formation.longest_link)
    check_traversal_resolution(formation, turn, margin)
    cost = _speed_scan_cost(formation, turn, margin, search)
    cost = _profile_cost(cost, n_profile, formation.n_handles)
    return _SpeedPlan(formation, turn, limit, margin, search, n_profile, cost)


def _speed_ratio_profile(paths: TurnPaths, formation: Formation, turn: Turnaround, s_a: float, s_b: float, n: int):
    """``n`` lead positions on ``[−0.25, 3] × turn.length`` clipped to ``[s_a, s_b]`` and every handle's ratio there."""
    if n == 0:
        return np.empty(0), np.empty((0, formation.n_handles))
    s = np.linspace(max(-0.25 * turn.length, s_a), min(3.0 * turn.length, s_b), n)
    # Chunks of lead positions keep the placement's working memory small; the table is (n, H).
    ratio = np.vstack([speed_profile(paths, formation, c) for c in np.array_split(s, math.ceil(n / _PROFILE_CHUNK))])
    return s, ratio


def max_lead_speed(
    formation: Formation | None = None,
    *,
    turn: Turnaround | None = None,
    speed_limit: float = 2.0,
    margin: float = 5.0,
    search: PeakSearch | None = None,
    n_profile: int = 1200,
) -> MaxLeadSpeedResult:
    """Largest constant lead speed for which no handle exceeds ``speed_limit`` in the turn.

    Every speed is the lead speed times a ratio that depends only on the lead's arc
    position, so the answer is ``speed_limit / peak_ratio`` with the peak taken over
    all handles and the traversal window (module notes). The peak is found by a
    coarse scan of lead positions (``search.step``), then each of the best
    ``search.n_candidates`` local maxima of the envelope ``max_k ratio_k`` is refined on the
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
    turn : Turnaround, optional
        The turn (:func:`coilpath.turn.geometry.s_curve`); default the contest's
        S-curve (pitch 1.7 m, R = 4.5 m, k = 2). Its tighter arc must hold the
        formation's longest link.
    speed_limit : float, default 2
        Largest admissible handle speed (m/s), > 0.
    margin : float, default 5
        Window margin before the entry and past the exit (m), > 0.
    search : PeakSearch, optional
        The scan spacing (0.25 m), local maxima refined (4) and tolerance on the lead
        position of the peak (1e-9 m): :class:`~coilpath.turn.traversal.PeakSearch`.
    n_profile : int, default 1200
        Lead positions of the speed-ratio profile kept in the result (``profile_s``,
        ``profile_ratio``: every handle at each); 0 for none (a sweep needs none).

    Returns
    -------
    MaxLeadSpeedResult

    Raises
    ------
    InputError
        ``speed_limit <= 0`` or another parameter out of range.

    Examples
    --------
    >>> from coilpath.formation import Formation, bench_dragon
    >>> r = max_lead_speed(Formation(bench_dragon().bodies[:8]), n_profile=0)
    >>> round(r.speed_mps, 6), round(r.peak_ratio, 6), r.handle  # the peak is in the first links
    (1.246266, 1.604793, 3)
    """
    plan = _max_speed_plan(formation, turn, speed_limit, margin, search, n_profile)
    require(plan.cost)
    formation, turn, limit, margin = plan.formation, plan.turn, plan.limit, plan.margin
    paths, s_a, s_b = traversal(turn, formation, margin)
    peak, x, handle = peak_speed_ratio(paths, formation, s_a, s_b, plan.search)
    profile_s, profile_ratio = _speed_ratio_profile(paths, formation, turn, s_a, s_b, plan.n_profile)
    return MaxLeadSpeedResult(
        speed_mps=limit / peak,
        peak_ratio=float(peak),
        at_lead_s_m=x,
        at_time_s=x / 1.0,
        handle=handle,
        speed_limit=limit,
        window_m=(s_a, s_b),
        turn=turn,
        profile_s=profile_s,
        profile_ratio=profile_ratio,
    )


@same_parameters(max_lead_speed)
def max_lead_speed_cost(*args, **kwargs) -> Cost:
    """What :func:`max_lead_speed` with the same arguments would cost, without doing it.

    The same validation (and errors) as :func:`max_lead_speed`. The estimate counts
    the handle placements of the coarse scan (only the handles that may be past the
    entry, per 80 m chunk of lead positions) and of the refinement (33 points per
    bracket shrink of 16×, ``search.n_candidates`` brackets) and of the ``n_profile`` lead
    positions of the profile at the measured placement throughput.

    Examples
    --------
    >>> c = max_lead_speed_cost()
    >>> c.field, c.seconds < 5.0
    ('formation', True)
    """
    return _max_speed_plan(**arguments(max_lead_speed, args, kwargs)).cost
