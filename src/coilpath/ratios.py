"""The speed-ratio envelope of a chain: its largest ``v_k / v_lead`` at each lead position, and where.

The peak searches of the turn (:mod:`coilpath.turn.traversal`) scan this envelope over
tens of thousands of lead positions; for a large formation each position needs
thousands of handles. :func:`speed_envelope` takes the maximum as the chain is placed,
in compiled code on all cores (:mod:`coilpath._chain_kernel`), without storing the
chain; for a small formation (:func:`coilpath.kinematics.vectorised_formation`: its
command then never imports numba), without numba, or on a path the kernel does not
cover, it places the fronts of the chain with the numpy solver (:func:`front_ratios`; a few
positions of a short chain one by one, that solver's steps in Python floats, bit for bit:
:mod:`coilpath._scalar_follow`) and reduces them. Both form the ratios the same
way (unit tangents, ``r_{k+1} = r_k (T_k·u)/(T_{k+1}·u)``); they agree to rounding
(the compiled path evaluates its sines and cosines with the C library, numpy with its
own vectorised ones), tested.
"""

from __future__ import annotations

import importlib.util

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._scalar_follow import front_row, orbits, polar_table
from .budget import Cost, require
from .checks import check_array
from .errors import InputError, PlacementError
from .formation import Formation
from .kinematics import (
    PLACEMENT_BYTES_PER_HANDLE_STEP,
    PLACEMENT_SECONDS_PER_HANDLE_STEP,
    check_resolution,
    follow_handles,
    format_count,
    place_chain,
)
from .lazy import lazy_module
from .paths import CompositePath, polar_frame, polar_speed, polar_step_back

__all__ = ["ORBITS_AVAILABLE", "SCALAR_POSITIONS", "chain_tail", "chains_ahead", "front_ratios", "speed_envelope"]

# Tests set this to compare the compiled envelope with the placed chain's.
_FORCE_NUMPY = False
#: :func:`front_ratios` places position by position in Python floats (coilpath._scalar_follow) when each
#: handle is followed at no more than this many positions on average: a handle-step costs ~3.5 µs there, the
#: numpy solver's call of one handle at m positions ~100–200 µs + 0.5 µs × m (its overhead; measured on the
#: default S-curve's fronts), so the scalars win below ~30–50 positions a handle.
SCALAR_POSITIONS = 40
# The compiled kernels, imported (with numba, ~0.8 s of a command's start-up) only when they run.
_kernel = lazy_module(f"{__package__}._chain_kernel", {"MAX_BRACKET_STEPS": 1_000_000})  # its bound, without numba
#: :func:`chains_ahead` can run (it exists only compiled): numba is installed (found, not imported).
ORBITS_AVAILABLE = importlib.util.find_spec("numba") is not None


