"""The minimum-pitch study: the smallest spiral pitch on which the lead reaches the turning circle without contact.

"On the way in" means from the start (the lead at spiral angle ``theta_lead``)
until the lead's radius equals the turning radius; at each pitch the contact scan
of :mod:`coilpath.studies.contact_scan` decides whether two non-neighbour bodies
touch in that window.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..budget import Cost, arguments, require, same_parameters
from ..checks import check_finite, check_int, check_positive, check_range
from ..collision import clearance, pair_separation
from ..errors import CoilpathError, InputError
from ..formation import Formation
from ..kinematics import NUMPY_MIN, format_count, place_chain
from ..paths import check_length, spiral_arc_length
from ..roots import brentq, fminbound
from .contact_scan import LEVELS, MapFn, ScanOutcome, check_scan, chunk_samples, contact_scans, front, scan_cost
from .probability import safety_envelope
from .trajectory import DEFAULT_THETA_LEAD, blame, check_formation, check_theta_lead, default_spiral_path

__all__ = [
    "NUMPY_PITCH_HANDLES",
    "SPLIT_BODIES",
    "WAY_IN_SECONDS_PER_HANDLE_SAMPLE",
    "MinPitchResult",
    "min_pitch",
    "min_pitch_cost",
    "min_pitch_in_numpy",
    "start_compiled",
    "time_to_radius",
]

_PITCH_BISECT = 4e-3  # m: bracket width where min_pitch switches from bisection to root finding
_MIN_TOL = 1e-12  # m: smallest pitch bracket of min_pitch
_MAX_SCAN = 100_000  # most scan pitches of min_pitch
#: Bodies from which a way in of equal followers is scanned as its lead's front and a short end
#: window of the lengthened chain (see ``_split_scans``); shorter chains: the full scan.
SPLIT_BODIES = 2_000
#: Formations of up to this many handles whose way in has at least NUMPY_MIN level-0 samples are scanned in numpy
#: (the study never starts numba). Vectorised over the samples, the numpy scans take about the compiled kernel's
#: time on one thread: the default min_pitch (224 handles, ~300 samples) 1.00 s against 1.06 s, 512 handles
#: 2.6 s against 2.0 s, besides numba's start (0.55 s); the command `coilpath min-pitch` 1.48 s against 1.83 s
#: (its kernels on 2 threads). Past ~300 handles the compiled kernels on 2 cores win; fewer samples mean more
#: numpy calls per sample (docs/performance.md, "The run on two cores").
NUMPY_PITCH_HANDLES = 256
#: Time of the way-in scans of min_pitch per handle and level-0 sample (s; 1 s steps, no
#: verification): 1.7 µs measured on the default min_pitch (about 14 scans of 300 samples ×
#: 224 handles), rounded up.
WAY_IN_SECONDS_PER_HANDLE_SAMPLE = 2.5e-6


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
        infeasible. A chain scanned split (>= :data:`SPLIT_BODIES` equal followers) takes the
        minimum over both scans' samples (its followers' states at other instants than the full scan's).
    scan_feasible : ndarray of bool
    contact_time_s : float or None
        First contact time just below ``pitch_m`` (at ``infeasible_pitch_m``).
    contact_bodies : tuple of int or None
    scan_horizon_m : ndarray
        The horizon of each scan pitch's margin (m, about 0.05 by default): a margin equal to
        it means "at least this much".
    probe_pitch_m, probe_margin_m : ndarray
        Every pitch the search tested (the grid, then the bisection and root steps), in
        order, and its margin (m, as ``scan_margin_m``).

    See Also
    --------
    min_pitch : computes it.
    """

    pitch_m: float
    turn_radius_m: float
    infeasible_pitch_m: float
    scan_pitch_m: np.ndarray = field(repr=False)
    scan_margin_m: np.ndarray = field(repr=False)
    scan_feasible: np.ndarray = field(repr=False)
    contact_time_s: float | None = None
    contact_bodies: tuple[int, int] | None = None
    scan_horizon_m: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    probe_pitch_m: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    probe_margin_m: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)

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

    Examples
    --------
    >>> round(time_to_radius(0.55, 32 * math.pi, 4.5), 3)
    326.698
    """
    pitch = check_positive("pitch", pitch, "m")
    theta_lead = check_theta_lead(theta_lead)
    v = check_positive("lead_speed", lead_speed, "m/s")
    b = pitch / (2 * math.pi)
    r_start = b * theta_lead
    radius = check_range("radius", radius, 0.0, r_start, unit=f"m (the lead starts at radius {r_start:g} m)")
    s = float(spiral_arc_length(theta_lead, b)) - float(spiral_arc_length(radius / b, b))
    return max(s, 0.0) / v


def _way_in_scan(formation, pitch, theta_lead, radius, v, dt, r, levels=LEVELS, vectorised=None) -> dict:
    """The arguments of the contact scan of the way in at one pitch (see :func:`_way_in`)."""
    path = default_spiral_path(formation, pitch, theta_lead)
    t_r = time_to_radius(pitch, theta_lead, radius, v)
    return dict(
        path=path, formation=formation, lead_speed=v, t_start=0.0, t_end=t_r, dt_scan=dt, rate=r, levels=levels,
        verify=False, vectorised=vectorised,
    )  # fmt: skip


def _splits(formation) -> bool:
    """A chain the way in is scanned split for: >= :data:`SPLIT_BODIES` bodies, its followers all equal."""
    runs = formation.runs
    return formation.n_bodies >= SPLIT_BODIES and len(runs) - (runs[0][0] == 1) == 1


def _split_cost(full: Cost, formation, window, dt, scans, v, r_start, r) -> Cost:
    """The split scans' cost: per scan the lead's front over the window and the lengthened chain over
    its end window; two full scans' first chunks for contacts at the start (memory: a full chunk)."""
    H = formation.n_handles
    L_f = float(formation.links[-1])
    corner = np.hypot(formation.lengths[:2] - formation.holes[:2], 0.5 * formation.widths[:2])
    Q = float(corner.sum()) + 1.0 + 2.0 * r * v * dt
    pitch = 2 * math.pi * r_start / DEFAULT_THETA_LEAD if r_start > 0 else 1.0
    # The front: an arc over which the radius grows by Q (Q / pitch turns from the start radius out).
    front_n = 2 * math.pi * (r_start + 0.5 * Q) * (Q / max(pitch, 1e-9)) / L_f
    samples = math.ceil(window / dt - 1e-9) + 1.0
    extra = window * v / L_f + 2.0
    end_samples = math.ceil(3.0 * L_f / v / dt) + 1.0
    handle_samples = scans * (front_n * samples + (H + extra) * end_samples) + 2.0 * chunk_samples(H) * H
    return replace(
        full,
        seconds=WAY_IN_SECONDS_PER_HANDLE_SAMPLE * handle_samples,
        what=f"{format_count(scans)} split contact scan(s): ~{format_count(front_n)} front handles × "
        f"{format_count(samples)} samples, {H:,} handles × {format_count(end_samples)}",
    )


