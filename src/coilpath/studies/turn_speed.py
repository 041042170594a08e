"""The maximum lead speed through the turn: the largest constant lead speed at which no
handle exceeds the speed limit (and every agent keeps within every other vehicle limit
given) while the formation coils in, turns and coils out.

Every handle speed is the lead speed times a ratio that depends only on the lead's
arc position, so the speed limit's cap is ``speed_limit / peak ratio``; the peak is found by the
traversal engine (:func:`coilpath.turn.traversal.peak_speed_ratio`) over the
traversal window of :mod:`coilpath.studies.turn`. The other limits cap the speed in closed form
from the peak of their quantity per unit speed (:mod:`coilpath.studies.limits`): the answer is the
smallest cap, and a path tighter than ``min_turn_radius`` admits no speed. The result also carries the
speed-ratio profile of every handle that the speed-ratio figure draws.

Examples
--------
>>> from coilpath.formation import Formation, bench_dragon
>>> head = Formation(bench_dragon().bodies[:8])  # the echelon's first links hold its peak
>>> r = max_lead_speed(head, speed_limit=2.0, n_profile=0)
>>> round(r.speed_mps, 6), round(r.peak_ratio, 6), r.handle
(1.246266, 1.604793, 3)
>>> r = max_lead_speed(head, max_lateral_accel=1.0, n_profile=0)  # κ r² peaks at 1.614951 per (m/s)²
>>> round(r.speed_mps, 6), r.binding
(0.786902, 'lateral_accel')
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..budget import Cost, arguments, require, same_parameters
from ..checks import check_int, check_positive
from ..formation import Formation
from ..kinematics import (
    PLACEMENT_BYTES_PER_HANDLE_STEP,
    PLACEMENT_SECONDS_PER_HANDLE_STEP,
    format_count,
    placement_cost,
    vectorised_formation,
)
from ..turn.geometry import Turnaround, check_turn
from ..turn.sizing import check_traversal_resolution, handles_within, traversal_estimate
from ..turn.traversal import (
    ENVELOPE_CHUNK,
    PeakSearch,
    TurnPaths,
    check_search,
    peak_speed_ratio,
    place_on_turn,
    speed_profile,
    traversal,
)
from .limits import QUANTITIES, LimitCap, VehicleLimits, cap_speed, check_limits, min_path_radius, window_peaks
from .trajectory import blame, check_formation

__all__ = ["MaxLeadSpeedResult", "max_lead_speed", "max_lead_speed_cost"]

_MAX_PROFILE = 100_000  # most lead positions of the speed-ratio profile
_PROFILE_CHUNK = 100  # lead positions per placement call of the profile

#: Time of the speed scans over the bare placement time of the handle-steps they place
#: (speed ratios, envelopes, Python overhead of small calls): max_lead_speed measured at
#: 0.6–0.8 of the estimate with factor 1 on the default run and on 1,002 handles; 1.2 keeps
#: the estimate above the measured time.
_SPEED_SCAN_FACTOR = 1.2
#: Time per handle-step of the other limits' scan (placement, derivatives, envelopes) over the bare
#: placement time: window_peaks measured at 1.0–1.3 s for the three on the default run, 0.9–1.1 of the
#: estimate with factor 2 (load 2–3); 1.2 MiB per 1,000 handle-steps of a scan chunk (50,000).
_LIMIT_SCAN_FACTOR = 2.0
_LIMIT_CHUNK_BYTES = 60e6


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
    caps : tuple of LimitCap
        What each limit given allows (:class:`~coilpath.studies.limits.LimitCap`), the speed limit first;
        ``speed_mps`` is the smallest of their ``speed_mps``.
    binding : str
        The quantity whose cap is ``speed_mps`` (``"speed"``, ``"accel"``, ``"lateral_accel"``,
        ``"yaw_rate"``), or ``"min_turn_radius"`` when the path is tighter than it allows (then
        ``speed_mps = 0``: no speed is admissible).
    min_radius_m : float or None
        Smallest radius of curvature of the path the chain covers in the window (m), when
        ``min_turn_radius`` is given; ``min_radius_at_s_m`` where it is (path arc position, m).
    limits : VehicleLimits
        The limits given.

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
    caps: tuple[LimitCap, ...] = ()
    binding: str = "speed"
    min_radius_m: float | None = None
    min_radius_at_s_m: float | None = None
    limits: VehicleLimits = dataclasses.field(default_factory=VehicleLimits)

    @property
    def feasible(self) -> bool:
        """False when the path is tighter than ``min_turn_radius`` (no speed is admissible)."""
        return self.binding != "min_turn_radius"

    def summary(self) -> dict:
        """The ``"max_lead_speed"`` entry of summary.json.

        With the speed limit alone, the speed and the speed ratio's peak; with any other limit also
        ``"binding"``, ``"feasible"`` and ``"limits"`` (each limit's cap, peak and where).
        """
        out = {
            "speed_mps": self.speed_mps,
            "peak_ratio": self.peak_ratio,
            "at_time_s": self.at_time_s,
            "handle": self.handle,
        }
        if set(self.limits.given()) - {"speed_limit"}:
            out["binding"] = self.binding
            out["feasible"] = self.feasible
            out["limits"] = {QUANTITIES[c.name].limit: c.summary() for c in self.caps}
            if self.limits.min_turn_radius is not None:
                out["limits"]["min_turn_radius"] = {
                    "limit": self.limits.min_turn_radius,
                    "min_radius_m": self.min_radius_m,
                    "at_s_m": self.min_radius_at_s_m,
                    "holds": self.feasible,
                }
        return out


class _SpeedPlan(NamedTuple):  # not a dataclass: a frozen dataclass costs ~1 ms of the command's start-up
    formation: Formation
    turn: Turnaround
    limit: float
    margin: float
    search: PeakSearch
    n_profile: int
    limits: VehicleLimits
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


def _limits_cost(formation, turn, margin, search: PeakSearch, n_quantities: int) -> Cost:
    """The other limits' scan (:func:`~coilpath.studies.limits.window_peaks`): every handle at every scan
    position, then each quantity's ``search.n_candidates`` brackets (about 8 calls of 33 positions each)."""
    if n_quantities == 0:
        return Cost(what="")
    s_a, s_b = traversal_estimate(formation, turn.s_exit, margin)
    H = formation.n_handles
    with np.errstate(over="ignore", invalid="ignore"):
        n_grid = max(3.0, float(np.ceil((s_b - s_a) / search.step)) + 1.0)
    iters = max(1.0, math.ceil(math.log(max(2.0 * search.step / search.xtol, 1.0)) / math.log(16.0)))
    steps = (n_grid + n_quantities * search.n_candidates * iters * 33.0) * H
    return Cost(
        bytes=_LIMIT_CHUNK_BYTES + 8.0 * 3.0 * n_quantities * n_grid,
        seconds=_LIMIT_SCAN_FACTOR * PLACEMENT_SECONDS_PER_HANDLE_STEP * steps,
        what=f"a limits scan of {format_count(n_grid)} lead positions × {H:,} handles",
        field=blame(formation=H / 224.0, **{"search.step": 0.25 / search.step}, margin=margin / 5.0),
    )


def _extra(limits: VehicleLimits) -> tuple[str, ...]:
    """The quantities other than speed that a limit is given for."""
    given = limits.given()
    return tuple(q.name for q in QUANTITIES.values() if q.name != "speed" and q.limit in given)


def _max_speed_plan(
    formation, turn, speed_limit, max_accel, max_lateral_accel, max_yaw_rate, min_turn_radius, margin, search, n_profile
):
    formation = check_formation(formation)
    limit = check_positive("speed_limit", speed_limit, "m/s")
    limits = check_limits(limit, max_accel, max_lateral_accel, max_yaw_rate, min_turn_radius)
    margin = check_positive("margin", margin, "m")
    search = check_search(search)
    n_profile = check_int("n_profile", n_profile, 0, _MAX_PROFILE)
    turn = check_turn(turn, link=formation.longest_link)
    check_traversal_resolution(formation, turn, margin)
    cost = _speed_scan_cost(formation, turn, margin, search)
    cost = _profile_cost(cost, n_profile, formation.n_handles)
    extra = _limits_cost(formation, turn, margin, search, len(_extra(limits)))
    if extra.seconds > 0:
        cost = Cost(
            bytes=max(cost.bytes, extra.bytes),
            seconds=cost.seconds + extra.seconds,
            what=f"{cost.what} and {extra.what}",
            field=cost.field if cost.seconds >= extra.seconds else extra.field,
        )
    return _SpeedPlan(formation, turn, limit, margin, search, n_profile, limits, cost)


def _speed_ratio_profile(paths: TurnPaths, formation: Formation, turn: Turnaround, s_a: float, s_b: float, n: int, vec):
    """``n`` lead positions on ``[−0.25, 3] × turn.length`` clipped to ``[s_a, s_b]`` and every handle's ratio there."""
    if n == 0:
        return np.empty(0), np.empty((0, formation.n_handles))
    s = np.linspace(max(-0.25 * turn.length, s_a), min(3.0 * turn.length, s_b), n)
    # Chunks of lead positions keep the placement's working memory small; the table is (n, H).
    chunks = np.array_split(s, math.ceil(n / _PROFILE_CHUNK))
    ratio = np.vstack([speed_profile(paths, formation, c, vectorised=vec) for c in chunks])
    return s, ratio


def max_lead_speed(
    formation: Formation | None = None,
    *,
    turn: Turnaround | None = None,
    speed_limit: float = 2.0,
    max_accel: float | None = None,
    max_lateral_accel: float | None = None,
    max_yaw_rate: float | None = None,
    min_turn_radius: float | None = None,
    margin: float = 5.0,
    search: PeakSearch | None = None,
    n_profile: int = 1200,
) -> MaxLeadSpeedResult:
    """Largest constant lead speed for which no handle exceeds ``speed_limit`` in the turn (and every other limit
    given holds).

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

    Each other limit given caps the speed in closed form from the peak over the window of
    its quantity per unit lead speed (``|r'|``, ``|κ| r²``, ``|dφ/ds|``, found by
    :func:`~coilpath.studies.limits.window_peaks` on every handle with the same ``search``):
    ``sqrt(max_accel / max|r'|)``, ``sqrt(max_lateral_accel / max |κ| r²)``,
    ``max_yaw_rate / max|dφ/ds|``. The answer is the smallest cap; ``binding`` names it.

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
    max_accel, max_lateral_accel : float, optional
        Limits of every handle's tangential and lateral acceleration (m/s²), > 0.
    max_yaw_rate : float, optional
        Limit of every body's yaw rate (rad/s), > 0.
    min_turn_radius : float, optional
        Smallest radius of curvature (m) the path the chain covers may have, > 0; a tighter
        path makes the result infeasible (``binding = "min_turn_radius"``, ``speed_mps = 0``).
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
        ``speed_limit <= 0``, a limit that is not > 0 or another parameter out of range.

    Examples
    --------
    >>> from coilpath.formation import Formation, bench_dragon
    >>> r = max_lead_speed(Formation(bench_dragon().bodies[:8]), n_profile=0)
    >>> round(r.speed_mps, 6), round(r.peak_ratio, 6), r.handle  # the peak is in the first links
    (1.246266, 1.604793, 3)
    """
    plan = _max_speed_plan(
        formation,
        turn,
        speed_limit,
        max_accel,
        max_lateral_accel,
        max_yaw_rate,
        min_turn_radius,
        margin,
        search,
        n_profile,
    )
    require(plan.cost)
    formation, turn, limit, margin, limits = plan.formation, plan.turn, plan.limit, plan.margin, plan.limits
    # A small study places with numpy throughout: its command then never starts numba (~0.8 s).
    vec = vectorised_formation(formation.n_handles, plan.cost.seconds)
    paths, s_a, s_b = traversal(turn, formation, margin, vectorised=vec)
    peak, x, handle = peak_speed_ratio(paths, formation, s_a, s_b, plan.search, vectorised=vec)
    caps = [LimitCap("speed", limit, float(peak), x, handle, limit / peak)]
    for name, (q, at, agent) in window_peaks(paths, formation, s_a, s_b, _extra(limits), plan.search).items():
        caps.append(LimitCap(name, getattr(limits, QUANTITIES[name].limit), q, at, agent, 0.0))
        caps[-1] = dataclasses.replace(caps[-1], speed_mps=cap_speed(name, caps[-1].limit, q))
    binding = min(caps, key=lambda c: c.speed_mps)  # the first of equal caps: the speed limit before the others
    speed, name, radius = binding.speed_mps, binding.name, (None, None)
    if limits.min_turn_radius is not None:
        # The path the chain covers: from its tail at the window's start to the lead at its end.
        tail = float(place_on_turn(paths, formation, [s_a], vectorised=vec).s[0, -1])
        radius = min_path_radius(paths.path, tail, s_b)
        if radius[0] < limits.min_turn_radius:
            speed, name = 0.0, "min_turn_radius"
    profile_s, profile_ratio = _speed_ratio_profile(paths, formation, turn, s_a, s_b, plan.n_profile, vec)
    return MaxLeadSpeedResult(
        speed_mps=speed,
        peak_ratio=float(peak),
        at_lead_s_m=x,
        at_time_s=x / 1.0,
        handle=handle,
        speed_limit=limit,
        window_m=(s_a, s_b),
        turn=turn,
        profile_s=profile_s,
        profile_ratio=profile_ratio,
        caps=tuple(caps),
        binding=name,
        min_radius_m=radius[0],
        min_radius_at_s_m=radius[1],
        limits=limits,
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
