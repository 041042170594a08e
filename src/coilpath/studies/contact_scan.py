"""The contact scan: the earliest time at which non-neighbour bodies touch, in a time window.

Used by :mod:`coilpath.studies.first_contact` (the whole inward spiral) and
:mod:`coilpath.studies.min_pitch` (the way in to the turning circle, at each pitch).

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
   refined with Brent's method (:func:`coilpath.roots.brentq`, scipy's step for step;
   ``xtol`` 1e-10 s) on that pair's
   exact separation; the earliest root wins. A contact window can only be missed
   if its penetration is below ``K·dt_min/2`` (1.25e-5 m with the defaults).
4. Verification: the whole formation at ``t* ± 1e-6 s`` must be clear / in contact.

The default ``rate = 0.1`` is about 3 times the steepest fall of any near-contact
separation in the default run (see docs/validation.md, "The first-contact scan").
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..budget import Cost, require
from ..checks import check_positive, check_range
from ..collision import Clearance, pair_separation, pair_separations
from ..formation import Formation
from ..kinematics import ChainState, check_resolution, follow_handles, format_count, place_chain, placement_cost
from ..paths import CompositePath
from ..roots import RTOL_MIN, brentq

MapFn = Callable[[Callable[[Any], Any], Sequence[Any]], Sequence[Any]]

__all__ = [
    "CHUNK_HANDLE_SAMPLES",
    "CONTACT_BYTES_PER_HANDLE_SAMPLE",
    "CONTACT_SECONDS_PER_HANDLE_SAMPLE",
    "DS_SCAN",
    "LEVELS",
    "ScanOutcome",
    "check_scan",
    "chunk_samples",
    "contact_scan",
    "contact_scans",
    "front",
    "positions",
    "scan_cost",
]

#: Default level-0 step of the scan (m of lead travel between samples).
DS_SCAN = 2.0
#: Zoom levels of the scan.
LEVELS = 4
_RATE = 0.1  # m of separation per m of lead travel
_ZOOM = 10
_VERIFY_DT = 1e-6
_RATE_MAX = 100.0  # m per m: no separation falls faster than a few times the lead speed
_CHUNK = 512  # level-0 samples placed at once by the contact scan
_MIN_CHUNK = 16  # fewest level-0 samples of a chunk
#: Most handle-samples of one chunk of a scan: 512 samples up to 1,024 handles (the
#: default run's chunks are unchanged), fewer beyond, so memory stays bounded and an early
#: contact stops the scan after a small chunk.
CHUNK_HANDLE_SAMPLES = 1 << 19

#: Time of the contact scan per handle and level-0 sample (s), zoom, refinement and
#: verification included: first_contact measured on the 2-core Xeon of docs/performance.md
#: at 1.5–2.1 µs (the default run, 220 samples × 224 handles; 1,002 handles; dt_scan = 0.2 s),
#: rounded up.
CONTACT_SECONDS_PER_HANDLE_SAMPLE = 3e-6
#: Peak memory of the contact scan per handle and level-0 sample of one chunk (bytes):
#: placement (176 B) plus the broad phase and pair separations, measured with
#: tracemalloc on the same runs and min_pitch (≤ 850 B), rounded up; one chunk is held
#: (:func:`chunk_samples`, at most 513 samples).
CONTACT_BYTES_PER_HANDLE_SAMPLE = 1000.0


def scan_cost(
    n_handles: int, window: float, dt: float, scans: float, field: str, rate: float = CONTACT_SECONDS_PER_HANDLE_SAMPLE
) -> Cost:
    """Cost of ``scans`` contact scans over ``window`` seconds at level-0 step ``dt``, ``rate`` s per handle-sample.

    Parameters
    ----------
    n_handles : int
    window, dt : float
        Scanned time window and level-0 step (s).
    scans : float
        How many scans of that window.
    field : str
        The parameter the cost names.
    rate : float, default :data:`CONTACT_SECONDS_PER_HANDLE_SAMPLE`
        Measured throughput (s per handle and level-0 sample).

    Returns
    -------
    Cost
        Memory of one chunk of samples (:func:`chunk_samples` + 1), time of every sample of every scan.

    Examples
    --------
    >>> c = scan_cost(224, 440.0, 2.0, 1.0, "t_max")
    >>> round(c.seconds, 4), c.bytes, c.field
    (0.1485, 49504000.0, 't_max')
    """
    with np.errstate(over="ignore", invalid="ignore"):
        samples = float(np.ceil(window / dt - 1e-9)) + 1.0
    H = float(n_handles)
    return Cost(
        bytes=CONTACT_BYTES_PER_HANDLE_SAMPLE * min(samples, chunk_samples(n_handles) + 1.0) * H,
        seconds=rate * samples * H * scans,
        what=f"{format_count(scans)} contact scan(s) of {format_count(samples)} samples × {n_handles:,} handles",
        field=field,
    )


def front(formation: Formation, n_bodies: int) -> Formation:
    """The first ``n_bodies`` bodies of ``formation`` (at least one, at most all).

    A body's position depends only on the handles in front of it, so the scan places
    only the front of the formation that the pairs it follows need.

    Examples
    --------
    >>> front(Formation.uniform(5, 2.0, 0.3, 0.2), 3).n_bodies, front(Formation.uniform(5, 2.0, 0.3, 0.2), 9).n_bodies
    (3, 5)
    """
    n = max(1, min(formation.n_bodies, int(n_bodies)))
    return formation if n == formation.n_bodies else formation.sub(0, n)


@dataclass(frozen=True)
class ScanOutcome:
    """What :func:`contact_scan` found.

    Attributes
    ----------
    time_s : float or None
        Earliest contact time (s); ``None`` when nothing touches in the window.
    pair : tuple of int or None
        The two bodies that touch then.
    t_grid : ndarray
        Level-0 times (s).
    clearance : Clearance
        Level-0 clearance (saturated at the scan horizon).
    verified : bool
        The whole formation is clear just before and in contact just after ``time_s``.
    state : ChainState or None
        The whole formation at the contact time.
    """

    time_s: float | None
    pair: tuple[int, int] | None
    t_grid: np.ndarray
    clearance: Clearance
    verified: bool
    state: ChainState | None


def contact_scan(
    path: CompositePath,
    formation: Formation,
    lead_speed: float,
    t_start: float,
    t_end: float,
    *,
    dt_scan: float,
    rate: float,
    zoom: int = _ZOOM,
    levels: int = LEVELS,
    chunk: int = _CHUNK,
    verify: bool = True,
    map_fn: MapFn | None = None,
    vectorised: bool | None = None,
) -> ScanOutcome:
    """Earliest contact in ``[t_start, t_end]`` with the lead at constant speed; see the module docstring.

    No argument checks: the studies validate (see :func:`check_scan`) and size the scan first.

    Parameters
    ----------
    path : CompositePath
        The lead is at ``s = lead_speed·t``.
    formation : Formation
    lead_speed : float
        m/s.
    t_start, t_end : float
        The window (s).
    dt_scan : float
        Level-0 step (s).
    rate : float
        Bound on how fast a separation falls (m per m of lead travel).
    zoom, levels : int
        Refinement per level and number of levels (0: level-0 samples only).
    chunk : int
        Level-0 samples placed at once (at most; fewer for a large formation, :func:`chunk_samples`).
    verify : bool
        Check the whole formation at ``t* ± 1e-6 s``.
    map_fn : callable, optional
        ``map_fn(fn, chunks)`` returning ``[fn(c) for c in chunks]`` in order, e.g. a
        :class:`coilpath.parallel.DaskPool`: every chunk of samples is then one task (all
        sent at once, so chunks after the first contact are computed too); the outcome is
        the one of this process, bit for bit. Default: the chunks in turn, here.
    vectorised : bool, optional
        True: every placement and broad phase in numpy (a small scan's choice,
        :func:`~coilpath.kinematics.vectorised_formation`; no numba); default each by its size.

    Returns
    -------
    ScanOutcome

    Examples
    --------
    >>> from coilpath.formation import bench_dragon
    >>> from coilpath.studies.trajectory import default_spiral_path
    >>> f = bench_dragon()
    >>> out = contact_scan(default_spiral_path(f, 0.55), f, 1.0, 400.0, 420.0, dt_scan=2.0, rate=0.1)
    >>> round(out.time_s, 6), out.pair, out.verified
    (412.473838, (0, 8), True)
    """
    t_grid, horizon, tasks = _chunks(
        path, formation, lead_speed, t_start, t_end, dt_scan, rate, zoom, levels, chunk, vectorised
    )
    # In this process the chunks run one by one (builtin map is lazy): the scan stops at the first contact.
    parts = map(_scan_chunk, tasks) if map_fn is None else map_fn(_scan_chunk, tasks)
    return _outcome(path, formation, lead_speed, t_start, t_end, t_grid, horizon, parts, verify, vectorised)


def contact_scans(scans: Sequence[dict], map_fn: MapFn | None = None) -> list[ScanOutcome]:
    """Several contact scans, each ``contact_scan(**kwargs)``; with ``map_fn`` all their chunks in one map.

    Parameters
    ----------
    scans : sequence of dict
        Keyword arguments of :func:`contact_scan` (without ``map_fn``), one scan each.
    map_fn : callable, optional
        As in :func:`contact_scan`: every chunk of every scan is one task, sent together (e.g.
        the grid of pitches of the minimum-pitch study); the outcomes are those of this process.

    Returns
    -------
    list of ScanOutcome
        In the order of ``scans``.

    Examples
    --------
    >>> from coilpath.formation import bench_dragon
    >>> from coilpath.studies.trajectory import default_spiral_path
    >>> f = bench_dragon()
    >>> kw = dict(formation=f, lead_speed=1.0, t_start=400.0, t_end=420.0, dt_scan=2.0, rate=0.1)
    >>> a, b = contact_scans([{**kw, "path": default_spiral_path(f, p)} for p in (0.55, 0.6)], map_fn=map)
    >>> round(a.time_s, 6), a.pair, b.time_s
    (412.473838, (0, 8), None)
    """
    if map_fn is None:
        return [contact_scan(**kw) for kw in scans]
    plans = []
    for kw in scans:
        kw = {"zoom": _ZOOM, "levels": LEVELS, "chunk": _CHUNK, "verify": True, "vectorised": None, **kw}
        args = [kw[k] for k in ("path", "formation", "lead_speed", "t_start", "t_end", "dt_scan", "rate")]
        plans.append((kw, *_chunks(*args, kw["zoom"], kw["levels"], kw["chunk"], kw["vectorised"])))
    parts = list(map_fn(_scan_chunk, [task for *_, tasks in plans for task in tasks]))
    out, at = [], 0
    for kw, t_grid, horizon, tasks in plans:
        mine, at = parts[at : at + len(tasks)], at + len(tasks)
        out.append(
            _outcome(
                kw["path"], kw["formation"], kw["lead_speed"], kw["t_start"], kw["t_end"], t_grid, horizon, mine,
                kw["verify"], kw["vectorised"],
            )
        )  # fmt: skip
    return out


@dataclass(frozen=True)
class _Chunk:
    """One task of a scan: level 0 and the zoom on the samples ``tc`` (the first chunk: ``first``)."""

    path: CompositePath
    formation: Formation
    v: float
    tc: np.ndarray
    horizon: float
    K: float
    zoom: int
    levels: int
    first: bool
    vectorised: bool | None = None


def chunk_samples(n_handles: int, chunk: int = _CHUNK) -> int:
    """Level-0 samples a scan places at once: ``chunk``, fewer for a large formation (bounded memory).

    At most :data:`CHUNK_HANDLE_SAMPLES` handle-samples (at least 16 samples): 512 for up to
    1,024 handles, 52 for 10,001. A formation in contact early then stops after one small chunk.

    Examples
    --------
    >>> chunk_samples(224), chunk_samples(10_001), chunk_samples(100_001)
    (512, 52, 16)
    """
    return int(min(int(chunk), max(_MIN_CHUNK, CHUNK_HANDLE_SAMPLES // max(1, int(n_handles)))))


def _chunks(path, formation, v, t_start, t_end, dt_scan, rate, zoom, levels, chunk, vec=None):
    """The level-0 grid, the horizon and the chunk tasks of a scan (consecutive chunks share one sample)."""
    K = rate * v
    n = max(1, math.ceil((t_end - t_start) / dt_scan - 1e-9))
    t_grid = np.linspace(t_start, t_end, n + 1)
    dt0 = (t_end - t_start) / n
    horizon = max(0.5 * K * dt0, 1e-3)
    step = chunk_samples(formation.n_handles, chunk)
    tasks, k0 = [], 0
    while True:
        k1 = min(t_grid.size, k0 + step + 1)
        tasks.append(_Chunk(path, formation, v, t_grid[k0:k1], horizon, K, zoom, levels, k0 == 0, vec))
        if k1 >= t_grid.size:
            return t_grid, horizon, tasks
        k0 = k1 - 1


def _scan_chunk(c: _Chunk):
    """Level 0 and the zoom of one chunk: ``(value, pair, found)``; ``found`` is ``(t*, (i, j))`` or None.

    ``value`` and ``pair`` are the chunk's level-0 clearance without its first sample (it is the
    previous chunk's last), except for the first chunk. Each chunk depends on nothing else, so
    the chunks may run anywhere (Dask tasks) with the same result.
    """
    tc, v, vec = c.tc, c.v, c.vectorised
    ps = pair_separations(positions(c.path, c.formation, v, tc, vec), c.formation, c.horizon, vectorised=vec)
    cl = Clearance.from_pairs(tc.size, ps, c.horizon)
    value, pair = (cl.value, cl.pair) if c.first else (cl.value[1:], cl.pair[1:])
    if (c.first and cl.value[0] <= 0.0) or (c.levels == 0 and np.any(cl.value <= 0.0)):
        k = int(np.argmax(cl.value <= 0.0))
        return value, pair, (float(tc[k]), (int(cl.pair[k, 0]), int(cl.pair[k, 1])))
    hit = None if c.levels == 0 else _zoom(c.path, c.formation, v, tc, ps, c.horizon, c.K, c.zoom, c.levels, vec)
    return value, pair, hit


def positions(path: CompositePath, formation: Formation, v: float, t: np.ndarray, vec: bool | None) -> np.ndarray:
    """Handle positions ``(T, H, 2)`` (m) with the lead at ``v·t``: :func:`~coilpath.kinematics.place_chain`'s ``xy``.

    With the numpy solver (``vec`` True) the handles are followed here
    (:func:`~coilpath.kinematics.follow_handles`, place_chain's steps and checks, the same floats) without
    the arc lengths, tangents and speeds the scan never reads (~4 ms of the default run's level 0).

    Examples
    --------
    >>> from coilpath.formation import bench_dragon
    >>> from coilpath.studies.trajectory import default_spiral_path
    >>> f = bench_dragon()
    >>> path, t = default_spiral_path(f, 0.55), np.array([300.0, 400.0])
    >>> np.array_equal(positions(path, f, 1.0, t, True), place_chain(path, f, t, t=t, vectorised=True).xy)
    True
    """
    if vec is not True:
        return place_chain(path, formation, v * t, lead_speed=v, t=t, vectorised=vec).xy
    T, H = t.size, formation.n_handles
    require(placement_cost(T, H, field="s_lead" if T >= H else "formation"))
    check_resolution(path, formation)
    x, y = np.empty((H, T)), np.empty((H, T))
    seg, q = path.locate(v * t)
    x[0], y[0], _, _ = path.frame_q(seg, q)
    for k, (_, _, xk, yk) in enumerate(follow_handles(path, formation.links, seg, q, x[0], y[0], t), start=1):
        x[k], y[k] = xk, yk
    return np.stack((x.T, y.T), axis=-1)


def _outcome(path, formation, v, t_start, t_end, t_grid, horizon, parts, verify, vec=None) -> ScanOutcome:
    """The scan's outcome from its chunks' results in time order: the first chunk with a contact decides."""
    values, pairs, found = [], [], None
    for value, pair, hit in parts:
        values.append(value)
        pairs.append(pair)
        if hit is not None:
            found = hit
            break
    value = np.concatenate(values)
    pair = np.concatenate(pairs)
    clr = Clearance(value, pair, horizon)
    tg = t_grid[: value.size]
    if found is None:
        return ScanOutcome(None, None, tg, clr, True, None)
    t_star, pr = found
    # Verify on the whole formation and keep the state at the contact time. Each time is placed on its own: a
    # placement at one lead position steps in scalars (coilpath._scalar_follow), ~2x faster than the arrays of
    # three, and every position is placed independently of the others, so the floats are those of one call.
    tv = np.array([t_star, max(t_start, t_star - _VERIFY_DT), min(t_end, t_star + _VERIFY_DT)])
    one = [slice(k, k + 1) for k in range(3 if verify else 1)]
    states = [place_chain(path, formation, v * tv[k], lead_speed=v, t=tv[k], vectorised=vec) for k in one]
    ok = True
    if verify:
        xy = np.concatenate([st.xy for st in states])
        cv = Clearance.from_pairs(3, pair_separations(xy, formation, horizon, vectorised=vec), horizon)
        ok = bool((cv.value[1] > 0 or tv[1] == t_start) and cv.value[2] <= 0)
    return ScanOutcome(float(t_star), pr, tg, clr, ok, states[0])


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
    # By pair, then time: each (pair, time) is one record, so the key pid·T + t is unique and a plain
    # argsort (~3x faster than the two-key lexsort) gives lexsort's order; lexsort where it could overflow.
    o = np.argsort(pid * T + t_sm) if float(N) * N * T < 2.0**62 else np.lexsort((t_sm, pid))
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


def _zoom(path, formation, v, tc, ps, horizon, K, zoom, levels, vec=None):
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
        f = front(formation, int(pj_.max()) + 1)
        sep = pair_separation(positions(path, f, v, tu, vec), f, pi_[owner], pj_[owner], inv)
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
        f = front(formation, max(i, j) + 1)
        ii, jj = np.array([i]), np.array([j])

        def g_(t, f=f, ii=ii, jj=jj):
            s = place_chain(path, f, np.array([v * t]), lead_speed=v, vectorised=vec)
            return float(pair_separation(s, f, ii, jj)[0, 0])

        root = brentq(g_, ta, tb, xtol=1e-10, rtol=RTOL_MIN, maxiter=200)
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


def check_scan(lead_speed: float, dt_scan: float | None, rate: float | None) -> tuple[float, float, float]:
    """The scan's lead speed (m/s), level-0 step (s) and rate bound (m per m), checked, defaults filled in.

    Examples
    --------
    >>> check_scan(2.0, None, None)
    (2.0, 1.0, 0.1)
    """
    v = check_positive("lead_speed", lead_speed, "m/s")
    dt = DS_SCAN / v if dt_scan is None else check_positive("dt_scan", dt_scan, "s")
    if rate is None:
        r = _RATE
    else:
        r = check_range("rate", rate, 0.0, _RATE_MAX, lo_open=True, unit="m per m of lead travel")
    return v, dt, r