def speed_envelope(
    path: CompositePath,
    formation: Formation,
    s_lead: ArrayLike,
    n_links: ArrayLike | None = None,
    *,
    vectorised: bool | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    """``max_k v_k / v_lead`` over handles ``0 … n_links[t]`` and the first handle attaining it.

    Parameters
    ----------
    path : CompositePath
        The path; the chain trails the lead along decreasing ``s``.
    formation : Formation
    s_lead : array_like, shape (T,)
        Lead arc positions (m).
    n_links : array_like of int, shape (T,), optional
        Links followed at each position, ``0 … N`` (larger counts mean all); default all.
    vectorised : bool, optional
        The numpy solver (True, :func:`front_ratios`) or the compiled one
        (default, where the kernel covers the path; see :func:`~coilpath.kinematics.vectorised_formation`).

    Returns
    -------
    env : ndarray, shape (T,)
        The largest speed ratio (1 when the lead is the fastest).
    handle : ndarray of int, shape (T,)
        The first handle attaining it.

    Raises
    ------
    PlacementError
        As :func:`~coilpath.kinematics.place_chain`, for the first position whose chain cannot be placed.

    Examples
    --------
    Four bodies through the S-curve of pitch 1.7 m: at the lead position of its peak the
    rear handle is the fastest, 7.4 % faster than the lead; 10 m before the turn the lead is:

    >>> from coilpath.turn import s_curve, traversal
    >>> f = Formation.uniform(4, 2.0, 0.3, 0.275)
    >>> paths, _, _ = traversal(s_curve(1.7), f, 5.0)
    >>> env, handle = speed_envelope(paths.path, f, [13.936284, -10.0])
    >>> env.round(6).tolist(), handle.tolist()
    ([1.074291, 1.0], [4, 0])
    """
    if not isinstance(formation, Formation):
        raise InputError("formation", "a Formation", type(formation).__name__)
    s_lead = np.atleast_1d(check_array("s_lead", s_lead, ndim=(0, 1)))
    T, N = s_lead.size, formation.n_bodies
    if n_links is None:
        n = np.full(T, N, dtype=np.int64)
    else:
        n = np.atleast_1d(np.asarray(n_links))
        if n.shape != (T,) or n.dtype.kind not in "iu" or (T and n.min() < 0):
            raise InputError("n_links", f"one link count >= 0 per lead position, shape ({T},)", n_links)
        n = np.minimum(n, N).astype(np.int64)
    if vectorised or _FORCE_NUMPY or not isinstance(path, CompositePath) or not path.table.polar:
        return _placed(path, formation, s_lead, n)
    if not _kernel.AVAILABLE:  # pragma: no cover - numba is a dependency
        return _placed(path, formation, s_lead, n)
    steps = float(n.sum()) + T  # handle-steps placed; nothing but three numbers per position is kept
    what = f"a speed envelope of {format_count(T)} lead positions × up to {format_count(N + 1)} handles"
    require(Cost(bytes=40.0 * T, seconds=PLACEMENT_SECONDS_PER_HANDLE_STEP * steps, what=what, field="s_lead"))
    check_resolution(path, formation)
    if T and not ((s_lead >= path.s_min) & (s_lead <= path.s_max)).all():
        return _placed(path, formation, s_lead, n)  # its error names the position off the path
    seg0, q0 = path.locate(s_lead)
    env, arg, fail, _ = _kernel.envelope_followers(path, seg0, q0, formation.links, n)
    if fail.any():  # the placement's own error, for the first position that fails
        i = int(np.flatnonzero(fail)[0])
        place_chain(path, formation.sub(0, int(fail[i])), s_lead[i : i + 1])
    return env, arg.astype(np.intp)


def _placed(path: CompositePath, formation: Formation, s_lead: np.ndarray, n: np.ndarray):
    """:func:`speed_envelope` from the placed fronts of the chain (numpy, :func:`front_ratios`)."""
    if s_lead.size == 0:
        return np.empty(0), np.empty(0, dtype=np.intp)
    r = front_ratios(path, formation, s_lead, n)
    return r.max(axis=1), r.argmax(axis=1).astype(np.intp)


def front_ratios(
    path: CompositePath, formation: Formation, s_lead: ArrayLike, n_links: ArrayLike
) -> NDArray[np.float64]:
    """Speed ratios ``v_k / v_lead`` of handles ``0 … n_links[t]`` at lead positions ``s_lead``, placed by numpy.

    The fronts of a chain: at each position only the handles up to ``n_links[t]`` are placed
    (the positions are taken in decreasing ``n_links``, so handle ``k`` is solved only where it
    is followed). Each handle and position is placed as :func:`~coilpath.kinematics.place_chain`
    places it with the vectorised solver (:func:`~coilpath.kinematics.follow_handles`), and its ratio
    formed the same way (unit tangents, ``r_{k+1} = r_k (T_k·u)/(T_{k+1}·u)``): the reference of the
    compiled envelope of :func:`speed_envelope`, and its solver for small formations (no numba).
    Where each handle is followed at few positions (:data:`SCALAR_POSITIONS`) the positions are
    placed one by one with that solver's steps in Python floats (bit for bit, faster than its calls'
    overhead on small arrays; :func:`coilpath._scalar_follow.front_row`).

    Parameters
    ----------
    path : CompositePath
    formation : Formation
    s_lead : array_like, shape (T,)
        Lead arc positions (m), on the path.
    n_links : array_like of int, shape (T,)
        Links followed at each position, ``0 … N``.

    Returns
    -------
    ndarray, shape (T, K + 1)
        ``K = max(n_links)``; ``-inf`` for the handles beyond ``n_links[t]``.

    Raises
    ------
    PlacementError
        As :func:`~coilpath.kinematics.place_chain`.

    Examples
    --------
    On a straight line every handle moves at the lead's speed:

    >>> from coilpath.paths import LineSegment
    >>> line = CompositePath([LineSegment((0.0, 0.0), (20.0, 0.0))])
    >>> front_ratios(line, Formation.uniform(3, 2.0, 0.3, 0.2), [10.0, 19.0], [1, 3]).tolist()
    [[1.0, 1.0, -inf, -inf], [1.0, 1.0, 1.0, 1.0]]
    """
    if not isinstance(path, CompositePath):
        raise InputError("path", "a CompositePath", type(path).__name__)
    if not isinstance(formation, Formation):
        raise InputError("formation", "a Formation", type(formation).__name__)
    s_lead = np.atleast_1d(check_array("s_lead", s_lead, ndim=(0, 1)))
    T = s_lead.size
    n = np.atleast_1d(np.asarray(n_links))
    if n.shape != (T,) or n.dtype.kind not in "iu" or (T and n.min() < 0):
        raise InputError("n_links", f"one link count >= 0 per lead position, shape ({T},)", n_links)
    n = np.minimum(n, formation.n_bodies).astype(np.intp)
    K = int(n.max()) if T else 0
    if T == 0:
        return np.full((0, K + 1), -np.inf)
    steps = float(n.sum()) + T
    what = f"placing {format_count(T)} lead positions × up to {format_count(K + 1)} handles"
    # Held at once: the table and its sorted copy, and one handle's placement over the positions.
    held = 16.0 * T * (K + 1) + PLACEMENT_BYTES_PER_HANDLE_STEP * T
    require(Cost(bytes=held, seconds=PLACEMENT_SECONDS_PER_HANDLE_STEP * steps, what=what, field="s_lead"))
    out = np.full((T, K + 1), -np.inf)
    check_resolution(path, formation)
    off = ~((s_lead >= path.s_min) & (s_lead <= path.s_max))
    if off.any():
        i = int(np.flatnonzero(off)[0])
        raise PlacementError(
            f"the lead is off the path at lead s = {s_lead[i]:.6g} m: its arc position {s_lead[i]:.6g} m is outside "
            f"[{path.s_min:.6g}, {path.s_max:.6g}] m"
        )
    order = np.argsort(-n, kind="stable")
    s_sorted, n_sorted = s_lead[order], n[order]
    seg, q = path.locate(s_sorted)
    x, y, dx, dy = path.frame_q(seg, q)
    norm = np.sqrt(dx * dx + dy * dy)
    tx, ty = dx / norm, dy / norm
    ratios = out[order]
    ratios[:, 0] = 1.0
    todo = np.arange(T)
    table = polar_table(path) if steps - T <= SCALAR_POSITIONS * K else None
    if table is not None:  # position by position in Python floats, the numpy solver's steps bit for bit
        links, rest, step = formation.links[:K].tolist(), [], _array_step(path)
        lead = zip(n_sorted.tolist(), seg.tolist(), *(v.tolist() for v in (q, x, y, tx, ty)), strict=True)
        for i, (n_i, *at) in enumerate(lead):
            one = front_row(table, links[:n_i], *at, step)
            if one is None:
                rest.append(i)  # a handle that cannot be placed, or a zero division: numpy (and its error)
            else:
                ratios[i, 1 : n_i + 1] = one[0]
        todo = np.array(rest, dtype=np.intp)
    if todo.size:
        lead = (v[todo] for v in (s_sorted, n_sorted, seg, q, x, y, tx, ty))
        rows = _array_fronts(path, formation.links, *lead)
        ratios[todo, : rows.shape[1]] = rows
    out[order] = ratios
    return out


def chain_tail(path: CompositePath, formation: Formation, s_lead: float) -> tuple[float, float] | None:
    """The last handle's arc position (m) and speed ratio ``v_N / v_lead`` with the lead at ``s_lead``, in scalars.

    :func:`~coilpath.kinematics.place_chain`'s ``s[0, -1]`` and ``speed[0, -1]`` with the numpy
    solver, bit for bit (its steps in Python floats, :mod:`coilpath._scalar_follow`), without
    the arrays of the whole chain. ``None`` where they cannot be taken so (a path of other
    segments, numpy's trigonometry not the C library's) or where ``place_chain`` would raise
    (the lead off the path, a handle that cannot be placed): call it then.

    Parameters
    ----------
    path : CompositePath
    formation : Formation
    s_lead : float
        Lead arc position (m).

    Returns
    -------
    (s_tail, ratio) : tuple of 2 floats, or None

    Examples
    --------
    >>> from coilpath.paths import LineSegment
    >>> line = CompositePath([LineSegment((0.0, 0.0), (20.0, 0.0))])
    >>> chain_tail(line, Formation.uniform(3, 2.0, 0.3, 0.2), 19.0)  # three links of 1.6 m behind 19 m
    (14.2, 1.0)
    """
    table = polar_table(path)
    if table is None or not path.s_min <= s_lead <= path.s_max:
        return None
    try:
        check_resolution(path, formation)
    except PlacementError:
        return None
    seg, q = path.locate(np.array([float(s_lead)]))
    x, y, dx, dy = path.frame_q(seg, q)
    norm = np.sqrt(dx * dx + dy * dy)
    lead = (int(seg[0]), *(float(v[0]) for v in (q, x, y, dx / norm, dy / norm)))
    one = front_row(table, formation.links.tolist(), *lead, _array_step(path))
    if one is None:
        return None
    row, seg_n, q_n = one
    s_tail = float(path.arc_length(np.array([seg_n], dtype=np.intp), np.array([q_n]))[0])
    return s_tail, row[-1] if row else 1.0


def _array_step(path: CompositePath):
    """The numpy solver's step for one handle at one position, as :func:`~coilpath._scalar_follow.front_row`'s
    fallback: ``(seg, q, x, y)``, or None where it fails (the caller then places the position with its error)."""

    def step(seg: int, q: float, x: float, y: float, L: float):
        one = np.array([seg], dtype=np.intp), np.array([q]), np.array([x]), np.array([y])
        try:
            seg1, q1, x1, y1 = next(follow_handles(path, [L], *one, np.full(1, np.nan)))
        except PlacementError:
            return None
        return int(seg1[0]), float(q1[0]), float(x1[0]), float(y1[0])

    return step


def _array_fronts(path, links, s_sorted, n, seg, q, x, y, tx, ty) -> np.ndarray:
    """:func:`front_ratios`' rows at positions sorted by decreasing ``n``, by the numpy solver: ``(T, max n + 1)``."""
    T, K = s_sorted.size, int(n.max())
    # counts[k]: the positions (a prefix of the sorted ones) that follow link k.
    counts = np.searchsorted(-n, -np.arange(1, K + 1), side="right")
    r = np.ones(T)
    ratios = np.full((T, K + 1), -np.inf)
    ratios[:, 0] = 1.0
    rows = follow_handles(path, links[:K], seg, q, x, y, s_sorted, "lead s = {:.6g} m", counts)
    for k, (seg1, q1, x1, y1) in enumerate(rows):
        m = seg1.size
        _, _, dx, dy = path.frame_q(seg1, q1)
        norm = np.sqrt(dx * dx + dy * dy)
        tx1, ty1 = dx / norm, dy / norm
        ux, uy = x[:m] - x1, y[:m] - y1
        with np.errstate(divide="ignore", invalid="ignore"):
            r = r[:m] * ((tx[:m] * ux + ty[:m] * uy) / (tx1 * ux + ty1 * uy))
        ratios[:m, k + 1] = r
        x, y, tx, ty = x1, y1, tx1, ty1
    return ratios


def chains_ahead(
    segment: CompositePath,
    s_handle: ArrayLike,
    link: float,
    lead_link: float,
    n_steps: int,
    *,
    vectorised: bool | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Chains of equal links ahead of a handle on one spiral: where the lead is, and how slow it is.

    A chain whose handle ``m + 1`` is at ``s_handle[i]`` and whose links ahead of it are
    ``link`` long, but for the lead's own ``lead_link``: the lead's arc position and the
    speed ratio of that handle to the lead, for ``m = 0 … n_steps − 1``, by placing
    handles *forward* from ``s_handle`` (one step per ``m``). On an out-spiral, where
    every link is faster at its rear (Vogt), that handle is the fastest of the chain
    ahead of it. Compiled (:data:`ORBITS_AVAILABLE`), or with ``vectorised`` in numpy over the
    starts, one step at a time (the same bracket and safeguarded Newton; equal to rounding), each
    start's steps in Python floats where they are exact (:func:`coilpath._scalar_follow.orbits`, bit
    for bit).

    Parameters
    ----------
    segment : CompositePath
        One polar segment (e.g. a turn path's out-spiral alone).
    s_handle : array_like, shape (M,)
        Arc positions of the handle (m).
    link, lead_link : float
        Link lengths (m), > 0.
    n_steps : int
        Chain lengths ``m + 1 = 1 … n_steps`` handles ahead.
    vectorised : bool, optional
        True: numpy (a small study's choice, :func:`~coilpath.kinematics.vectorised_formation`).

    Returns
    -------
    lead_s, ratio : ndarray, shape (M, n_steps)
        The lead's arc position (m) and ``v_handle / v_lead``; NaN beyond the segment's end.

    Examples
    --------
    On a circle of radius 5 m every handle moves at the lead's speed, and a chord ``c``
    spans ``10·asin(c/10)`` m of arc (3.046927 m for the 3 m lead link, then 2.013579 m more):

    >>> from coilpath.paths import CircularArc
    >>> circle = CompositePath([CircularArc((0.0, 0.0), 5.0, 0.0, 6.0)])
    >>> lead_s, ratio = chains_ahead(circle, [0.0], 2.0, 3.0, 2)
    >>> lead_s.round(6).tolist(), ratio.round(12).tolist()
    ([[3.046927, 5.060506]], [[1.0, 1.0]])
    >>> chains_ahead(circle, [0.0], 2.0, 3.0, 2, vectorised=True)[0].round(6).tolist()
    [[3.046927, 5.060506]]
    """
    if not isinstance(segment, CompositePath) or len(segment.segments) != 1 or not segment.table.polar:
        raise InputError("segment", "a CompositePath of one polar segment", segment)
    if not (ORBITS_AVAILABLE or vectorised):  # pragma: no cover - numba is a dependency
        raise InputError("segment", "a machine with numba (the forward chains are compiled only)", segment)
    s = np.atleast_1d(check_array("s_handle", s_handle, ndim=(0, 1)))
    if s.size and not ((s >= segment.s_min) & (s <= segment.s_max)).all():
        raise InputError("s_handle", f"arc positions on the segment, [{segment.s_min:g}, {segment.s_max:g}] m", s)
    steps = int(n_steps)
    what = f"{format_count(s.size)} chains of {format_count(steps)} handles ahead"
    work = 2.0 * PLACEMENT_SECONDS_PER_HANDLE_STEP * s.size * steps  # two forward steps per handle
    require(Cost(bytes=16.0 * s.size * steps, seconds=work, what=what, field="n_steps"))
    _, q = segment.locate(s)
    if vectorised:
        # Start by start in Python floats (bit for bit, coilpath._scalar_follow), else over the starts in numpy.
        scalar = orbits(segment, q, float(link), float(lead_link), steps, _kernel.MAX_BRACKET_STEPS)
        lead_q, ratio = scalar if scalar is not None else _orbits(segment, q, float(link), float(lead_link), steps)
    else:
        lead_q, ratio = _kernel.orbits_ahead(segment, q, link, lead_link, steps)
    done = np.isfinite(lead_q)
    lead_s = np.full(lead_q.shape, np.nan)
    lead_s[done] = segment.arc_length(np.zeros(int(done.sum()), dtype=np.intp), lead_q[done])
    return lead_s, ratio


def _orbits(segment: CompositePath, q_sigma: np.ndarray, L: float, L_lead: float, n_steps: int):
    """:func:`chains_ahead` in numpy: ``lead_q, factor (M, n_steps)``, NaN where the segment ends first.

    The compiled kernel's steps (``coilpath._chain_kernel``: ``_orbits``), each over every start
    still on the segment at once.
    """
    coef = segment.segments[0].coef
    q_end = float(segment.table.q_end[0])
    tol = 1e-13 * float(segment.table.q_scale)
    M = q_sigma.size
    lead_q = np.full((M, n_steps), np.nan)
    factor = np.full((M, n_steps), np.nan)
    live = np.arange(M)
    q = np.asarray(q_sigma, dtype=float)
    x, y, dx, dy = polar_frame(coef, q)
    norm = np.sqrt(dx * dx + dy * dy)
    tx, ty = dx / norm, dy / norm
    inner = np.ones(M)  # speed of the handle at q_sigma over the first handle's
    # One error state for the whole loop, and slices rather than np.split: a step works on a
    # few elements, so numpy's per-call overhead is most of its time (the same arithmetic).
    with np.errstate(divide="ignore", invalid="ignore"):
        for m in range(n_steps):
            n = live.size
            if n == 0:
                break
            # Both points ahead in one call: the lead a lead link ahead, the next handle a link ahead.
            two = np.concatenate
            both = _ahead(coef, two((q, q)), q_end, two((x, x)), two((y, y)), np.repeat([L_lead, L], n), tol)
            (ok, ok2), (ql, q2), (lx, x2), (ly, y2), (ldx, dx2), (ldy, dy2) = ((v[:n], v[n:]) for v in both)
            norm = np.sqrt(ldx * ldx + ldy * ldy)
            f = inner * _link_ratio(lx, ly, ldx / norm, ldy / norm, x, y, tx, ty)
            lead_q[live[ok], m], factor[live[ok], m] = ql[ok], f[ok]
            keep = ok & ok2  # a start whose chain leaves the segment is done (NaN from here)
            norm = np.sqrt(dx2 * dx2 + dy2 * dy2)
            nx, ny = dx2 / norm, dy2 / norm
            inner = inner * _link_ratio(x2, y2, nx, ny, x, y, tx, ty)
            live, inner = live[keep], inner[keep]
            q, x, y, tx, ty = q2[keep], x2[keep], y2[keep], nx[keep], ny[keep]
    return lead_q, factor


def _link_ratio(ax, ay, tax, tay, bx, by, tbx, tby):
    """Speed of the rear handle ``b`` over the front one ``a`` of a rigid link, ``(T_a·u)/(T_b·u)``."""
    ux, uy = ax - bx, ay - by
    return (tax * ux + tay * uy) / (tbx * ux + tby * uy)


def _ahead(coef, q, q_end, px, py, L, tol):
    """The point ``L`` (per element) of chord ahead of each ``q`` on one polar segment: ``(ok, q', x, y, dx, dy)``.

    Bracketed by the circular-chord step, then steps of ``L/4`` of arc forward (at most
    ``MAX_BRACKET_STEPS``), then the safeguarded Newton of :func:`_chord_newton` from the far end.
    """
    lo, hi = q.copy(), q + polar_step_back(coef, q, L)
    ok = np.ones(q.shape, dtype=bool)
    short = np.ones(q.shape, dtype=bool)  # the chord at hi is still short of L
    for _ in range(_kernel.MAX_BRACKET_STEPS):
        hi = np.where(short, np.minimum(hi, q_end), hi)
        x, y, _, _ = polar_frame(coef, hi)
        short &= np.hypot(x - px, y - py) < L
        ends = short & (hi >= q_end)
        ok &= ~ends
        short &= ~ends
        if not short.any():
            break
        lo = np.where(short, hi, lo)
        hi = np.where(short, hi + 0.25 * L / polar_speed(coef, hi), hi)
    r = _chord_newton(coef, hi, lo, px, py, L, tol)
    x, y, dx, dy = polar_frame(coef, r)
    return ok, r, x, y, dx, dy


def _chord_newton(coef, far, near, px, py, L, tol):
    """Safeguarded Newton on ``|Γ(q) − P| = L`` from ``far`` (chord >= L) with ``near`` (shorter), per element.

    A step that leaves the bracket bisects it; an element that is done keeps its value.
    """
    r, far, near = far.copy(), far.copy(), near.copy()
    finished = np.zeros(r.shape, dtype=bool)
    # Under the caller's np.errstate (_orbits): a 0/0 step is replaced by bisection below.
    for _ in range(100):
        x, y, dx, dy = polar_frame(coef, r)
        ex, ey = x - px, y - py
        d = np.sqrt(ex * ex + ey * ey)
        long = d >= L
        far, near = np.where(long, r, far), np.where(long, near, r)
        lo, hi = np.minimum(far, near), np.maximum(far, near)
        den = ex * dx + ey * dy
        nr = np.where(den != 0.0, r - (d - L) * d / den, 0.5 * (lo + hi))
        nr = np.where((lo <= nr) & (nr <= hi), nr, 0.5 * (lo + hi))
        done = (np.abs(nr - r) <= tol) | (d == L) | (hi - lo <= tol)
        r = np.where(finished, r, nr)
        finished |= done
        if finished.all():
            break
    return r