def _split_scans(formation, pitch, theta_lead, radius, v, dt, r, t_end=None) -> list[dict] | None:
    """The way in at one pitch as two small scans whose clearance covers every pair's, or None.

    For a long chain (>= :data:`SPLIT_BODIES` bodies) whose followers are all equal, on the
    spiral (its radius falls monotonically along ``s``):

    * a pair ``(i, j)`` with ``i >= 1`` is a function of where handle ``i`` is (the handles
      behind it follow on the fixed path, links equal): its states over the way in are those
      of the chain lengthened by ``E`` bodies over a short end window ``[t_r − τ, t_r]`` in
      which every handle passes the place of the one behind it, and whose last handle at
      ``t_r`` is behind the original last handle at 0 (both checked on placed chains);
    * a pair ``(0, j)`` is further than the clearance budget apart once handle ``j + 1`` is
      an arc ``A`` behind the lead (arcs exceed chords) with ``r(s₀ − A) − r(s₀) >= Q``,
      ``Q`` the farthest corners from the handles plus a metre (the radius only grows
      outwards): the front of ``J`` bodies over the whole window holds all of them.

    The extra bodies only add pairs, so no contact in both scans proves none in the chain's;
    a contact in either sends the caller to the full scan (for the first contact in time).
    ``t_end`` (s, default: the lead at ``radius``) ends the window (the end window's scan then
    covers the followers' pairs up to then).
    """
    if not _splits(formation):
        return None
    runs = formation.runs
    tail = runs[1:] if runs[0][0] == 1 else ((runs[0][0] - 1, *runs[0][1:]),)
    t_r = time_to_radius(pitch, theta_lead, radius, v) if t_end is None else t_end
    path = default_spiral_path(formation, pitch, theta_lead)
    links = formation.links
    L_f = float(links[-1])
    ends = place_chain(path, formation, np.array([0.0, v * t_r]), lead_speed=v)
    # Extra bodies: handle N travels s_N(t_r) − s_N(0); each extra handle steps back at least one link.
    n_extra = math.ceil((ends.s[1, -1] - ends.s[0, -1]) / L_f) + 2
    tau = math.ceil(3.0 * L_f / v / dt) * dt  # whole level-0 steps: the same horizon as the full window's
    for _ in range(6):  # bounded: each try doubles the window and adds bodies
        longer = Formation.from_runs([(1, *runs[0][1:]), (tail[0][0] + n_extra, *tail[0][1:])])
        lpath = default_spiral_path(longer, pitch, theta_lead)
        t0 = max(0.0, t_r - tau)
        lst = place_chain(lpath, longer, np.array([v * t0, v * t_r]), lead_speed=v)
        swept = bool(np.all(lst.s[0, 1:-1] <= lst.s[1, 2:]))  # each handle reaches where the next one ends
        behind = bool(lst.s[1, -1] <= ends.s[0, -1])
        if swept and behind:
            break
        tau, n_extra = 2.0 * tau, 2 * n_extra
    else:
        return None
    # The lead's pairs: the front whose handles are within an arc A of the lead, over the whole window.
    corner = np.hypot(formation.lengths - formation.holes, 0.5 * formation.widths)
    # A metre beyond the farthest corners, and twice the zoom's budget: such pairs are never flagged.
    Q = float(corner[0] + corner[1:].max()) + 1.0 + 2.0 * r * v * dt
    s0 = v * np.linspace(0.0, t_r, max(2, math.ceil(t_r / dt) + 1))
    r0 = np.hypot(*path.point(s0).T)
    arc = np.concatenate(([0.0], np.cumsum(links)))  # arc >= chord: handle k is at least arc[k] behind

    def far(k: int) -> bool:  # every body from k on is beyond Q of the lead at every sample
        sk = s0 - arc[k + 1]
        return bool(sk.min() >= path.s_min and np.all(np.hypot(*path.point(sk).T) - r0 >= Q))

    # far(k) only turns true as k grows (the arc behind, hence the radius, grows): bisect for the first.
    lo_k, hi_k = 2, formation.n_bodies // 2  # a front of most of the chain would save nothing
    if not far(hi_k):
        return None
    while hi_k - lo_k > 1:
        mid = (lo_k + hi_k) // 2
        lo_k, hi_k = (lo_k, mid) if far(mid) else (mid, hi_k)
    J = lo_k if far(lo_k) else hi_k
    lead_pairs = _way_in_scan(front(formation, J + 1), pitch, theta_lead, radius, v, dt, r)
    end = {**_way_in_scan(longer, pitch, theta_lead, radius, v, dt, r), "t_start": t0, "t_end": t_r}
    return [lead_pairs, end]


