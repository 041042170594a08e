"""Contact studies: first contact on the inward spiral, minimum pitch, peak collision probability.

The contact scan
----------------
Contact windows open and close (the lead's corner sweeps past the bodies of the
next turn out one after another, each giving a parabolic dip of the clearance), so
the scan never bisects blindly. It works on the *separations of individual pairs*:

1. Level 0, the whole formation: lead positions every ``ds_scan`` metres of lead
   travel (``dt_scan = ds_scan / v``); exact clearance with the broad phase.
2. Zoom. A pair can only touch inside ``(t_k, t_k+1)`` if at one of the two samples
   its separation is at most ``K·dt/2``, where ``K`` bounds how fast a separation
   can fall (``rate`` m per metre of lead travel, so ``K = rate · v``). Every such
   pair is re-sampled ``zoom`` times more finely on the neighbouring intervals,
   using only the front of the formation that the flagged pairs need (handles
   ``0 … max j + 1``: a body's position depends only on the handles in front of
   it). This repeats for ``levels`` levels; each level proves the unflagged
   intervals contact-free (given ``K``) and keeps both sign changes and near-zero
   local minima (short contact windows) for the next level.
3. Refinement: the first sign change of any flagged pair at the finest level is
   refined with :func:`scipy.optimize.brentq` (``xtol`` 1e-10 s) on that pair's
   exact separation; the earliest root wins. A contact window can only be missed
   if its penetration is below ``K·dt_min/2`` (1.25e-5 m with the defaults).
4. Verification: the whole formation at ``t* ± 1e-6 s`` must be clear / in contact.

The default ``rate = 0.1`` is about 3 times the steepest fall of any near-contact
separation in the default run (see docs/validation_collision.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from ..budget import Cost, require
from ..checks import check_bool, check_finite, check_int, check_positive, check_range
from ..collision import (
    Clearance,
    collision_probability,
    collision_probability_mc,
    pair_separation,
    pair_separations,
)
from ..errors import CoilpathError, InputError
from ..formation import Formation
from ..kinematics import ChainState, format_count, place_chain
from ..paths import CompositePath, check_length, spiral_arc_length
from .trajectory import DEFAULT_THETA_LEAD, _check_theta_lead, check_formation, default_spiral_path

__all__ = [
    "CONTACT_BYTES_PER_HANDLE_SAMPLE",
    "CONTACT_SECONDS_PER_HANDLE_SAMPLE",
    "WAY_IN_SECONDS_PER_HANDLE_SAMPLE",
    "FirstContactResult",
    "MinPitchResult",
    "ProbabilityPeakResult",
    "collision_probability_peak",
    "collision_probability_peak_cost",
    "first_contact",
    "first_contact_cost",
    "min_pitch",
    "min_pitch_cost",
    "time_to_radius",
]

_DS_SCAN = 2.0  # m of lead travel between level-0 samples
_RATE = 0.1  # m of separation per m of lead travel
_ZOOM = 10
_LEVELS = 4
_VERIFY_DT = 1e-6
_PITCH_BISECT = 4e-3  # m: bracket width where min_pitch switches from bisection to root finding
_RATE_MAX = 100.0  # m per m: no separation falls faster than a few times the lead speed
_CHUNK = 512  # level-0 samples placed at once by the contact scan
_MIN_TOL = 1e-12  # m: smallest pitch bracket of min_pitch
_MAX_SCAN = 100_000  # most scan pitches of min_pitch
_MAX_SAMPLES = 10**9  # most Monte Carlo samples
_Z_MAX = 8.0  # collision_probability's default reach, in units of 3σ
# Collision probability, measured on the default trajectory (301 × 223) with sigma 0.01–0.05
# m (tracemalloc and wall time on the 2-core Xeon of docs/performance.md), rounded up:
_PROB_SECONDS_PER_BODY_TIME = 5e-6  # broad phase of the near pairs (3.7 µs)
_PROB_BYTES_PER_BODY_TIME = 400.0  # body frames and candidates over all times at once
_PROB_SECONDS_PER_PAIR = 8e-5  # closed form per near pair (46–75 µs)
_PROB_BYTES_PER_PAIR = 10_000.0  # its (32 features × 8 coordinates) gradients, a batch at a time
_PROB_BATCH = 4096.0  # pairs per batch of the closed form (collision._PROBABILITY_BATCH)
_MC_SECONDS_PER_PAIR_SAMPLE = 5e-7  # Monte Carlo per near pair and sample at the peak (0.24–0.4 µs)
_MC_BATCH_BYTES = 2_000_000 * 16 * 3.0  # its noise batches (2·10⁶ handle-samples of (x, y))

#: Time of the contact scan per handle and level-0 sample (s), zoom, refinement and
#: verification included: first_contact measured on the 2-core Xeon of docs/performance.md
#: at 1.5–2.1 µs (the default run, 220 samples × 224 handles; 1,002 handles; dt_scan = 0.2 s),
#: rounded up.
CONTACT_SECONDS_PER_HANDLE_SAMPLE = 3e-6
#: The same for the way-in scans of min_pitch (1 s steps, no verification): 1.7 µs measured
#: on the default min_pitch (about 14 scans of 300 samples × 224 handles), rounded up.
WAY_IN_SECONDS_PER_HANDLE_SAMPLE = 2.5e-6
#: Peak memory of the contact scan per handle and level-0 sample of one chunk (bytes):
#: placement (176 B) plus the broad phase and pair separations, measured with
#: tracemalloc on the same runs and min_pitch (≤ 850 B), rounded up; at most 513 samples are held.
CONTACT_BYTES_PER_HANDLE_SAMPLE = 1000.0


def _blame(**factors: float) -> str:
    """The parameter whose factor (its size over the default's) is largest: the one a user would change."""
    return max(factors.items(), key=lambda kv: kv[1])[0]


def _scan_cost(
    n_handles: int, window: float, dt: float, scans: float, field: str, rate: float = CONTACT_SECONDS_PER_HANDLE_SAMPLE
) -> Cost:
    """Cost of ``scans`` contact scans over ``window`` seconds at level-0 step ``dt``, ``rate`` s per handle-sample."""
    with np.errstate(over="ignore", invalid="ignore"):
        samples = float(np.ceil(window / dt - 1e-9)) + 1.0
    H = float(n_handles)
    return Cost(
        bytes=CONTACT_BYTES_PER_HANDLE_SAMPLE * min(samples, _CHUNK + 1.0) * H,
        seconds=rate * samples * H * scans,
        what=f"{format_count(scans)} contact scan(s) of {format_count(samples)} samples × {n_handles:,} handles",
        field=field,
    )


def _truncate(formation: Formation, n_bodies: int) -> Formation:
    n = max(1, min(formation.n_bodies, int(n_bodies)))
    return formation if n == formation.n_bodies else formation.sub(0, n)


def _slice_state(state: ChainState, k: int | slice) -> ChainState:
    sl = slice(k, k + 1) if isinstance(k, int) else k
    return ChainState(
        t=state.t[sl],
        s=state.s[sl],
        xy=state.xy[sl],
        tangent=state.tangent[sl],
        speed=state.speed[sl],
        segment=state.segment[sl],
    )


@dataclass(frozen=True)
class _ScanOutcome:
    time_s: float | None
    pair: tuple[int, int] | None
    t_grid: np.ndarray  # level-0 times (s)
    clearance: Clearance  # level-0 clearance
    verified: bool
    state: ChainState | None  # full formation at the contact time


def _contact_scan(
    path: CompositePath,
    formation: Formation,
    lead_speed: float,
    t_start: float,
    t_end: float,
    *,
    dt_scan: float,
    rate: float,
    zoom: int = _ZOOM,
    levels: int = _LEVELS,
    chunk: int = 512,
    verify: bool = True,
) -> _ScanOutcome:
    """Earliest contact in ``[t_start, t_end]``; see the module docstring."""
    v = lead_speed
    K = rate * v
    n = max(1, math.ceil((t_end - t_start) / dt_scan - 1e-9))
    t_grid = np.linspace(t_start, t_end, n + 1)
    dt0 = (t_end - t_start) / n
    horizon = max(0.5 * K * dt0, 1e-3)
    values, pairs = [], []
    found = None
    k0 = 0
    while k0 < t_grid.size - 1 or (k0 == 0 and t_grid.size == 1):
        k1 = min(t_grid.size, k0 + chunk + 1)
        tc = t_grid[k0:k1]
        st = place_chain(path, formation, v * tc, lead_speed=v, t=tc)
        ps = pair_separations(st.xy, formation, horizon)
        cl = Clearance.from_pairs(tc.size, ps, horizon)
        values.append(cl.value if k0 == 0 else cl.value[1:])
        pairs.append(cl.pair if k0 == 0 else cl.pair[1:])
        if (k0 == 0 and cl.value[0] <= 0.0) or (levels == 0 and np.any(cl.value <= 0.0)):
            k = int(np.argmax(cl.value <= 0.0))
            found = (float(tc[k]), (int(cl.pair[k, 0]), int(cl.pair[k, 1])))
            break
        hit = None if levels == 0 else _zoom(path, formation, v, tc, ps, horizon, K, zoom, levels)
        if hit is not None:
            found = hit
            break
        k0 = k1 - 1
        if k1 == t_grid.size:
            break
    value = np.concatenate(values)
    pair = np.concatenate(pairs)
    clr = Clearance(value, pair, horizon)
    tg = t_grid[: value.size]
    if found is None:
        return _ScanOutcome(None, None, tg, clr, True, None)
    t_star, pr = found
    # Verify on the whole formation and keep the state at the contact time.
    tv = np.array([t_star, max(t_start, t_star - _VERIFY_DT), min(t_end, t_star + _VERIFY_DT)])
    st = place_chain(path, formation, v * tv, lead_speed=v, t=tv)
    ok = True
    if verify:
        cv = Clearance.from_pairs(3, pair_separations(st.xy, formation, horizon), horizon)
        ok = bool((cv.value[1] > 0 or tv[1] == t_start) and cv.value[2] <= 0)
    return _ScanOutcome(float(t_star), pr, tg, clr, ok, _slice_state(st, 0))


def _flag_level0(ps, T, N, horizon, budget):
    """Level-0 intervals ``[k, k+1]`` (as (i, j, k)) where a pair could touch.

    Flag when ``sep_k + sep_k+1 <= budget = K·dt`` (a pair missing from the broad
    phase at a sample is at separation >= horizon, and ``horizon >= budget/2``), and
    every interval that ends in a contact sample.
    """
    # A record above the budget cannot be part of a flagged sum; dropping it makes its
    # neighbours see "missing" (>= horizon), which keeps the test conservative.
    sm = np.flatnonzero(ps.sep <= budget)
    pid = ps.i[sm] * N + ps.j[sm]
    t_sm = ps.t_index[sm]
    o = np.lexsort((t_sm, pid))
    tt, pp, ss = t_sm[o], pid[o], ps.sep[sm][o]
    nxt = np.full(tt.size, horizon)
    prv_pos = np.ones(tt.size, dtype=bool)
    if tt.size > 1:
        same = (pp[1:] == pp[:-1]) & (tt[1:] == tt[:-1] + 1)
        nxt[:-1] = np.where(same, ss[1:], horizon)
        prv_pos[1:] = ~same | (ss[:-1] > 0.0)
    fwd = (ss + nxt <= budget) & (tt + 1 <= T - 1) & (ss > 0.0)
    back = (ss <= 0.0) & prv_pos & (tt >= 1)
    k = np.concatenate((tt[fwd], tt[back] - 1))
    p = np.concatenate((pp[fwd], pp[back]))
    return p // N, p % N, k


def _zoom(path, formation, v, tc, ps, horizon, K, zoom, levels):
    """Zoom into the flagged pair intervals of one level-0 chunk; ``(t*, (i, j))`` or None."""
    T, N = tc.size, formation.n_bodies
    dt = (tc[-1] - tc[0]) / max(1, T - 1)
    pi, pj, k = _flag_level0(ps, T, N, horizon, K * dt)
    neg = ps.sep <= 0.0
    k_neg = int(ps.t_index[neg].min()) if neg.any() else T
    keep = k < k_neg
    items = _merge(pi[keep], pj[keep], tc[k[keep]], tc[k[keep] + 1])
    crossings = None
    for level in range(levels):
        pi_, pj_, ta_, tb_ = items
        if pi_.size == 0:
            return None
        dt = dt / zoom
        last = level == levels - 1
        # Samples of every item, in time order within the item.
        n = np.maximum(1, np.ceil((tb_ - ta_) / dt - 1e-9).astype(np.intp))
        total = float(np.sum(n + 1.0))
        # Many flagged pairs (a large rate or a dense coil) make many samples: refuse over the budget
        # (their placement is checked by place_chain, on the distinct times only).
        require(
            Cost(bytes=total * 160.0, seconds=total * 1e-6, what=f"a zoom level of {format_count(total)} pair samples"),
            "rate",
        )
        starts = np.concatenate(([0], np.cumsum(n + 1)[:-1]))
        owner = np.repeat(np.arange(pi_.size), n + 1)
        kk = np.arange(owner.size) - starts[owner]
        times = ta_[owner] + (tb_ - ta_)[owner] * (kk / n[owner])
        tu, inv = np.unique(times, return_inverse=True)
        f = _truncate(formation, int(pj_.max()) + 1)
        st = place_chain(path, f, v * tu, lead_speed=v, t=tu)
        sep = pair_separation(st, f, pi_[owner], pj_[owner], inv)
        big = owner.size
        first_neg = np.minimum.reduceat(np.where(sep <= 0.0, np.arange(big), big), starts)
        has_neg = first_neg < big
        t_first_neg = float(times[first_neg[has_neg]].min()) if has_neg.any() else np.inf
        cr = has_neg & (first_neg > starts)
        crossings = (times[first_neg[cr] - 1], times[first_neg[cr]], pi_[cr], pj_[cr])
        if last:
            break
        g = np.arange(big - 1)
        same = owner[1:] == owner[:-1]
        fn = first_neg[owner[:-1]]
        ok = same & (g + 1 <= fn)
        flag = ok & ((sep[:-1] + sep[1:] <= K * dt) | (g + 1 == fn)) & (times[:-1] < t_first_neg)
        gf = g[flag]
        items = _merge(pi_[owner[gf]], pj_[owner[gf]], times[gf], times[gf + 1])
    if crossings is None or crossings[0].size == 0:
        return None
    best = None
    for c in np.argsort(crossings[0]):
        ta, tb, i, j = float(crossings[0][c]), float(crossings[1][c]), int(crossings[2][c]), int(crossings[3][c])
        if best is not None and ta >= best[0]:
            break
        f = _truncate(formation, max(i, j) + 1)
        ii, jj = np.array([i]), np.array([j])

        def g_(t, f=f, ii=ii, jj=jj):
            s = place_chain(path, f, np.array([v * t]), lead_speed=v)
            return float(pair_separation(s, f, ii, jj)[0, 0])

        root = brentq(g_, ta, tb, xtol=1e-10, rtol=4 * np.finfo(float).eps, maxiter=200)
        if best is None or root < best[0]:
            best = (root, (i, j))
    return best


def _merge(pi, pj, ta, tb):
    """Merge overlapping or touching intervals of the same pair; arrays ``(I, J, A, B)``."""
    pi, pj = np.asarray(pi, dtype=np.intp), np.asarray(pj, dtype=np.intp)
    ta, tb = np.asarray(ta, dtype=float), np.asarray(tb, dtype=float)
    if pi.size == 0:
        return pi, pj, ta, tb
    o = np.lexsort((ta, pj, pi))
    pi, pj, ta, tb = pi[o], pj[o], ta[o], tb[o]
    newpair = np.ones(pi.size, dtype=bool)
    newpair[1:] = (pi[1:] != pi[:-1]) | (pj[1:] != pj[:-1])
    gid = np.cumsum(newpair) - 1
    span = float(tb.max() - ta.min()) + 1.0
    base = float(ta.min())
    cmax = np.maximum.accumulate((tb - base) + gid * 2.0 * span)
    start = newpair.copy()
    start[1:] |= (ta[1:] - base) + gid[1:] * 2.0 * span > cmax[:-1]
    idx = np.flatnonzero(start)
    return pi[idx], pj[idx], ta[idx], np.maximum.reduceat(tb, idx)


def _scan_params(lead_speed, dt_scan, rate):
    v = check_positive("lead_speed", lead_speed, "m/s")
    dt = _DS_SCAN / v if dt_scan is None else check_positive("dt_scan", dt_scan, "s")
    if rate is None:
        r = _RATE
    else:
        r = check_range("rate", rate, 0.0, _RATE_MAX, lo_open=True, unit="m per m of lead travel")
    return v, dt, r


# ----------------------------------------------------------------------------------------------
# First contact
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FirstContactResult:
    """Result of :func:`first_contact`.

    Attributes
    ----------
    found : bool
        False when no non-neighbour bodies touch in the scanned window (a result, not an error).
    time_s : float or None
        Earliest contact time (s).
    bodies : tuple of int or None
        The two bodies ``(i, j)`` that touch, ``i < j``, 0-based (body 0 is the lead).
    lead_polar_angle_rad : float or None
        The lead's *spiral angle* θ at contact (rad): the unwrapped polar angle of the
        spiral ``r = bθ``, which starts at ``theta_lead`` (32π) and decreases while coiling in.
    lead_polar_angle_wrapped_rad : float or None
        The ordinary polar angle ``atan2(y, x)`` of the lead, in ``[0, 2π)``.
    lead_xy_m : tuple of float or None
        Lead handle position (m).
    state : ChainState or None
        Every handle at the contact time (one time), e.g. for result2.xlsx.
    t_window_s : tuple of float
        Scanned time window (s).
    verified : bool
        The whole formation is clear at ``t − 1e-6 s`` and in contact at ``t + 1e-6 s``.
    pitch, lead_speed, theta_lead : float
    scan_t, scan_clearance : ndarray
        Level-0 scan times (s) and clearance (m, saturated at the scan horizon).
    """

    found: bool
    time_s: float | None
    bodies: tuple[int, int] | None
    lead_polar_angle_rad: float | None
    lead_polar_angle_wrapped_rad: float | None
    lead_xy_m: tuple[float, float] | None
    state: ChainState | None
    t_window_s: tuple[float, float]
    verified: bool
    pitch: float
    lead_speed: float
    theta_lead: float
    scan_t: np.ndarray = field(repr=False)
    scan_clearance: np.ndarray = field(repr=False)

    def summary(self) -> dict:
        """The ``"first_contact"`` entry of summary.json."""
        return {
            "time_s": self.time_s,
            "bodies": list(self.bodies) if self.bodies is not None else None,
            "lead_polar_angle_rad": self.lead_polar_angle_rad,
            "lead_xy_m": list(self.lead_xy_m) if self.lead_xy_m is not None else None,
        }


@dataclass(frozen=True)
class _ContactPlan:
    formation: Formation
    path: CompositePath
    pitch: float
    theta_lead: float
    v: float
    dt: float
    rate: float
    t_end: float
    cost: Cost


def _first_contact_plan(formation, pitch, lead_speed, theta_lead, t_max, dt_scan, rate, clockwise) -> _ContactPlan:
    formation = check_formation(formation)
    pitch = check_length("pitch", pitch)
    theta_lead = _check_theta_lead(theta_lead)
    check_bool("clockwise", clockwise)
    v, dt, r = _scan_params(lead_speed, dt_scan, rate)
    if t_max is not None:
        t_max = check_positive("t_max", t_max, "s")
    path = default_spiral_path(formation, pitch, theta_lead, clockwise=clockwise)
    t_end = path.s_max / v if t_max is None else min(path.s_max / v, t_max)
    H = formation.n_handles
    samples = t_end / dt
    field = _blame(
        formation=H / 224.0,
        **{"dt_scan" if dt_scan is not None and dt < _DS_SCAN / v else "t_max": samples / 220.0},
    )
    return _ContactPlan(formation, path, pitch, theta_lead, v, dt, r, t_end, _scan_cost(H, t_end, dt, 1.0, field))


def first_contact_cost(
    formation: Formation | None = None,
    *,
    pitch: float = 0.55,
    lead_speed: float = 1.0,
    theta_lead: float = DEFAULT_THETA_LEAD,
    t_max: float | None = None,
    dt_scan: float | None = None,
    rate: float | None = None,
    clockwise: bool = True,
) -> Cost:
    """What :func:`first_contact` with the same arguments would cost, without doing it.

    The same validation (and errors) as :func:`first_contact`; the estimate is the
    level-0 samples of the scan window times the handles at the measured scan
    throughput (:data:`CONTACT_SECONDS_PER_HANDLE_SAMPLE`). ``field`` is
    ``"formation"``, ``"dt_scan"`` (when given below its default) or ``"t_max"``.
    """
    return _first_contact_plan(formation, pitch, lead_speed, theta_lead, t_max, dt_scan, rate, clockwise).cost


def first_contact(
    formation: Formation | None = None,
    *,
    pitch: float = 0.55,
    lead_speed: float = 1.0,
    theta_lead: float = DEFAULT_THETA_LEAD,
    t_max: float | None = None,
    dt_scan: float | None = None,
    rate: float | None = None,
    clockwise: bool = True,
) -> FirstContactResult:
    """Earliest time at which any non-neighbour bodies touch on the inward spiral.

    Parameters
    ----------
    formation : Formation, optional
        Default: the paper's 223-agent echelon.
    pitch : float, default 0.55
        Spiral pitch (m), > 0.
    lead_speed : float, default 1
        Lead speed (m/s), > 0.
    theta_lead : float, default 32π
        Spiral angle of the lead at t = 0 (rad), > 0.
    t_max : float, optional
        End of the scan window (s), > 0. The window also ends when the lead reaches
        the spiral centre.
    dt_scan : float, optional
        Level-0 sampling step (s); default 2 m of lead travel.
    rate : float, optional
        Bound on how fast a separation falls, in m per m of lead travel (default 0.1);
        see the module docstring.
    clockwise : bool, default True
        Sense of coiling; the mirror image has the same contact time and bodies.

    Returns
    -------
    FirstContactResult
        ``found=False`` when nothing touches in the window.
    """
    plan = _first_contact_plan(formation, pitch, lead_speed, theta_lead, t_max, dt_scan, rate, clockwise)
    require(plan.cost)
    formation, path, v, dt, r, t_end = plan.formation, plan.path, plan.v, plan.dt, plan.rate, plan.t_end
    pitch, theta_lead = plan.pitch, plan.theta_lead
    out = _contact_scan(path, formation, v, 0.0, t_end, dt_scan=dt, rate=r)
    if out.time_s is None:
        return FirstContactResult(
            False,
            None,
            None,
            None,
            None,
            None,
            None,
            (0.0, t_end),
            True,
            pitch,
            v,
            theta_lead,
            out.t_grid,
            out.clearance.value,
        )
    st = out.state
    seg = path.segments[0]
    _, q = path.locate(st.s[0, :1])
    theta = float(seg.theta_of_q(q)[0])
    x, y = (float(c) for c in st.xy[0, 0])
    wrapped = float(math.atan2(y, x) % (2 * math.pi))
    return FirstContactResult(
        True,
        out.time_s,
        out.pair,
        theta,
        wrapped,
        (x, y),
        st,
        (0.0, t_end),
        out.verified,
        pitch,
        v,
        theta_lead,
        out.t_grid,
        out.clearance.value,
    )


# ----------------------------------------------------------------------------------------------
# Minimum pitch
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class MinPitchResult:
    """Result of :func:`min_pitch`.

    Attributes
    ----------
    pitch_m : float
        Smallest pitch (m) for which the lead reaches the turning circle with no
        contact on the way in (to ``tol``).
    turn_radius_m : float
    infeasible_pitch_m : float
        The largest pitch (m) shown infeasible, ``pitch_m − infeasible_pitch_m <= tol``.
    scan_pitch_m, scan_margin_m : ndarray
        Pitch samples of the scan and their clearance margin (m): the minimum level-0
        clearance on the way in, saturated at the scan horizon; negative (or 0) when
        infeasible.
    scan_feasible : ndarray of bool
    contact_time_s : float or None
        First contact time just below ``pitch_m`` (at ``infeasible_pitch_m``).
    contact_bodies : tuple of int or None
    """

    pitch_m: float
    turn_radius_m: float
    infeasible_pitch_m: float
    scan_pitch_m: np.ndarray = field(repr=False)
    scan_margin_m: np.ndarray = field(repr=False)
    scan_feasible: np.ndarray = field(repr=False)
    contact_time_s: float | None = None
    contact_bodies: tuple[int, int] | None = None

    def summary(self) -> dict:
        """The ``"min_pitch"`` entry of summary.json."""
        return {"pitch_m": self.pitch_m, "turn_radius_m": self.turn_radius_m}


def time_to_radius(pitch: float, theta_lead: float, radius: float, lead_speed: float = 1.0) -> float:
    """Time (s) at which the lead, starting at spiral angle ``theta_lead``, reaches ``radius`` (m).

    Parameters
    ----------
    pitch : float
        m, > 0.
    theta_lead : float
        Start angle (rad), > 0.
    radius : float
        m, in ``[0, start radius]``: the lead coils in, so a radius outside its start is never reached.
    lead_speed : float, default 1
        m/s, > 0.

    Returns
    -------
    float
        s, >= 0.
    """
    pitch = check_positive("pitch", pitch, "m")
    theta_lead = _check_theta_lead(theta_lead)
    v = check_positive("lead_speed", lead_speed, "m/s")
    b = pitch / (2 * math.pi)
    r_start = b * theta_lead
    radius = check_range("radius", radius, 0.0, r_start, unit=f"m (the lead starts at radius {r_start:g} m)")
    s = float(spiral_arc_length(theta_lead, b)) - float(spiral_arc_length(radius / b, b))
    return max(s, 0.0) / v


def _way_in(formation, pitch, theta_lead, radius, v, dt, r, levels=_LEVELS):
    """Contact scan of the way in at one pitch: ``(feasible, margin, outcome)``.

    ``levels = 0``: level-0 samples only (the grid always contains the end, where
    the lead's radius is ``radius``); otherwise the full zoom of the module docstring.
    ``margin`` is the minimum level-0 clearance (m), saturated at the scan horizon.
    """
    path = default_spiral_path(formation, pitch, theta_lead)
    t_r = time_to_radius(pitch, theta_lead, radius, v)
    out = _contact_scan(path, formation, v, 0.0, t_r, dt_scan=dt, rate=r, levels=levels, verify=False)
    return out.time_s is None, float(out.clearance.value.min()), out


@dataclass(frozen=True)
class _PitchPlan:
    formation: Formation
    R: float
    lo: float
    hi: float
    n_scan: int
    tol: float
    v: float
    dt: float
    rate: float
    theta_lead: float
    cost: Cost


def _min_pitch_plan(formation, turn_radius, pitch_lo, pitch_hi, n_scan, tol, lead_speed, theta_lead, dt_scan, rate):
    formation = check_formation(formation)
    R = check_length("turn_radius", turn_radius)
    lo = check_length("pitch_lo", pitch_lo)
    hi = check_length("pitch_hi", pitch_hi)
    if lo >= hi:
        raise InputError("pitch_hi", f"> pitch_lo = {lo:g} m (the pitch range is empty)", hi)
    theta_lead = check_finite("theta_lead", theta_lead)
    if theta_lead <= 0:
        raise InputError("theta_lead", "> 0 rad", theta_lead)
    r_start_lo = lo * theta_lead / (2 * math.pi)
    if R >= hi * theta_lead / (2 * math.pi):
        raise InputError(
            "turn_radius",
            f"< {hi * theta_lead / (2 * math.pi):g} m (the lead's start radius at pitch_hi: the circle must lie "
            "inside the start)",
            R,
        )
    if R >= r_start_lo:
        raise InputError(
            "pitch_lo",
            f"> {2 * math.pi * R / theta_lead:g} m (at smaller pitches the lead starts inside the turning circle)",
            lo,
        )
    # Below ~1e-12 m the bracket is at the float spacing of a pitch: bisection could not shrink it.
    tol = check_range("tol", tol, _MIN_TOL, hi - lo, unit="m (at most the pitch range)")
    n_scan = check_int("n_scan", n_scan, 2, _MAX_SCAN)
    v, dt, r = _scan_params(
        lead_speed, dt_scan if dt_scan is not None else 1.0 / check_positive("lead_speed", lead_speed, "m/s"), rate
    )
    # The widest pitch has the longest way in and the largest path: check both ends can be built.
    default_spiral_path(formation, lo, theta_lead)
    default_spiral_path(formation, hi, theta_lead)
    window = time_to_radius(hi, theta_lead, R, v)
    # Scans: the grid, bisection to _PITCH_BISECT, a few root steps, and the fallback bisection to tol.
    width = (hi - lo) / (n_scan - 1)
    bisect = max(0.0, math.ceil(math.log2(width / _PITCH_BISECT))) if width > _PITCH_BISECT else 0.0
    fallback = max(0.0, math.ceil(math.log2(min(width, _PITCH_BISECT) / tol)))
    # The fallback runs only when the root finding fails: count half of it.
    scans = n_scan + bisect + 4.0 + 0.5 * fallback
    H = formation.n_handles
    field = _blame(
        formation=H / 224.0,
        n_scan=n_scan / 6.0,
        tol=fallback / 12.0,
        **{"dt_scan" if dt_scan is not None else ("pitch_hi" if hi > 0.55 else "theta_lead"): window / dt / 300.0},
    )
    cost = _scan_cost(H, window, dt, scans, field, WAY_IN_SECONDS_PER_HANDLE_SAMPLE)
    return _PitchPlan(formation, R, lo, hi, n_scan, tol, v, dt, r, theta_lead, cost)


def min_pitch_cost(
    formation: Formation | None = None,
    *,
    turn_radius: float = 4.5,
    pitch_lo: float = 0.35,
    pitch_hi: float = 0.55,
    n_scan: int = 6,
    tol: float = 1e-6,
    lead_speed: float = 1.0,
    theta_lead: float = DEFAULT_THETA_LEAD,
    dt_scan: float | None = None,
    rate: float | None = None,
) -> Cost:
    """What :func:`min_pitch` with the same arguments would cost, without doing it.

    The same validation (and errors) as :func:`min_pitch`. The estimate counts the
    contact scans of the way in (the ``n_scan`` grid, the bisection down to 4 mm,
    a few root-finding steps and the fallback bisection down to ``tol``), each over
    the longest way in (at ``pitch_hi``) at :data:`CONTACT_SECONDS_PER_HANDLE_SAMPLE`.
    """
    return _min_pitch_plan(
        formation, turn_radius, pitch_lo, pitch_hi, n_scan, tol, lead_speed, theta_lead, dt_scan, rate
    ).cost


def min_pitch(
    formation: Formation | None = None,
    *,
    turn_radius: float = 4.5,
    pitch_lo: float = 0.35,
    pitch_hi: float = 0.55,
    n_scan: int = 6,
    tol: float = 1e-6,
    lead_speed: float = 1.0,
    theta_lead: float = DEFAULT_THETA_LEAD,
    dt_scan: float | None = None,
    rate: float | None = None,
) -> MinPitchResult:
    """Smallest spiral pitch for which the lead reaches the turning circle without contact.

    "On the way in" means: from the start (the lead at spiral angle ``theta_lead``,
    16 turns out by default) until the lead's radius equals ``turn_radius``, both
    ends included; no two non-neighbour bodies may touch at any time in between
    (first-contact scan of the module docstring on that window).

    Feasibility is not monotone in pitch in general, so pitches are scanned on a grid
    first; the transition is refined by bisection only on the bracket just below the
    smallest feasible scan pitch, where the scan shows the switch, and both ends of the
    final bracket are checked again.

    Parameters
    ----------
    formation : Formation, optional
    turn_radius : float, default 4.5
        Radius R of the turning circle (m), > 0 and below the lead's start radius
        ``pitch_lo·theta_lead/2π``.
    pitch_lo, pitch_hi : float
        Search range (m), ``0 < pitch_lo < pitch_hi``.
    n_scan : int, default 6
        Scan pitches (>= 2), evenly spaced; each gets the full contact scan.
    tol : float, default 1e-6
        Bracket width (m).
    lead_speed, theta_lead, dt_scan, rate
        As in :func:`first_contact`.

    Returns
    -------
    MinPitchResult

    Raises
    ------
    InputError
        On a bad radius or an empty range.
    CoilpathError
        If no scanned pitch in the range is feasible.
    """
    plan = _min_pitch_plan(
        formation, turn_radius, pitch_lo, pitch_hi, n_scan, tol, lead_speed, theta_lead, dt_scan, rate
    )
    require(plan.cost)
    formation, R, lo, hi, n_scan, tol = plan.formation, plan.R, plan.lo, plan.hi, plan.n_scan, plan.tol
    v, dt, r, theta_lead = plan.v, plan.dt, plan.rate, plan.theta_lead
    grid = np.linspace(lo, hi, int(n_scan))
    feas = np.zeros(grid.size, dtype=bool)
    margin = np.zeros(grid.size)
    outs = []
    for k, p in enumerate(grid):
        feas[k], margin[k], out = _way_in(formation, float(p), theta_lead, R, v, dt, r)
        outs.append(out)
    if not feas.any():
        raise CoilpathError(
            f"no pitch in [{lo:g}, {hi:g}] m lets the lead reach the turning circle R = {R:g} m without contact; "
            "raise pitch_hi"
        )
    k = int(np.argmax(feas))
    if k == 0:
        raise CoilpathError(
            f"pitch_lo = {lo:g} m is already feasible: the minimum pitch lies below the range; lower pitch_lo"
        )
    a, b = float(grid[k - 1]), float(grid[k])  # the switch: infeasible -> feasible
    out_a = outs[k - 1]
    # Bisection with the full test while the bracket is wide (contact windows open and
    # close as the pitch changes, roughly every few mm of pitch) ...
    while b - a > _PITCH_BISECT:
        mid = 0.5 * (a + b)
        ok, _, out = _way_in(formation, mid, theta_lead, R, v, dt, r)
        if ok:
            b = mid
        else:
            a, out_a = mid, out
    # ... then follow the contact found at the infeasible end: its depth is smooth in pitch.
    for _ in range(20):
        # Depth of the contact found at a, as a smooth function of pitch: the minimum
        # over a window around that contact of the contacting pair's separation.
        d = _dip_depth(formation, theta_lead, R, v, out_a.pair, out_a.time_s)
        da, db = d(a), d(b)
        if not (da <= 0.0 < db):
            break
        root = brentq(d, a, b, xtol=1e-3 * tol, rtol=4 * np.finfo(float).eps)
        hi_p = min(b, root + 0.5 * tol)
        ok_hi, _, out_hi = _way_in(formation, hi_p, theta_lead, R, v, dt, r)
        if ok_hi:
            lo_p = max(a, root - 0.5 * tol)
            if d(lo_p) > 0.0:
                break
            return MinPitchResult(float(root), R, float(lo_p), grid, margin, feas, out_a.time_s, out_a.pair)
        # Another contact just above the root: it becomes the new lower end.
        a, out_a = hi_p, out_hi
    # Fallback: plain bisection with the full contact scan on the bracket.
    while b - a > tol:
        mid = 0.5 * (a + b)
        if not a < mid < b:  # the bracket is down to adjacent floats
            break
        ok, _, out = _way_in(formation, mid, theta_lead, R, v, dt, r)
        if ok:
            b = mid
        else:
            a, out_a = mid, out
    return MinPitchResult(float(b), R, float(a), grid, margin, feas, out_a.time_s, out_a.pair)


def _dip_depth(formation, theta_lead, R, v, pair, t_contact, window=(3.0, 3.0)):
    """``d(p)``: minimum of pair ``(i, j)``'s separation over lead travel around ``t_contact`` at pitch p."""
    i, j = pair
    f = _truncate(formation, max(i, j) + 1)
    ii, jj = np.array([i]), np.array([j])

    def d(p: float) -> float:
        path = default_spiral_path(f, p, theta_lead)
        t_r = time_to_radius(p, theta_lead, R, v)
        lo_t = max(0.0, t_contact - window[0] / v)
        hi_t = min(t_r, t_contact + window[1] / v)
        if hi_t <= lo_t:
            return math.inf
        ts = np.linspace(lo_t, hi_t, 61)
        st = place_chain(path, f, v * ts, lead_speed=v)
        sep = pair_separation(st, f, ii, jj)[:, 0]
        k = int(np.argmin(sep))

        def h(t: float) -> float:
            s1 = place_chain(path, f, np.array([v * t]), lead_speed=v)
            return float(pair_separation(s1, f, ii, jj)[0, 0])

        a_t, b_t = ts[max(k - 1, 0)], ts[min(k + 1, ts.size - 1)]
        res = minimize_scalar(h, bounds=(a_t, b_t), method="bounded", options={"xatol": 1e-9})
        return float(min(res.fun, sep[k]))

    return d


# ----------------------------------------------------------------------------------------------
# Collision probability along a trajectory
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ProbabilityPeakResult:
    """Result of :func:`collision_probability_peak`.

    Attributes
    ----------
    sigma_m : float
    probability : ndarray, shape (T,)
        Closed-form probability of any overlap at every time.
    peak_probability : float
        Its maximum.
    peak_index : int
    peak_time_s : float
        Time of the peak (NaN if the state has no times).
    peak_pair : tuple of int
        The pair contributing most at the peak (``(-1, -1)`` if none).
    mc_probability, mc_stderr : float
        Monte Carlo estimate at the peak and its standard error.
    """

    sigma_m: float
    probability: np.ndarray = field(repr=False)
    peak_probability: float = 0.0
    peak_index: int = 0
    peak_time_s: float = math.nan
    peak_pair: tuple[int, int] = (-1, -1)
    mc_probability: float = 0.0
    mc_stderr: float = 0.0

    def summary(self) -> dict:
        return {
            "sigma_m": self.sigma_m,
            "peak_probability": self.peak_probability,
            "peak_time_s": self.peak_time_s,
            "peak_pair": list(self.peak_pair),
            "mc_probability": self.mc_probability,
            "mc_stderr": self.mc_stderr,
        }


def _probability_plan(state, formation, sigma, n_samples, seed):
    if isinstance(state, ChainState):
        T = state.n_times
        if state.n_handles != check_formation(formation).n_handles:
            raise InputError(
                "state", f"a state of the formation's {formation.n_handles} handles", f"{state.n_handles} handles"
            )
    else:
        T = check_int("state", state, 1)  # the number of times of a trajectory still to be computed
    if T < 1:
        raise InputError("state", "a trajectory of at least one time", f"{T} times")
    formation = check_formation(formation)
    sigma = check_finite("sigma", sigma)
    if sigma < 0:
        raise InputError("sigma", ">= 0 m (standard deviation of the handle position error)", sigma)
    n_samples = check_int("n_samples", n_samples, 1, _MAX_SAMPLES)
    seed = check_int("seed", seed, 0)
    N = formation.n_bodies
    # Pairs within z_max·3σ of touching, per body and time: about 2 + 6/m × that reach on the
    # dense default coil (measured: 2.1 at 0.24 m, 2.7 at 0.48 m, 7.2 at 1.2 m, 14.7 at 2.4 m);
    # none below the gap between turns. The exact count is checked again once the pairs are known.
    pairs = float(T) * N * (2.0 + 6.0 * _Z_MAX * 3.0 * sigma) if sigma > 0 else 0.0
    pairs_peak = pairs / T
    closed = Cost(
        bytes=_PROB_BYTES_PER_BODY_TIME * float(T) * N + _PROB_BYTES_PER_PAIR * min(pairs, _PROB_BATCH),
        seconds=_PROB_SECONDS_PER_BODY_TIME * float(T) * N + _PROB_SECONDS_PER_PAIR * pairs,
        what=f"the collision probability of {T:,} times × {N:,} bodies",
        field="formation" if N > T else "sigma",
    )
    mc = Cost(
        bytes=_MC_BATCH_BYTES,
        seconds=_MC_SECONDS_PER_PAIR_SAMPLE * pairs_peak * n_samples,
        what=f"a Monte Carlo check of {n_samples:,} samples",
        field="n_samples",
    )
    return formation, sigma, n_samples, seed, closed + mc


def collision_probability_peak_cost(
    state: ChainState | int,
    formation: Formation | None = None,
    sigma: float = 0.0,
    *,
    n_samples: int = 4000,
    seed: int = 0,
) -> Cost:
    """What :func:`collision_probability_peak` would cost, without doing it.

    Parameters
    ----------
    state : ChainState or int
        The trajectory, or just its number of times (before it is computed).
    formation, sigma, n_samples, seed
        As in :func:`collision_probability_peak`, validated the same way.

    Returns
    -------
    Cost
        The closed form over every time (from an estimate of the pairs within
        reach of touching, which grows with ``sigma``) then the Monte Carlo at the
        peak; ``field`` is ``"n_samples"`` when the Monte Carlo dominates.
    """
    return _probability_plan(state, formation, sigma, n_samples, seed)[-1]


def collision_probability_peak(
    state: ChainState,
    formation: Formation,
    sigma: float,
    *,
    n_samples: int = 4000,
    seed: int = 0,
) -> ProbabilityPeakResult:
    """Peak collision probability along a trajectory and when it occurs.

    The closed form (:func:`coilpath.collision.collision_probability`) at every time
    of ``state``, then a seeded Monte Carlo check
    (:func:`coilpath.collision.collision_probability_mc`) at the peak.

    Parameters
    ----------
    state : ChainState
        The trajectory, shape (T, H), T >= 1.
    formation : Formation
    sigma : float
        Handle position error (m), >= 0.
    n_samples : int, default 4000
        Monte Carlo samples, >= 1.
    seed : int, default 0
        >= 0.

    Returns
    -------
    ProbabilityPeakResult
    """
    if not isinstance(state, ChainState):
        raise InputError("state", "a ChainState (a trajectory)", type(state).__name__)
    formation, sigma, n_samples, seed, cost = _probability_plan(state, formation, sigma, n_samples, seed)
    require(cost)
    p, best = collision_probability(state, formation, sigma)
    k = int(np.argmax(p))
    t = float(state.t[k])
    pk = (int(best[k, 0]), int(best[k, 1]))
    mc, se = collision_probability_mc(_slice_state(state, k), formation, sigma, n_samples=n_samples, seed=seed)
    return ProbabilityPeakResult(float(sigma), p, float(p[k]), k, t, pk, float(mc[0]), float(se[0]))
