"""The time-optimal lead speed: the fastest motion through a window of the manoeuvre under every agent's limits.

Every handle moves at ``r_k(s) v``, its tangential acceleration is ``r_k' v² + r_k a``
and its lateral acceleration ``κ_k (r_k v)²`` (:mod:`coilpath.motion`): with ``x = v²``
and ``u = a`` every limit is linear in ``(u, x)``, so the fastest schedule ``v(s)`` is
a time-optimal path parametrisation (:mod:`coilpath.topp`) on a grid of lead
positions.

The grid is made so that the limits hold *between* its knots too, not only on them:

* every lead position at which some handle crosses a joint of the path (where the
  curvature, and so ``r'`` and the lateral acceleration, jump) is a knot, with the
  limits taken on each side of it (found by Newton's method on the handle's arc
  position, ``ds_k/ds = r_k``);
* each interval's limits are also evaluated at its midpoint, and tightened by twice
  the midpoint's departure from the straight line between the ends (the sag: for data
  quadratic over the interval it is the largest gap between the chord and the curve;
  the lead's ``v²`` is exactly linear in ``s`` on each interval);
* after the solve, every limit is evaluated again at the midpoints along the schedule
  and the largest excess is reported (:attr:`SpeedProfileResult.speed_excess_mps`,
  :attr:`~SpeedProfileResult.accel_excess_mps2`).

The constant-speed reference is the largest constant lead speed meeting the same limits
over the window: ``min(v̄ / max r, sqrt(ā / max|r'|), sqrt(ā_lat / max|κ r²|))``, the
ratio's peak refined as in :func:`coilpath.studies.turn_speed.max_lead_speed`.

Examples
--------
>>> from coilpath.formation import Formation, bench_dragon
>>> r = speed_profile(Formation(bench_dragon().bodies[:4]), s_start=0.0, s_end=30.0, ds=0.5)
>>> round(r.constant_speed_mps, 6), r.time_s < r.constant_speed_time_s
(1.246266, True)
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..budget import Cost, arguments, require, same_parameters
from ..checks import check_finite, check_positive
from ..errors import InputError
from ..formation import Formation
from ..kinematics import (
    PLACEMENT_BYTES_PER_HANDLE_STEP,
    PLACEMENT_SECONDS_PER_HANDLE_STEP,
    ChainState,
    LeadSchedule,
    format_count,
    place_chain,
    simulate,
    speed_ratios,
    time_grid,
)
from ..paths import CompositePath, with_leads
from ..topp import METHODS, time_optimal
from ..turn.geometry import Turnaround, check_turn
from ..turn.sizing import check_path_resolution
from ..turn.traversal import (
    TurnPaths,
    chain_extent,
    peak_speed_ratio,
    place_on_turn,
    turn_paths,
)
from .trajectory import VECTORISED_PLACEMENT_FACTOR, blame, check_formation

__all__ = ["BINDING_KINDS", "SpeedProfileResult", "speed_profile", "speed_profile_cost", "time_optimal_profile"]

# |r|, |r'| and |κ r²| of every handle: what the constant-speed reference is limited by.
_PEAK_QUANTITIES = (
    lambda r, dr, k: np.abs(r),
    lambda r, dr, k: np.abs(dr),
    lambda r, dr, k: np.abs(k * r * r),
)
#: What can bind the lead's speed at a knot.
BINDING_KINDS = ("speed", "lateral_accel", "accel")
_MAX_GRID = 2_000_000  # most knots of one profile
_CHUNK = 512  # lead positions per placement call (keeps its working memory small)
_KINK_OFFSET = 1e-8  # m: each side of a joint crossing, far above its Newton error (~1e-12 m)
_KINK_NEWTON = 4
_SAFETY = 2.0  # the sag margin's factor
_X_CAP = 1e12  # m²/s²: a bound that never binds (a ratio or curvature of zero)
_LIMIT_CURVES = 4  # binding agents whose limit curve the figure draws
_SUMMARY_BINDINGS = 10  # the longest-binding (limit, agent) pairs summary.json lists
# Peak memory per knot and handle (samples at knots and midpoints, the rows and the solver's copies, the
# verification): 320 B (speed limit) and 490 B (with accelerations) measured with tracemalloc on the
# contest window (2,001 knots × 224 handles), rounded up.
_BYTES_PER_KNOT_HANDLE = 520.0
# Time per knot and handle beyond placement (derivatives, rows, the LP of toppra): 0.35 µs
# measured on the contest window (2,001 knots × 224 handles, 0.16 s), rounded up.
_SECONDS_PER_KNOT_HANDLE = 5e-7
# On a path: the bounded-Brent refinement's one-position placements, 4 candidates × about 10 calls per
# quantity, each at about 80 µs a handle (0.18 s for 35 calls × 21 handles on the clothoid-cornered
# square_route.toml, three times slower than the kernel's paths, at load 7 on 2 cores).
_REFINE_CALLS = 40
_SECONDS_PER_HANDLE_CALL = 8e-5


@dataclass(frozen=True)
class _Samples:
    """Handle positions, speed ratios and their derivatives at a batch of lead positions."""

    s: np.ndarray  # (P, H) handle arc positions
    ratio: np.ndarray
    slope: np.ndarray
    curvature: np.ndarray
    fine: int = 0  # the first ``fine`` rows: a uniform grid over the window


def _sample(path: CompositePath | TurnPaths, formation: Formation, s_lead: np.ndarray) -> _Samples:
    parts = []
    for c in np.array_split(s_lead, max(1, math.ceil(s_lead.size / _CHUNK))):
        if isinstance(path, TurnPaths):
            st, full = place_on_turn(path, formation, c), path.path
        else:
            st, full = place_chain(path, formation, c), path
        r = speed_ratios(full, st)
        parts.append((st.s, r.ratio, r.slope, r.curvature))
    return _Samples(*(np.concatenate(p) for p in zip(*parts, strict=True)))


def _joint_crossings(path, formation, s_nodes: np.ndarray, at_nodes: _Samples) -> np.ndarray:
    """Lead positions at which some handle is on a joint of the path (sorted, inside the window)."""
    full = path.path if isinstance(path, TurnPaths) else path
    guess, handle, joint = [], [], []
    for J in full.joints:
        d = at_nodes.s - J
        j, k = np.nonzero((d[:-1] < 0) & (d[1:] >= 0))
        lam = -d[j, k] / (d[j + 1, k] - d[j, k])
        guess.append(s_nodes[j] + lam * (s_nodes[j + 1] - s_nodes[j]))
        handle.append(k)
        joint.append(np.full(k.size, J))
    if not guess or not sum(g.size for g in guess):
        return np.empty(0)
    x, k, J = np.concatenate(guess), np.concatenate(handle), np.concatenate(joint)
    lo, hi = s_nodes[0], s_nodes[-1]
    front = formation.sub(0, max(int(k.max()), 1))  # only the handles that cross a joint
    for _ in range(_KINK_NEWTON):  # ds_k/ds = r_k: Newton converges quadratically from the chord's guess
        sm = _sample(path, front, x)
        i = np.arange(x.size)
        x = np.clip(x - (sm.s[i, k] - J) / sm.ratio[i, k], lo, hi)
    return np.unique(x)


def _lookup(points: np.ndarray, grid: np.ndarray, odd: bool) -> np.ndarray:
    """Index in the uniform ``grid`` of each of ``points`` (odd or even indices only), −1 where none is equal."""
    h = (grid[-1] - grid[0]) / (grid.size - 1)
    i = np.clip(np.rint((points - grid[0]) / h).astype(np.intp), 0, grid.size - 1)
    ok = (np.abs(grid[i] - points) <= 1e-12 * (1.0 + np.abs(points))) & ((i % 2 == 1) == odd)
    return np.where(ok, i, -1)


def _knots(path, formation, s_a: float, s_b: float, n: int):
    """The knots (a grid of ``n`` and the joint crossings) and the samples of every interval's ends and midpoint.

    Returns ``knots (N,)``, the samples, and the sample rows ``iR`` (just after each knot),
    ``iL`` (just before it) and ``iM`` (each interval's midpoint).
    """
    fine = np.linspace(s_a, s_b, 2 * n - 1)  # the grid and its midpoints, placed at once
    base = _sample(path, formation, fine)
    kinks = _joint_crossings(path, formation, fine, base)
    kinks = kinks[(kinks > s_a) & (kinks < s_b)]
    nodes = fine[::2].copy()
    # A node within 1e-7 m of a crossing moves onto it; the other crossings are new knots.
    j = np.clip(np.rint((kinks - s_a) / (2.0 * (fine[1] - fine[0]))).astype(np.intp), 1, n - 2)
    snap = np.abs(nodes[j] - kinks) < 1e-7
    nodes[j[snap]] = kinks[snap]
    knots = np.union1d(nodes, kinks[~snap])
    is_kink = np.isin(knots, kinks)
    mids = 0.5 * (knots[:-1] + knots[1:])
    at_knot = np.where(is_kink, -1, _lookup(knots, fine, odd=False))
    at_mid = _lookup(mids, fine, odd=True)
    new = np.concatenate((knots[is_kink] + _KINK_OFFSET, knots[is_kink] - _KINK_OFFSET, mids[at_mid < 0]))
    extra = _sample(path, formation, new) if new.size else None
    if extra is not None:
        base = _Samples(*(np.concatenate((u, v)) for u, v in zip(_fields(base), _fields(extra), strict=True)))
    sm = dataclasses.replace(base, fine=fine.size)
    P, K = fine.size, int(is_kink.sum())
    iR, iL = at_knot.copy(), at_knot.copy()
    iR[is_kink] = P + np.arange(K)  # limits just after each crossing …
    iL[is_kink] = P + K + np.arange(K)  # … and just before it
    iM = at_mid.copy()
    iM[at_mid < 0] = P + 2 * K + np.arange(int((at_mid < 0).sum()))
    return knots, sm, (iR, iL, iM)


def _fields(sm: _Samples) -> tuple[np.ndarray, ...]:
    return sm.s, sm.ratio, sm.slope, sm.curvature


@dataclass(frozen=True)
class SpeedProfileResult:
    """Result of :func:`speed_profile` (and :func:`time_optimal_profile`).

    Attributes
    ----------
    schedule : LeadSchedule
        The time-optimal lead motion: knots ``s`` (m), speeds ``v`` (m/s), times ``t`` (s), ``accel`` (m/s²).
    binding : tuple of str, length N
        What binds at each knot (one of :data:`BINDING_KINDS`): the limit with the least slack there.
    binding_agent : ndarray of int, shape (N,)
        The handle of that limit (0 is the lead).
    slack : ndarray, shape (N,)
        Its slack as a fraction of the limit (0: on it).
    time_s, constant_speed_mps, constant_speed_time_s : float
        The schedule's traversal time, the largest constant lead speed meeting the same limits
        and its time over the window.
    speed_limit, max_accel, max_lateral_accel : float or None
        The limits (m/s, m/s², m/s²; None: not limited).
    window_m : tuple of 2 floats
        Lead arc positions of the window (m).
    max_agent_speed_mps, max_agent_accel_mps2, max_agent_lateral_accel_mps2 : float
        Largest speed, tangential and lateral acceleration magnitude of any agent on the schedule
        (knots and interval midpoints).
    speed_excess_mps, accel_excess_mps2 : float
        Largest excess over a limit at any knot or midpoint (<= 0: none).
    limit_agents : ndarray of int, shape (K,)
        The most binding handles (by lead path length bound).
    limit_speed : ndarray, shape (N, K)
        The lead speed each of them allows at each knot (m/s): ``min(v̄/|r|, sqrt(ā_lat/|κ r²|))``.
    state : ChainState or None
        Every handle at the output times along the schedule (with accelerations).
    method : str
        The solver (:data:`coilpath.topp.METHODS`).
    """

    schedule: LeadSchedule
    binding: tuple[str, ...]
    binding_agent: np.ndarray
    slack: np.ndarray
    time_s: float
    constant_speed_mps: float
    constant_speed_time_s: float
    speed_limit: float
    max_accel: float | None
    max_lateral_accel: float | None
    window_m: tuple[float, float]
    max_agent_speed_mps: float
    max_agent_accel_mps2: float
    max_agent_lateral_accel_mps2: float
    speed_excess_mps: float
    accel_excess_mps2: float
    limit_agents: np.ndarray
    limit_speed: np.ndarray
    state: ChainState | None
    method: str

    @property
    def saving_pct(self) -> float:
        """Time saved against the constant speed (% of its time)."""
        return 100.0 * (1.0 - self.time_s / self.constant_speed_time_s)

    def binding_lengths(self) -> list[dict]:
        """Each binding (limit, agent) with the lead path length over which it binds (m), longest first."""
        ds = np.diff(self.schedule.s)
        out: dict[tuple[str, int], float] = {}
        for kind, k, d in zip(self.binding[:-1], self.binding_agent[:-1].tolist(), ds.tolist(), strict=True):
            out[(kind, k)] = out.get((kind, k), 0.0) + d
        rows = [{"constraint": c, "agent": k, "length_m": L} for (c, k), L in out.items()]
        return sorted(rows, key=lambda r: -r["length_m"])

    def summary(self) -> dict:
        """The ``"speed_profile"`` entry of summary.json."""
        return {
            "time_s": self.time_s,
            "constant_speed_time_s": self.constant_speed_time_s,
            "constant_speed_mps": self.constant_speed_mps,
            "saving_pct": self.saving_pct,
            "binding": self.binding_lengths()[:_SUMMARY_BINDINGS],
            "max_agent_speed_mps": self.max_agent_speed_mps,
            "max_agent_accel_mps2": self.max_agent_accel_mps2,
            "max_agent_lateral_accel_mps2": self.max_agent_lateral_accel_mps2,
            "speed_excess_mps": self.speed_excess_mps,
            "accel_excess_mps2": self.accel_excess_mps2,
            "knots": int(self.schedule.s.size),
            "method": self.method,
        }

    def rows(self) -> list[dict]:
        """The schedule as tidy rows (``speed_profile.csv``): one per knot."""
        sch = self.schedule
        acc = np.append(sch.accel, sch.accel[-1])
        return [
            {
                "t_s": t,
                "s_m": s,
                "lead_speed_mps": v,
                "lead_accel_mps2": a,
                "binding": kind,
                "agent": k,
                "slack": sl,
            }
            for t, s, v, a, kind, k, sl in zip(
                sch.t.tolist(),
                sch.s.tolist(),
                sch.v.tolist(),
                acc.tolist(),
                self.binding,
                self.binding_agent.tolist(),
                self.slack.tolist(),
                strict=True,
            )
        ]


def _limits(speed_limit, max_accel, max_lateral_accel):
    vmax = check_positive("speed_limit", speed_limit, "m/s")
    amax = None if max_accel is None else check_positive("max_accel", max_accel, "m/s²")
    alat = None if max_lateral_accel is None else check_positive("max_lateral_accel", max_lateral_accel, "m/s²")
    return vmax, amax, alat


def _xlim(sm: _Samples, vmax: float, alat: float | None) -> np.ndarray:
    """Squared lead speed each handle allows by its speed and lateral limits, (P, H)."""
    with np.errstate(divide="ignore"):
        x = (vmax / np.abs(sm.ratio)) ** 2
        if alat is not None:
            x = np.minimum(x, alat / np.abs(sm.curvature * sm.ratio * sm.ratio))
    return np.minimum(np.nan_to_num(x, nan=0.0, posinf=_X_CAP), _X_CAP)


def time_optimal_profile(
    path: CompositePath | TurnPaths,
    formation: Formation,
    s_start: float,
    s_end: float,
    *,
    speed_limit: float = 2.0,
    max_accel: float | None = None,
    max_lateral_accel: float | None = None,
    start_speed: float | None = None,
    end_speed: float | None = None,
    ds: float = 0.1,
    dt: float | None = 1.0,
    method: str = "passes",
    peak_ratio: float | None = None,
) -> SpeedProfileResult:
    """The time-optimal lead schedule over lead positions ``[s_start, s_end]`` of any path (module notes).

    Parameters
    ----------
    path : CompositePath or TurnPaths
        The path (a turn path is placed faster, in two parts).
    formation : Formation
    s_start, s_end : float
        Window of lead arc positions (m).
    speed_limit, max_accel, max_lateral_accel : float
        Limits of every agent, the lead included (m/s, m/s², m/s²; None: not limited).
    start_speed, end_speed : float, optional
        Lead speed at the window's ends (m/s); None: free (as fast as the limits allow).
    ds : float, default 0.1
        Knot spacing (m), before the joint crossings are added.
    dt : float or None, default 1
        Step of the output times of :attr:`SpeedProfileResult.state` (s); None: no state.
    method : {"toppra", "passes"}
        The solver (:mod:`coilpath.topp`).
    peak_ratio : float, optional
        The largest speed ratio over the window if known more precisely than the grid gives it.

    Returns
    -------
    SpeedProfileResult

    Examples
    --------
    On a straight line every ratio is one: the profile is the constant speed limit.

    >>> from coilpath.paths import LineSegment
    >>> line = CompositePath([LineSegment((0.0, 0.0), (30.0, 0.0))])
    >>> r = time_optimal_profile(line, Formation.uniform(3, 2.0, 0.3, 0.2), 10.0, 30.0, ds=1.0)
    >>> round(r.time_s, 6), r.constant_speed_time_s, r.binding[0], int(r.binding_agent[0])
    (10.0, 10.0, 'speed', 0)
    """
    vmax, amax, alat = _limits(speed_limit, max_accel, max_lateral_accel)
    s_a, s_b = check_finite("s_start", s_start), check_finite("s_end", s_end)
    if not s_a < s_b:
        raise InputError("s_end", f"> s_start = {s_a:g} m", s_b)
    step = check_positive("ds", ds, "m")
    if method not in METHODS:
        raise InputError("method", " or ".join(METHODS), method)
    x_start = None if start_speed is None else check_finite("start_speed", start_speed) ** 2
    x_end = None if end_speed is None else check_finite("end_speed", end_speed) ** 2
    n = math.ceil((s_b - s_a) / step) + 1
    knots, sm, (iR, iL, iM) = _knots(path, formation, s_a, s_b, n)
    N = knots.size
    delta = np.diff(knots)
    xl = _xlim(sm, vmax, alat)
    # Interval j runs from its knot j (values just after it) to knot j + 1 (just before it).
    xa, xb, xm = xl[iR[:-1]], xl[iL[1:]], xl[iM]
    margin = _SAFETY * np.maximum(0.5 * (xa + xb) - xm, 0.0)
    bound = np.full(N, _X_CAP)
    bound[:-1] = np.minimum(bound[:-1], (xa - margin).min(axis=1))
    bound[1:] = np.minimum(bound[1:], (xb - margin).min(axis=1))
    bound = np.maximum(bound, 0.0)
    if amax is not None:
        rA, rB, rM = sm.ratio[iR[:-1]], sm.ratio[iL[1:]], sm.ratio[iM]
        dA, dB, dM = sm.slope[iR[:-1]], sm.slope[iL[1:]], sm.slope[iM]
        d = delta[:, None]
        # |r u + r' x(s)| with x(s) = x_j + 2u(s − s_j): coefficients α (of u), β (of x_j) at both ends.
        alpha_b = rB + 2.0 * d * dB
        sag_a = 0.5 * (rA + alpha_b) - (rM + d * dM)
        sag_b = 0.5 * (dA + dB) - dM
        xmax = np.maximum(bound[:-1], bound[1:])[:, None]
        m = np.minimum(_SAFETY * (amax * np.abs(sag_a) + xmax * np.abs(sag_b)), 0.5 * amax)
        scale = 1.0 / (amax - m)
        a = np.hstack((rA * scale, alpha_b * scale))
        b = np.hstack((dA * scale, dB * scale))
        a, b = np.vstack((a, a[-1:])), np.vstack((b, b[-1:]))
    else:
        a = b = np.zeros((N, 1))
    x = time_optimal(knots, a, b, bound, start=x_start, end=x_end, method=method)
    schedule = LeadSchedule.from_speeds(knots, np.sqrt(x))
    return _result(path, formation, schedule, sm, (iR, iL, iM), (vmax, amax, alat), method, dt, peak_ratio, xl)


def _constant_speed(path, formation, sm: _Samples, knots: np.ndarray, limits, peak_ratio: float | None) -> float:
    """The largest constant lead speed meeting every limit over the window (module notes)."""
    vmax, amax, alat = limits
    wanted = (True, amax is not None, alat is not None)
    top_ratio, top_slope, top_kr2 = _refined_peaks(path, formation, sm, float(knots[0]), float(knots[-1]), wanted)
    if peak_ratio is not None:
        top_ratio = max(top_ratio, peak_ratio)
    vc = vmax / top_ratio
    if amax is not None and top_slope > 0:
        vc = min(vc, math.sqrt(amax / top_slope))
    if alat is not None and top_kr2 > 0:
        vc = min(vc, math.sqrt(alat / top_kr2))
    return vc


def _refined_peaks(path, formation, sm: _Samples, s_a: float, s_b: float, wanted, n_best: int = 4) -> list[float]:
    """Largest ``|r|``, ``|r'|`` and ``|κ r²|`` over the window.

    The samples (both sides of every joint crossing included) give a first maximum; the best
    ``n_best`` local maxima of each quantity on the uniform grid that opens the samples are then
    refined by bounded Brent between their neighbours (a peak between samples is higher than both).
    ``wanted``: which of the three to find (0 for the others).
    """
    P = sm.fine
    h = (s_b - s_a) / (P - 1)
    out = []
    for want, qfn in zip(wanted, _PEAK_QUANTITIES, strict=True):
        if not want:
            out.append(0.0)
            continue
        q = qfn(sm.ratio, sm.slope, sm.curvature).max(axis=1)
        best = float(q.max())
        g = q[:P]
        inner = np.flatnonzero((g[1:-1] >= g[:-2]) & (g[1:-1] >= g[2:])) + 1
        for i in inner[np.argsort(g[inner])[::-1][:n_best]]:
            c = s_a + i * h

            def neg(x, qfn=qfn):
                one = _sample(path, formation, np.array([x]))
                return -float(qfn(one.ratio, one.slope, one.curvature).max())

            from scipy.optimize import minimize_scalar  # here: scipy.optimize is ~0.2 s of start-up

            res = minimize_scalar(
                neg,
                bounds=(max(s_a, c - h), min(s_b, c + h)),
                method="bounded",
                options={"xatol": 1e-10, "maxiter": 60},
            )
            best = max(best, -float(res.fun))
        out.append(best)
    return out


def _result(path, formation, schedule, sm, index, limits, method, dt, peak_ratio, xl) -> SpeedProfileResult:
    """Verify the schedule at its knots and midpoints, name what binds, and place the chain along it."""
    iR, iL, iM = index
    vmax, amax, alat = limits
    x = schedule.v**2
    u = schedule.accel
    N = x.size
    # The limits on each side of every knot and at the midpoints, along the schedule.
    xs = np.concatenate((x, x[1:], 0.5 * (x[:-1] + x[1:])))
    us = np.concatenate((np.append(u, u[-1]), u, u))
    rows = np.concatenate((iR, iL[1:], iM))
    r, dr, k = sm.ratio[rows], sm.slope[rows], sm.curvature[rows]
    speed = np.abs(r) * np.sqrt(xs)[:, None]
    tang = np.abs(dr * xs[:, None] + r * us[:, None])
    lat = np.abs(k * r * r) * xs[:, None]
    speed_excess = float((speed - vmax).max())
    accel_excess = max(
        float((tang - amax).max()) if amax is not None else -math.inf,
        float((lat - alat).max()) if alat is not None else -math.inf,
    )
    # What binds at each knot: the least slack (fraction of its limit) just after it.
    slacks = [1.0 - speed[:N] / vmax]
    if alat is not None:
        slacks.append(1.0 - lat[:N] / alat)
    if amax is not None:
        slacks.append(1.0 - tang[:N] / amax)
    kinds = ("speed", "lateral_accel", "accel") if alat is not None else ("speed", "accel")
    stack = np.stack(slacks)  # (kinds, N, H)
    flat = stack.transpose(1, 0, 2).reshape(N, -1)
    best = np.argmin(flat, axis=1)
    H = sm.ratio.shape[1]
    binding = tuple(kinds[i] for i in (best // H).tolist())
    agent = best % H
    slack = flat[np.arange(N), best]
    vc = _constant_speed(path, formation, sm, schedule.s, limits, peak_ratio)
    length = float(schedule.s[-1] - schedule.s[0])
    res = SpeedProfileResult(
        schedule=schedule,
        binding=binding,
        binding_agent=agent,
        slack=slack,
        time_s=schedule.duration,
        constant_speed_mps=vc,
        constant_speed_time_s=length / vc,
        speed_limit=vmax,
        max_accel=amax,
        max_lateral_accel=alat,
        window_m=(float(schedule.s[0]), float(schedule.s[-1])),
        max_agent_speed_mps=float(speed.max()),
        max_agent_accel_mps2=float(tang.max()),
        max_agent_lateral_accel_mps2=float(lat.max()),
        speed_excess_mps=speed_excess,
        accel_excess_mps2=accel_excess,
        limit_agents=np.empty(0, dtype=np.intp),
        limit_speed=np.empty((N, 0)),
        state=None,
        method=method,
    )
    top = [row["agent"] for row in res.binding_lengths() if row["constraint"] != "accel"]
    top = np.array(list(dict.fromkeys(top))[:_LIMIT_CURVES], dtype=np.intp)
    limit_speed = np.sqrt(xl[iR][:, top])
    state = None
    if dt is not None:
        full = path.path if isinstance(path, TurnPaths) else path
        t = time_grid(0.0, schedule.duration, check_positive("dt", dt, "s"))
        state = simulate(full, formation, t, schedule=schedule)
    return dataclasses.replace(res, limit_agents=top, limit_speed=limit_speed, state=state)


# ---------------------------------------------------------------------------
# The study on the contest turn, and its cost
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class _Plan:
    formation: Formation
    turn: Turnaround
    window: tuple[float, float]
    before: float
    after: float
    cost: Cost


def _plan(
    formation,
    turn,
    speed_limit,
    max_accel,
    max_lateral_accel,
    s_start,
    s_end,
    start_speed,
    end_speed,
    ds,
    dt,
    method,
    path=None,
) -> _Plan:
    formation = check_formation(formation)
    if path is None:
        turn = check_turn(turn, link=formation.longest_link)
    elif turn is not None:
        raise InputError("turn", "None when path is given (the lead follows path)", type(turn).__name__)
    elif not isinstance(path, CompositePath):
        raise InputError("path", "a CompositePath (coilpath.paths.route_path) or None", type(path).__name__)
    _limits(speed_limit, max_accel, max_lateral_accel)
    for name, v in (("start_speed", start_speed), ("end_speed", end_speed)):
        if v is not None and not check_finite(name, v) >= 0:
            raise InputError(name, ">= 0 m/s, or None (free)", v)
    s_a, s_b = check_finite("s_start", s_start), check_finite("s_end", s_end)
    if not s_a < s_b:
        raise InputError("s_end", f"> s_start = {s_a:g} m", s_b)
    step = check_positive("ds", ds, "m")
    if dt is not None:
        check_positive("dt", dt, "s")
    if method not in METHODS:
        raise InputError("method", " or ".join(METHODS), method)
    chain = chain_extent(formation)
    if path is None:
        before = max(0.0, -s_a) + chain
        after = max(0.0, s_b - turn.length) + 5.0
        field = "s_start" if before - chain > after else "s_end"
        check_path_resolution(formation, turn, max(before, after), field, s_a if field == "s_start" else s_b)
    else:  # straight lines beyond the path's ends, as far as the window's chain reaches
        before, after = max(0.0, path.s_min - s_a + chain), max(0.0, s_b - path.s_max) + 5.0
    with np.errstate(over="ignore"):
        n = math.ceil((s_b - s_a) / step) + 1.0 if math.isfinite((s_b - s_a) / step) else math.inf
    if n > _MAX_GRID:
        raise InputError("ds", f"a knot spacing giving at most {_MAX_GRID:,} knots over the window", step)
    H = formation.n_handles
    # Placements: the knots, their midpoints (2n), the joint crossings (a few per handle, Newton 4×),
    # the output state (duration ≤ window / (0.1 × constant speed), at dt).
    crossings = 4.0 * min(H, (s_b - s_a) / max(formation.shortest_link, 1e-9)) * 3.0
    n_out = 0.0 if dt is None else (s_b - s_a) / (0.2 * dt) + 1.0
    steps = (3.0 * n + (_KINK_NEWTON + 2.0) * crossings + n_out) * H
    rows = _BYTES_PER_KNOT_HANDLE * n * H
    field = blame(formation=H / 224.0, ds=0.1 / step, s_start=-s_a / 100.0, s_end=s_b / 100.0)
    # A route the compiled kernel cannot place: the vectorised solver's pace.
    slow = 1.0 if path is None or path.table.polar else VECTORISED_PLACEMENT_FACTOR
    refine = 0.0
    if path is not None:  # the constant-speed reference's peaks, refined by one-position placements
        wanted = 1 + (max_accel is not None) + (max_lateral_accel is not None)
        refine = wanted * _REFINE_CALLS * H * _SECONDS_PER_HANDLE_CALL * slow
    cost = Cost(
        bytes=rows + PLACEMENT_BYTES_PER_HANDLE_STEP * _CHUNK * H,
        seconds=slow * PLACEMENT_SECONDS_PER_HANDLE_STEP * steps + _SECONDS_PER_KNOT_HANDLE * n * H + refine,
        what=f"a speed profile of {format_count(n)} knots × {H:,} handles",
        field=field,
    )
    return _Plan(formation, turn, (s_a, s_b), before, after, cost)


def speed_profile(
    formation: Formation | None = None,
    *,
    turn: Turnaround | None = None,
    speed_limit: float = 2.0,
    max_accel: float | None = None,
    max_lateral_accel: float | None = None,
    s_start: float = -100.0,
    s_end: float = 100.0,
    start_speed: float | None = None,
    end_speed: float | None = None,
    ds: float = 0.1,
    dt: float | None = 1.0,
    method: str = "passes",
    path: CompositePath | None = None,
) -> SpeedProfileResult:
    """The fastest lead motion through a window of the turnaround (or of ``path``) under every agent's limits.

    Parameters
    ----------
    formation : Formation, optional
        Default: the 223-agent echelon.
    turn : Turnaround, optional
        Default: the contest's S-curve (pitch 1.7 m, R = 4.5 m, k = 2).
    speed_limit, max_accel, max_lateral_accel : float
        Limits of every agent (m/s, m/s², m/s²; None: not limited).
    s_start, s_end : float, default −100, 100
        Window of lead arc positions (m, 0 at the entry; the turn study's −100…100 s at 1 m/s).
    start_speed, end_speed : float, optional
        Lead speeds at the window's ends (m/s); None: free.
    ds : float, default 0.1
        Knot spacing (m).
    dt : float or None, default 1
        Output time step of the agents' motion (s).
    method : {"toppra", "passes"}
    path : CompositePath, optional
        The lead's path instead of the S-curve (``turn`` then None; a route of
        :func:`coilpath.paths.route_path`, ``s = 0`` at its start): the window is of its lead
        positions, continued by straight lines past its ends where the window or the chain runs off them.

    Returns
    -------
    SpeedProfileResult

    Examples
    --------
    >>> from coilpath.formation import Formation, bench_dragon
    >>> r = speed_profile(Formation(bench_dragon().bodies[:4]), max_accel=0.5, s_start=0.0, s_end=20.0, ds=0.5)
    >>> r.max_agent_accel_mps2 <= 0.5 + 1e-9, r.speed_excess_mps <= 1e-9
    (True, True)

    Along a route (a line, a half circle of 4 m, a line), no slower than the constant speed:

    >>> from coilpath.paths import route_path
    >>> hairpin = route_path({"segments": [{"kind": "line", "length": 5}, {"kind": "arc", "radius": 4,
    ...                       "angle": 180}, {"kind": "line", "length": 5}]}, lead_in=7.0)
    >>> r = speed_profile(Formation.uniform(3, 2.0, 0.3, 0.2), path=hairpin, max_lateral_accel=0.5, s_start=0.0,
    ...                   s_end=hairpin.s_max, ds=0.5, dt=None)
    >>> r.time_s <= r.constant_speed_time_s, r.speed_excess_mps <= 1e-9, r.max_agent_lateral_accel_mps2 <= 0.5 + 1e-9
    (True, True, True)
    """
    kw = {"speed_limit": speed_limit, "max_accel": max_accel, "max_lateral_accel": max_lateral_accel}
    kw |= {"start_speed": start_speed, "end_speed": end_speed, "ds": ds, "dt": dt, "method": method}
    plan = _plan(formation, turn, s_start=s_start, s_end=s_end, **kw, path=path)
    require(plan.cost)
    if path is not None:  # the one solver on any path; its own refined peaks give the constant-speed reference
        full = with_leads(path, plan.before, plan.after)
        return time_optimal_profile(full, plan.formation, *plan.window, **kw)
    paths = turn_paths(plan.turn, plan.before, plan.after)
    s_a, s_b = plan.window
    peak, _, _ = peak_speed_ratio(paths, plan.formation, s_a, s_b)  # as max_lead_speed: the default PeakSearch
    return time_optimal_profile(paths, plan.formation, s_a, s_b, peak_ratio=float(peak), **kw)


@same_parameters(speed_profile)
def speed_profile_cost(*args, **kwargs) -> Cost:
    """What :func:`speed_profile` with the same arguments would cost, without doing it.

    The same validation (and errors) as :func:`speed_profile`; the estimate counts the
    placements of the knots, their midpoints, the joint crossings and the output
    state at the measured placement throughput, and the solver's rows.

    Examples
    --------
    >>> c = speed_profile_cost()
    >>> c.field, c.what
    ('formation', 'a speed profile of 2,001 knots × 224 handles')
    >>> speed_profile_cost(ds=1e-3).field
    'ds'
    """
    return _plan(**arguments(speed_profile, args, kwargs)).cost