def _contact_at_start(formation, path, v, lead):
    """``(False, margin, outcome)`` of a way in whose lead front touches at ``t = 0``: the whole chain then.

    What the full scan finds when its first sample is in contact: that time and the pair of
    the chain's smallest clearance then; the margin is also the front's smallest over its samples.
    """
    st = place_chain(path, formation, np.array([0.0]), lead_speed=v, t=np.array([0.0]))
    cl = clearance(st, formation, horizon=lead.clearance.horizon)
    pair = (int(cl.pair[0, 0]), int(cl.pair[0, 1]))
    out = ScanOutcome(0.0, pair, lead.t_grid, lead.clearance, False, st.at(0))
    return False, min(float(lead.clearance.value.min()), float(cl.value[0])), out


def _way_in(formation, pitches, theta_lead, radius, v, dt, r, map_fn=None, vectorised=None):
    """Contact scans of the way in at each pitch: ``[(feasible, margin, outcome), ...]``.

    ``margin`` is the minimum level-0 clearance (m), saturated at the scan horizon. A long
    chain of equal followers is first scanned split (``_split_scans``: its lead's front and a
    short end window of the lengthened chain); a pitch with a contact there, or one that
    cannot be split, gets the full scan, which finds the first contact in time.
    With ``map_fn`` the chunks of all the pitches' scans are tasks at once; ``vectorised``: the
    full scans' solver (True: numpy; None: each placement by its size).
    """
    split = [_split_scans(formation, p, theta_lead, radius, v, dt, r) for p in pitches]
    flat = [kw for parts in split if parts is not None for kw in parts]
    outs = iter(contact_scans(flat, map_fn))
    res: list = [None] * len(pitches)
    lead_hits = []  # (k, the lead front's outcome): a real contact; the first one if the followers' are clear
    for k, parts in enumerate(split):
        if parts is None:
            continue
        lead, end = next(outs), next(outs)
        if lead.time_s is None and end.time_s is None:  # no contact in either: none in the chain
            h = lead.clearance.horizon
            m = float(end.clearance.value.min())
            res[k] = (True, min(float(lead.clearance.value.min()), m if m < end.clearance.horizon else h), lead)
        elif lead.time_s is not None and lead.time_s > 0.0:
            lead_hits.append((k, lead))
        elif lead.time_s is not None:  # in contact at the start: the chain's deepest pair then is the first contact
            res[k] = _contact_at_start(formation, default_spiral_path(formation, pitches[k], theta_lead), v, lead)
    # The followers' pairs up to the lead's contact: clear there, the lead's contact is the first one.
    ends = [
        (k, _split_scans(formation, pitches[k], theta_lead, radius, v, dt, r, t_end=o.time_s)) for k, o in lead_hits
    ]
    ends = [(k, parts[1]) for k, parts in ends if parts is not None]
    lead_of = dict(lead_hits)
    for (k, _), out in zip(ends, contact_scans([kw for _, kw in ends], map_fn), strict=True):
        if out.time_s is None:
            res[k] = (False, float(lead_of[k].clearance.value.min()), lead_of[k])
    full = [k for k in range(len(pitches)) if res[k] is None]
    scans = [_way_in_scan(formation, pitches[k], theta_lead, radius, v, dt, r, vectorised=vectorised) for k in full]
    for k, out in zip(full, contact_scans(scans, map_fn), strict=True):
        res[k] = (out.time_s is None, float(out.clearance.value.min()), out)
    return res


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
    vectorised: bool | None = None  # the scans' solver: True numpy (NUMPY_PITCH_HANDLES), None by size


def _min_pitch_plan(
    formation,
    turn_radius,
    pitch_lo,
    pitch_hi,
    n_scan,
    tol,
    lead_speed,
    theta_lead,
    dt_scan,
    rate,
    margin=0.0,
    map_fn=None,
):
    formation = safety_envelope(check_formation(formation), margin)  # margin 0: the formation itself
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
    v, dt, r = check_scan(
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
    field = blame(
        formation=H / 224.0,
        n_scan=n_scan / 6.0,
        tol=fallback / 12.0,
        **{"dt_scan" if dt_scan is not None else ("pitch_hi" if hi > 0.55 else "theta_lead"): window / dt / 300.0},
    )
    cost = scan_cost(H, window, dt, scans, field, WAY_IN_SECONDS_PER_HANDLE_SAMPLE)
    if _splits(formation):  # the split scans (see _split_scans): the lead's front and a short end window
        cost = _split_cost(cost, formation, window, dt, scans, v, hi * theta_lead / (2 * math.pi), r)
    small = H <= NUMPY_PITCH_HANDLES and window / dt + 1.0 >= NUMPY_MIN and not _splits(formation)
    return _PitchPlan(formation, R, lo, hi, n_scan, tol, v, dt, r, theta_lead, cost, True if small else None)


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
    margin: float = 0.0,
    map_fn: MapFn | None = None,
) -> MinPitchResult:
    """Smallest spiral pitch for which the lead reaches the turning circle without contact.

    "On the way in" means: from the start (the lead at spiral angle ``theta_lead``,
    16 turns out by default) until the lead's radius equals ``turn_radius``, both
    ends included; no two non-neighbour bodies may touch at any time in between
    (the contact scan of :mod:`coilpath.studies.contact_scan` on that window).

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
    lead_speed, theta_lead, dt_scan, rate, margin
        As in :func:`coilpath.studies.first_contact.first_contact` (``margin``: the way in
        keeps every clearance above it, m, >= 0).
    map_fn : callable, optional
        ``map_fn(fn, chunks)`` in order (e.g. a :class:`coilpath.parallel.DaskPool`): the chunks
        of samples of every scan as tasks (the ``n_scan`` grid's all at once), with the same
        result (:func:`~coilpath.studies.contact_scan.contact_scans`).

    Returns
    -------
    MinPitchResult

    Raises
    ------
    InputError
        On a bad radius or an empty range.
    CoilpathError
        If no scanned pitch in the range is feasible.

    Examples
    --------
    A coarse search (3 scan pitches, to 1 mm) around the default answer, 0.450337 m, with
    the front of the echelon only (the lead and 40 bodies: the contact just below the
    minimum pitch is the lead against body 19, so they decide it alone):

    >>> front = Formation.from_runs([(1, 3.41, 0.30, 0.275), (40, 2.20, 0.30, 0.275)])
    >>> mp = min_pitch(front, pitch_lo=0.44, pitch_hi=0.46, n_scan=3, tol=1e-3)
    >>> mp.infeasible_pitch_m < 0.450337 <= mp.pitch_m, mp.pitch_m - mp.infeasible_pitch_m <= 1e-3, mp.contact_bodies
    (True, True, (0, 19))
    """
    plan = _min_pitch_plan(
        formation, turn_radius, pitch_lo, pitch_hi, n_scan, tol, lead_speed, theta_lead, dt_scan, rate, margin
    )
    require(plan.cost)
    formation, R, lo, hi, n_scan, tol = plan.formation, plan.R, plan.lo, plan.hi, plan.n_scan, plan.tol
    v, dt, r, theta_lead = plan.v, plan.dt, plan.rate, plan.theta_lead
    probes: list[tuple[float, float, float]] = []  # (pitch, margin, horizon) of every scan, for the figure

    def way_in(p: float):
        return probe_all([p])[0]

    def probe_all(ps):
        res = _way_in(formation, ps, theta_lead, R, v, dt, r, map_fn=map_fn, vectorised=plan.vectorised)
        probes.extend((p, m, out.clearance.horizon) for p, (_, m, out) in zip(ps, res, strict=True))
        return res

    def result(pitch: float, infeasible: float, out_a) -> MinPitchResult:
        pr = np.array(probes)
        return MinPitchResult(
            pitch, R, infeasible, grid, margin, feas, out_a.time_s, out_a.pair,
            scan_horizon_m=pr[: grid.size, 2], probe_pitch_m=pr[:, 0], probe_margin_m=pr[:, 1],
        )  # fmt: skip

    grid = np.linspace(lo, hi, int(n_scan))
    feas = np.zeros(grid.size, dtype=bool)
    margin = np.zeros(grid.size)
    # The grid's scans are independent: with map_fn all their chunks are tasks at once.
    outs = []
    for k, (ok, m, out) in enumerate(probe_all([float(p) for p in grid])):
        feas[k], margin[k] = ok, m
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
        ok, _, out = way_in(mid)
        if ok:
            b = mid
        else:
            a, out_a = mid, out
    # ... then follow the contact found at the infeasible end: its depth is smooth in pitch.
    for _ in range(20):
        # Depth of the contact found at a, as a smooth function of pitch: the minimum
        # over a window around that contact of the contacting pair's separation.
        d = _dip_depth(formation, theta_lead, R, v, out_a.pair, out_a.time_s, vectorised=plan.vectorised)
        da, db = d(a), d(b)
        if not (da <= 0.0 < db):
            break
        root = brentq(d, a, b, xtol=1e-3 * tol, rtol=4 * np.finfo(float).eps)  # scipy's, without its import
        hi_p = min(b, root + 0.5 * tol)
        ok_hi, _, out_hi = way_in(hi_p)
        if ok_hi:
            lo_p = max(a, root - 0.5 * tol)
            if d(lo_p) > 0.0:
                break
            return result(float(root), float(lo_p), out_a)
        # Another contact just above the root: it becomes the new lower end.
        a, out_a = hi_p, out_hi
    # Fallback: plain bisection with the full contact scan on the bracket.
    while b - a > tol:
        mid = 0.5 * (a + b)
        if not a < mid < b:  # the bracket is down to adjacent floats
            break
        ok, _, out = way_in(mid)
        if ok:
            b = mid
        else:
            a, out_a = mid, out
    return result(float(b), float(a), out_a)


def start_compiled() -> bool:
    """Start numba's compiled placement in this process: its CPU target and the cached serial kernel.

    A run calls it before it forks the copy that computes the minimum pitch (the contact scans
    place their short chains compiled): the copy inherits the started target, and this
    process's own compiled stages after the fork (the maximum lead speed) find it started, so
    the ~0.9 s of CPU of numba's start (its import, its registries and BLAS check, the kernel's
    load from the cache) is paid once, not in both processes. The kernel run is the serial one
    (two bodies at one instant): numba's threading layer does not start, so a child forked
    after it may still run the parallel kernels (:func:`coilpath.forked.may_fork_compiled`).

    Returns
    -------
    bool
        Whether numba is loaded (False where it is not installed: nothing to start).

    Examples
    --------
    >>> from coilpath.forked import may_fork_compiled
    >>> before = may_fork_compiled()
    >>> start_compiled(), may_fork_compiled() == before
    (True, True)
    """
    import sys

    two = Formation.uniform(2, 2.0, 0.3, 0.2)
    place_chain(default_spiral_path(two), two, [0.0], vectorised=False)  # one instant: the serial kernel
    return "numba" in sys.modules


@same_parameters(min_pitch)
def min_pitch_cost(*args, **kwargs) -> Cost:
    """What :func:`min_pitch` with the same arguments would cost, without doing it.

    The same parameters, validation and errors as :func:`min_pitch`. The estimate
    counts the contact scans of the way in (the ``n_scan`` grid, the bisection down
    to 4 mm, a few root-finding steps and the fallback bisection down to ``tol``),
    each over the longest way in (at ``pitch_hi``) at
    :data:`WAY_IN_SECONDS_PER_HANDLE_SAMPLE`.

    Examples
    --------
    >>> c = min_pitch_cost()
    >>> round(c.seconds, 2), c.field
    (3.67, 'theta_lead')
    >>> min_pitch_cost(n_scan=5000).field
    'n_scan'
    """
    return _min_pitch_plan(**arguments(min_pitch, args, kwargs)).cost


@same_parameters(min_pitch)
def min_pitch_in_numpy(*args, **kwargs) -> bool:
    """Whether :func:`min_pitch` with the same arguments scans in numpy (and so never starts numba).

    Up to :data:`NUMPY_PITCH_HANDLES` handles, with a way in of at least ``NUMPY_MIN`` level-0
    samples and not scanned split; the same validation (and errors) as :func:`min_pitch`.

    Examples
    --------
    >>> min_pitch_in_numpy(), min_pitch_in_numpy(Formation.uniform(300, 2.2, 0.3, 0.275))
    (True, False)
    """
    return _min_pitch_plan(**arguments(min_pitch, args, kwargs)).vectorised is True


def _dip_depth(formation, theta_lead, R, v, pair, t_contact, window=(3.0, 3.0), vectorised=None):
    """``d(p)``: minimum of pair ``(i, j)``'s separation over lead travel around ``t_contact`` at pitch p."""
    i, j = pair
    f = front(formation, max(i, j) + 1)
    ii, jj = np.array([i]), np.array([j])

    def d(p: float) -> float:
        path = default_spiral_path(f, p, theta_lead)
        t_r = time_to_radius(p, theta_lead, R, v)
        lo_t = max(0.0, t_contact - window[0] / v)
        hi_t = min(t_r, t_contact + window[1] / v)
        if hi_t <= lo_t:
            return math.inf
        ts = np.linspace(lo_t, hi_t, 61)
        st = place_chain(path, f, v * ts, lead_speed=v, vectorised=vectorised)
        sep = pair_separation(st, f, ii, jj)[:, 0]
        k = int(np.argmin(sep))

        def h(t: float) -> float:
            s1 = place_chain(path, f, np.array([v * t]), lead_speed=v, vectorised=vectorised)
            return float(pair_separation(s1, f, ii, jj)[0, 0])

        a_t, b_t = ts[max(k - 1, 0)], ts[min(k + 1, ts.size - 1)]
        return float(min(fminbound(h, a_t, b_t, 1e-9)[1], sep[k]))

    return d
