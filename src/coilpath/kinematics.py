"""Chain kinematics: where every handle is, and how fast it moves.

The lead handle is placed by its arc-length coordinate ``s0``; handle ``k + 1`` is
the first point *behind* handle ``k`` on the path whose chord distance to it is the
link length ``L_k``. Because a chord is never longer than its arc, that root lies
at least ``L_k`` of arc behind; the solver steps backwards from there until the
chord reaches ``L_k`` and then solves on that bracket (safeguarded Newton), so it
never takes a later root.

Speeds are exact: a rigid link keeps its length, so the velocity components along
the link agree at both ends, ``v_{k+1} = v_k (T_k·u)/(T_{k+1}·u)`` with
``u = (Γ_k − Γ_{k+1}) / L_k`` and unit tangents ``T``. The speed ratio
``r_k = v_k / v_lead`` depends only on the lead's arc position ``s``; its derivative
``r_k' = dr_k/ds`` follows by differentiating that relation exactly
(:func:`speed_ratios`), so a handle's tangential acceleration is ``r_k' v² + r_k a``
and its lateral one ``κ(s_k) (r_k v)²`` for a lead moving at ``v`` with
acceleration ``a`` (:class:`LeadSchedule`, ``simulate(..., schedule=...)``).

Everything is vectorised over time; the only Python loop is over handles.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._scalar_follow import follow_one
from .budget import Cost, require
from .checks import check_array, check_finite, check_positive
from .errors import InputError, PlacementError
from .formation import Formation
from .lazy import lazy_module
from .motion import LeadSchedule, SpeedRatios, ratio_derivatives
from .paths import CompositePath, polar_frame, polar_step_back
from .timegrid import check_count, format_count, time_grid, time_grid_cost, time_grid_size

__all__ = [
    "NUMPY_FORMATION_HANDLES",
    "NUMPY_HANDLE_TIMES",
    "NUMPY_MIN",
    "NUMPY_SECONDS_PER_HANDLE",
    "NUMPY_STUDY_SECONDS",
    "PLACEMENT_BYTES_PER_HANDLE_STEP",
    "PLACEMENT_SECONDS_PER_HANDLE_STEP",
    "RESOLUTION_FRACTION",
    "ChainState",
    "LeadSchedule",
    "SpeedRatios",
    "check_count",
    "check_resolution",
    "follow_handles",
    "format_count",
    "place_chain",
    "placement_cost",
    "simulate",
    "speed_ratios",
    "time_grid",
    "time_grid_cost",
    "time_grid_size",
    "vectorised_formation",
    "vectorised_placement",
]

FloatArray = NDArray[np.float64]

#: Largest float resolution of positions on a path (``path.resolution``), as a fraction
#: of the shortest link, at which a chain is placed (see :func:`check_resolution`).
RESOLUTION_FRACTION = 1e-6
#: Peak memory per handle and lead position of :func:`place_chain` (bytes): 160 B measured
#: with tracemalloc for 301 × 224, 2,000 × 1,001, 200 × 10,001 and 20,000 × 224 (the
#: result itself is 56 B: s, xy, tangent, speed, segment), rounded up.
PLACEMENT_BYTES_PER_HANDLE_STEP = 176.0
#: Time per handle and lead position of :func:`place_chain` with the compiled kernel (s):
#: 420–500 ns measured on the 2-core Xeon of docs/performance.md for the same four sizes
#: (the vectorised fallback is about as fast on the default run), rounded up.
PLACEMENT_SECONDS_PER_HANDLE_STEP = 6e-7

# Arc step (as a fraction of the link) when stepping back to bracket the root.
_STEP_FRACTION = 0.25
_MAX_NEWTON = 100
# Tests set this to compare the vectorised solver with the compiled one.
_FORCE_NUMPY = False
#: >= NUMPY_MIN handles at >= NUMPY_MIN times, up to NUMPY_HANDLE_TIMES, are placed vectorised: numba's import and
#: kernel load cost a command ~0.6 s, the vectorised 301 × 224 ~0.08 s (docs/performance.md). They agree to 1e-11 m.
NUMPY_HANDLE_TIMES = 1 << 17
NUMPY_MIN = 128


#: A study of a formation of up to NUMPY_FORMATION_HANDLES handles whose estimated (compiled) time is at most
#: NUMPY_STUDY_SECONDS places it with the numpy solver throughout (:func:`vectorised_formation`): numba's import and
#: its CPU target's start cost a command ~0.6-0.8 s; the numpy first contact (estimated 0.15 s) and turn table
#: (0.03 s) take about the compiled time, the maximum speed with the figures' profile (estimated 0.56 s) 0.25 s
#: against 0.15 s warm (0.33 s in `coilpath run` with its kernels' load), so a default run starts no numba at all
#: (docs/performance.md, "Start-up" and "The run on two cores").
NUMPY_FORMATION_HANDLES = 512
NUMPY_STUDY_SECONDS = 1.0
#: The numpy solver's time per handle and call beside the per-step time (s): ~100 array operations on the
#: call's times, 0.15–0.35 ms each handle measured for 200-position calls at load 1–3 (docs/performance.md).
NUMPY_SECONDS_PER_HANDLE = 2e-4


def vectorised_placement(n_times: int, n_handles: int) -> bool:
    """Whether :func:`place_chain` of ``n_times`` × ``n_handles`` uses the numpy solver by default.

    >>> vectorised_placement(301, 224), vectorised_placement(3, 224), vectorised_placement(10_000, 224)
    (True, False, False)
    """
    return min(n_times, n_handles) >= NUMPY_MIN and n_times * n_handles <= NUMPY_HANDLE_TIMES


def vectorised_formation(n_handles: int, seconds: float) -> bool | None:
    """The solver of every placement of a study of ``n_handles`` handles estimated at ``seconds``: True (numpy) or None.

    True for up to :data:`NUMPY_FORMATION_HANDLES` handles and :data:`NUMPY_STUDY_SECONDS` of estimated
    work (the study then never imports numba); None (each placement by its size,
    :func:`vectorised_placement`) beyond. A study decides once, from its size, so all its placements
    (and each chunk of it, wherever it runs) take the same solver.

    >>> vectorised_formation(224, 0.56), vectorised_formation(224, 3.0), vectorised_formation(10_001, 0.15)
    (True, None, None)
    """
    return True if n_handles <= NUMPY_FORMATION_HANDLES and seconds <= NUMPY_STUDY_SECONDS else None


_KERNEL_CONSTANTS = {"MAX_BRACKET_STEPS": 1_000_000, "PATH_ENDS": 1, "STALLED": 2, "TOO_MANY_STEPS": 3}
#: :mod:`coilpath._chain_kernel` on first use; its constants (``_KERNEL_CONSTANTS``) without importing numba.
_kernel = lazy_module(f"{__package__}._chain_kernel", _KERNEL_CONSTANTS)


# The hot loop's reductions by argmin/argmax (~0.4 µs on 224 floats against ~1.1 µs for a ufunc reduction's
# set-up): the same value, NaN included (both give the first NaN); for booleans, whether any is true.
def _min(a: np.ndarray):
    return a[a.argmin()]


def _max(a: np.ndarray):
    return a[a.argmax()]


_any = _max


@dataclass(frozen=True)
class ChainState:
    """Positions and speeds of every handle at a batch of instants.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Times (s); NaN when the state was placed by lead arc position only.
    s : ndarray, shape (T, H)
        Arc-length coordinate of every handle (m).
    xy : ndarray, shape (T, H, 2)
        Positions (m).
    tangent : ndarray, shape (T, H, 2)
        Unit path tangents at the handles (direction of travel).
    speed : ndarray, shape (T, H)
        Speeds (m/s) for the lead speed used; ``speed / speed[:, :1]`` is the speed ratio.
    segment : ndarray of int, shape (T, H)
        Index of the path segment each handle is on.
    accel_tangential, accel_lateral : ndarray, shape (T, H), optional
        Exact tangential and lateral (normal, positive to the left) accelerations (m/s²)
        when the lead followed a :class:`LeadSchedule` (``simulate(..., schedule=...)``);
        None otherwise.
    """

    t: FloatArray
    s: FloatArray
    xy: FloatArray
    tangent: FloatArray
    speed: FloatArray
    segment: NDArray[np.intp]
    accel_tangential: FloatArray | None = None
    accel_lateral: FloatArray | None = None

    @property
    def n_times(self) -> int:
        return self.s.shape[0]

    @property
    def n_handles(self) -> int:
        return self.s.shape[1]

    def at(self, k: int | slice) -> ChainState:
        """The state at time index ``k`` (kept as a state of one time), or at the times of a slice.

        Examples
        --------
        >>> from coilpath.formation import Formation
        >>> from coilpath.paths import CompositePath, LineSegment
        >>> path = CompositePath([LineSegment((0.0, 0.0), (10.0, 0.0))])
        >>> st = place_chain(path, Formation.uniform(2, 2.0, 0.3, 0.2), [4.0, 5.0, 6.0])
        >>> st.at(1).xy.round(9).tolist(), st.at(slice(0, 2)).n_times
        ([[[5.0, 0.0], [3.4, 0.0], [1.8, 0.0]]], 2)
        """
        sl = slice(k, k + 1) if isinstance(k, int) else k
        return ChainState(
            t=self.t[sl],
            s=self.s[sl],
            xy=self.xy[sl],
            tangent=self.tangent[sl],
            speed=self.speed[sl],
            segment=self.segment[sl],
            accel_tangential=None if self.accel_tangential is None else self.accel_tangential[sl],
            accel_lateral=None if self.accel_lateral is None else self.accel_lateral[sl],
        )


def placement_cost(n_times: float, n_handles: float, *, field: str = "") -> Cost:
    """Peak memory and time of placing ``n_handles`` handles at ``n_times`` lead positions.

    From the measured constants :data:`PLACEMENT_BYTES_PER_HANDLE_STEP` and
    :data:`PLACEMENT_SECONDS_PER_HANDLE_STEP`; no allocation.

    Parameters
    ----------
    n_times, n_handles : float
        Counts (may be huge or inf: the cost is then over any budget).
    field : str, optional
        The parameter to name; default ``"formation"`` when the handles outnumber
        the times, else ``"t"``.

    Returns
    -------
    Cost

    Examples
    --------
    The default trajectory table, 301 times × 224 handles:

    >>> c = placement_cost(301, 224)
    >>> round(c.seconds, 4), c.bytes, c.field
    (0.0405, 11866624.0, 't')
    """
    n_times, n_handles = check_count("n_times", n_times), check_count("n_handles", n_handles)
    hs = n_times * n_handles
    return Cost(
        bytes=PLACEMENT_BYTES_PER_HANDLE_STEP * hs,
        seconds=PLACEMENT_SECONDS_PER_HANDLE_STEP * hs,
        what=f"placing {format_count(n_times)} times × {format_count(n_handles)} handles",
        field=field or ("formation" if n_handles > n_times else "t"),
    )


def check_resolution(path: CompositePath, formation: Formation) -> None:
    """Raise :class:`PlacementError` if float precision on ``path`` cannot resolve the shortest link.

    Positions on the path are known to ``path.resolution`` (m); the chain is placed
    only where that is at most :data:`RESOLUTION_FRACTION` of the shortest link, so
    a link's length is met to 1e-6 of itself or better. (Far out on a spiral — e.g.
    2·10⁸ turns, or a pitch of 10⁶ m — one unit in the last place of the angle is
    metres of arc, and the follower solve could not move by less.)

    Examples
    --------
    >>> from coilpath.paths import inward_spiral
    >>> f = Formation.uniform(2, 2.0, 0.3, 0.2)
    >>> check_resolution(inward_spiral(0.55, 32 * np.pi, 10.0), f)  # the 16th turn: fine
    >>> check_resolution(inward_spiral(0.55, 2 * np.pi * 2e8, 10.0), f)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    coilpath.errors.PlacementError: positions on this path are resolved only to 42.2 m in floating point, ...
    """
    res, L = path.resolution, formation.shortest_link
    if not res <= RESOLUTION_FRACTION * L:
        raise PlacementError(
            f"positions on this path are resolved only to {res:.3g} m in floating point, more than "
            f"{RESOLUTION_FRACTION:g} of the shortest link ({L:g} m): its coordinates are too large "
            "(start closer to the centre, or use a smaller pitch)"
        )


def _follow(
    path: CompositePath,
    seg: NDArray[np.intp],
    q: FloatArray,
    px: FloatArray,
    py: FloatArray,
    L: float,
    handle: int,
    times: FloatArray,
    where_label: str = "t = {:.6g} s",
) -> tuple[NDArray[np.intp], FloatArray, FloatArray, FloatArray]:
    """Place the handle behind the one at (``seg``, ``q``) = (``px``, ``py``) at chord ``L``.

    Whole-array operations over time only: segments are told apart by per-time
    coefficients, not by grouping. Returns segment indices, native parameters and
    the point coordinates x, y of the new handle, each of shape (T,).
    """
    if q.shape[0] == 1:  # one lead position: the same steps in scalars, bit for bit (coilpath._scalar_follow)
        one = follow_one(path, seg, q, px, py, L, _STEP_FRACTION)
        if one is not None:
            return one
    L2 = L * L
    table = path.table
    q_start, q_end = table.q_start, table.q_end
    # The chord of an arc no longer than L is shorter than L, so every root lies at
    # least L of arc behind. Step back by the arc of a circular chord at the leader's
    # curvature, L(1 + L²κ²/24): it usually lands just past the root, which brackets
    # it; where it falls short, the first Newton step goes on backwards, and its
    # result is kept only within the next L/4 step (see _solve).
    polar = table.polar
    coef = path.coef_at(seg) if polar else None
    back = polar_step_back(coef, q, L) if polar else path.step_back_q(seg, q, L)
    lo = q - back
    if len(q_start) > 1:
        qs = q_start[seg]
        straddles = _min(lo - qs) < 0
    else:
        qs = q_start[0]
        straddles = _min(lo) < qs
    if straddles:  # the step leaves the leader's segment: stop at the joint first
        clamped = lo < qs
        lo = np.where(clamped, qs, lo)
        # A leader exactly on a joint then has lo = q: 0/0 below, redone afterwards.
        with np.errstate(divide="ignore", invalid="ignore"):
            cs, x, X, Y, redo, short_at_lo = _solve(path, coef, seg, q, lo, px, py, L)
    else:
        cs, x, X, Y, redo, short_at_lo = _solve(path, coef, seg, q, lo, px, py, L)
    # Short at the joint: the root lies on an earlier segment.
    straddle = clamped & short_at_lo if straddles and short_at_lo is not None else None
    if straddle is not None and _any(straddle):
        cs = cs.copy()
        i = np.flatnonzero(straddle)
        if np.any(seg[i] == 0):
            j = int(i[seg[i] == 0][0])
            raise PlacementError(
                f"handle {handle + 1} cannot be placed at {where_label.format(times[j])}: the path ends "
                f"less than one link ({L:g} m chord) behind handle {handle}"
            )
        # Continue on the previous segment from the joint with the arc left of the step.
        c_i = seg[i] - 1
        hi_i = q_end[c_i]
        left = np.maximum(back[i] - (q[i] - qs[i] if np.ndim(qs) else q[i] - qs), 0.0) * path.speed_q(seg[i], q[i])
        lo_i = hi_i - np.maximum(left, 1e-3 * L) / path.speed_q(c_i, hi_i)
        c2, x2, X2, Y2, redo2, _ = _solve(path, path.coef_at(c_i) if polar else None, c_i, hi_i, lo_i, px[i], py[i], L)
        cs[i], x[i], X[i], Y[i] = c2, x2, X2, Y2
        if redo is None:
            redo = np.zeros(x.shape, dtype=bool)
        redo[i] = False if redo2 is None else redo2
    if redo is not None and _any(redo):
        # Double joints, stalls and odd shapes: step back in L/4 steps across joints
        # and solve on the bracket with safeguarded Newton, for those times only.
        i = np.flatnonzero(redo)
        cs = cs.copy()
        c_i, lo_i, hi_i = _bracket(path, seg[i], q[i], lo[i], px[i], py[i], L, handle, times[i], where_label)
        x_i = _safe_newton(path, c_i, lo_i, hi_i, px[i], py[i], L2)
        X_i, Y_i, _, _ = path.frame_q(c_i, x_i)
        cs[i], x[i], X[i], Y[i] = c_i, x_i, X_i, Y_i
    return cs, x, X, Y


def _solve(path, coef, cs, hi, lo, px, py, L):
    """Whole-array Newton on the chord ``|Γ(q) − P| − L`` on segments ``cs``, from ``lo``.

    ``hi`` is a point known to be short of the chord (the leader, or a joint).
    Returns ``cs, x, X, Y`` and two masks: ``redo`` where the result is not
    accepted (it left its bracket or the segment, or did not converge; ``None``
    when there is no such time), and ``short`` where ``lo`` itself was short of
    the chord (``None`` when no time was).

    Each time stops iterating at its own first step below the tolerance, so its
    result does not depend on which other times share the batch (chunking a run
    over time gives bit-identical positions). In the usual case every time
    converges at the first step and no subset is ever taken.
    """
    polar = coef is not None
    X, Y, DX, DY = polar_frame(coef, lo) if polar else path.frame_q(cs, lo)
    ex, ey = X - px, Y - py
    d = np.sqrt(ex * ex + ey * ey)
    short = d < L if _min(d) < L else None  # None: no time is short at lo
    lo_b, hi_b = lo, hi
    if short is not None:
        # Where lo was short, Newton goes on backwards. Its root is accepted only inside
        # the first L/4 step back from lo, the bracket the compiled kernel (and
        # _bracket) would search next: further back, the chord need not be monotone
        # (near a spiral's centre) and Newton may have jumped over the first root.
        q_start = path.table.q_start
        qs = q_start[cs] if len(q_start) > 1 else q_start[0]
        reach = np.maximum(lo - (_STEP_FRACTION * L) / np.sqrt(DX * DX + DY * DY), qs)
        lo_b = np.where(short, reach, lo)
        hi_b = np.where(short, lo, hi)
    x = lo - (d - L) * d / (ex * DX + ey * DY)
    tol = 1e-9 * path.q_scale
    # Once some (not all) times have converged, iterate on the others only ("act"),
    # keeping the finished results in full-size outputs.
    act = None
    cs_a, coef_a, px_a, py_a = cs, coef, px, py
    converged = False
    for _ in range(12):
        X, Y, DX, DY = polar_frame(coef_a, x) if polar else path.frame_q(cs_a, x)
        ex, ey = X - px_a, Y - py_a
        d = np.sqrt(ex * ex + ey * ey)
        step = (d - L) * d / (ex * DX + ey * DY)
        x = x - step
        size = np.abs(step)
        # Quadratic convergence: once a step is below 1e-9 the error left is ~1e-17,
        # and the point moves by the same first-order step.
        if _max(size) <= tol:  # every time at once (NaN: no)
            converged = True
            break
        fin = size <= tol  # NaN: not finished
        if _any(fin):
            if act is None:  # the first times to finish: full-size outputs from here on
                act = np.arange(x.shape[0])
                x_out, X_out, Y_out = x.copy(), X - step * DX, Y - step * DY
            else:
                done = act[fin]
                x_out[done], X_out[done], Y_out[done] = x[fin], (X - step * DX)[fin], (Y - step * DY)[fin]
            keep = ~fin
            act, x = act[keep], x[keep]
            X, Y, DX, DY, step = X[keep], Y[keep], DX[keep], DY[keep], step[keep]
            px_a, py_a = px_a[keep], py_a[keep]
            if polar:
                coef_a = tuple(c[keep] if isinstance(c, np.ndarray) else c for c in coef_a)
            else:
                cs_a = cs_a[keep]
    X, Y = X - step * DX, Y - step * DY
    unfinished = None
    if act is not None:
        x_out[act], X_out[act], Y_out[act] = x, X, Y
        x, X, Y = x_out, X_out, Y_out
    if not converged:
        unfinished = np.zeros(x.shape, dtype=bool)
        unfinished[slice(None) if act is None else act] = True
    # Off the bracket, or off the segment (the family extends past its ends). The
    # masks are only built when a scalar test says something is off.
    redo = unfinished
    prod = (x - lo_b) * (hi_b - x)
    if not _min(prod) >= 0:  # also catches NaN
        bad = ~(prod >= 0)
        redo = bad if redo is None else redo | bad
    qs = path.table.q_start
    if len(qs) > 1 or _min(x) < qs[0]:
        off = x < qs[cs]
        redo = off if redo is None else redo | off
    return cs, x, X, Y, redo, short


def _bracket(path, seg, q, lo, px, py, L, handle, times, where_label):
    """Step back from each leader until the chord reaches ``L``; cross joints as needed.

    Returns ``cs, lo, hi`` with ``g(lo) >= 0 > g(hi)`` on segment ``cs``, for every time.
    """
    L2 = L * L
    q_start, q_end = path.table.q_start, path.table.q_end
    cs, hi = seg, q
    pending = None
    for _ in range(_kernel.MAX_BRACKET_STEPS + 1):
        qs = q_start[cs]
        clamped = lo <= qs
        lo = np.where(clamped, qs, lo)
        X, Y, _, _ = path.frame_q(cs, lo)
        ex, ey = X - px, Y - py
        short = ex * ex + ey * ey < L2
        more = short if pending is None else pending & short
        if not more.any():
            return cs, lo, hi
        # Still short: step on along this segment, or cross into the previous one.
        cross = more & clamped
        if cross.any():
            if np.any(cs[cross] == 0):
                i = int(np.flatnonzero(cross & (cs == 0))[0])
                raise PlacementError(_failure(handle + 1, where_label.format(times[i]), L, _kernel.PATH_ENDS))
            cs = np.where(cross, cs - 1, cs)
        hi = np.where(more, np.where(cross, q_end[cs], lo), hi)
        lo = np.where(more, hi - (_STEP_FRACTION * L) / path.speed_q(cs, hi), lo)
        stalled = more & ~(lo < hi)  # a step below the float spacing of q (or NaN)
        if stalled.any():
            i = int(np.flatnonzero(stalled)[0])
            raise PlacementError(_failure(handle + 1, where_label.format(times[i]), L, _kernel.STALLED))
        pending = more
    i = int(np.flatnonzero(pending)[0])
    raise PlacementError(_failure(handle + 1, where_label.format(times[i]), L, _kernel.TOO_MANY_STEPS))


def _safe_newton(path, cs, lo, hi, px, py, L2):
    """Newton on the chord from ``lo``, kept inside the bracket (bisection when a step leaves it)."""
    L = np.sqrt(L2)
    lo, hi = lo.copy(), hi.copy()
    x = lo.copy()
    finished = np.zeros(x.shape, dtype=bool)
    tol = 1e-12 * path.q_scale
    with np.errstate(divide="ignore", invalid="ignore"):
        for _ in range(_MAX_NEWTON):
            X, Y, DX, DY = path.frame_q(cs, x)
            ex, ey = X - px, Y - py
            d = np.sqrt(ex * ex + ey * ey)
            pos = d >= L
            lo = np.where(pos, x, lo)
            hi = np.where(pos, hi, x)
            nx = x - (d - L) * d / (ex * DX + ey * DY)
            bad = ~np.isfinite(nx) | (nx < lo) | (nx > hi)
            nx = np.where(bad, 0.5 * (lo + hi), nx)
            done = (np.abs(nx - x) <= tol) | (d == L) | (hi - lo <= tol)
            # A time that is done keeps its value (so the result does not depend on the batch).
            x = np.where(finished, x, nx)
            finished |= done
            if finished.all():
                break
    return x


def _lead_speed(lead_speed: float | ArrayLike, T: int) -> float | FloatArray:
    """A lead speed (m/s, finite, > 0): a number, or one per time as a (T, 1) column."""
    if np.ndim(lead_speed) == 0:
        return check_positive("lead_speed", lead_speed, "m/s")
    v = check_array("lead_speed", lead_speed, ndim=1)
    if v.shape != (T,):
        raise InputError("lead_speed", f"a number or one speed per lead position, shape ({T},)", f"shape {v.shape}")
    if T and not v.min() > 0:
        raise InputError("lead_speed", "> 0 m/s", float(v.min()))
    return v.reshape(-1, 1)


def _failure(k: int, where: str, L: float, why: int) -> str:
    """Why handle ``k`` could not be placed, in words."""
    head = f"handle {k} cannot be placed at {where}: "
    if why == _kernel.STALLED:
        return (
            head + f"a step back along the path behind handle {k - 1} is below the float resolution of the path "
            f"there (its coordinates are too large for a {L:g} m link)"
        )
    if why == _kernel.TOO_MANY_STEPS:
        return (
            head + f"the chord behind handle {k - 1} stays shorter than the link ({L:g} m) over "
            f"{_kernel.MAX_BRACKET_STEPS:,} steps back (the path coils tighter than the link)"
        )
    return head + f"the path ends less than one link ({L:g} m chord) behind handle {k - 1}"


def place_chain(
    path: CompositePath,
    formation: Formation,
    s_lead: ArrayLike,
    lead_speed: float | ArrayLike = 1.0,
    t: ArrayLike | None = None,
    *,
    vectorised: bool | None = None,
) -> ChainState:
    """Place the whole formation behind the lead at arc positions ``s_lead``.

    Parameters
    ----------
    path : CompositePath
        The path; the formation trails behind the lead along decreasing ``s``.
    formation : Formation
    s_lead : array_like, shape (T,)
        Lead arc-length coordinates (m).
    lead_speed : float or array_like of shape (T,), default 1
        Lead speed (m/s); all speeds scale with it.
    t : array_like, shape (T,), optional
        Times, carried along for error messages and the result.
    vectorised : bool, optional
        The numpy solver (True) or the compiled one; default by size (:func:`vectorised_placement`).

    Returns
    -------
    ChainState

    Raises
    ------
    PathDomainError
        If a lead position lies off the path.
    PlacementError
        If a follower has no point on the path (the path ends behind the lead too soon).

    Examples
    --------
    Two bodies (links 1.6 m) behind a lead at 2 m/s, first on a straight line, then
    half-way round a semicircle of radius 2 m, where the rear handle, still on the
    line, is slower:

    >>> from coilpath.paths import CircularArc, CompositePath, LineSegment
    >>> f = Formation.uniform(2, 2.0, 0.3, 0.2)
    >>> turn = [LineSegment((-10.0, 0.0), (0.0, 0.0)), CircularArc((0.0, 2.0), 2.0, -np.pi / 2, np.pi)]
    >>> st = place_chain(CompositePath(turn, s_start=-10.0), f, [0.0, np.pi], lead_speed=2.0)
    >>> st.xy[1].round(4).tolist(), st.speed.round(4).tolist()
    ([[2.0, 2.0], [1.36, 0.5336], [-0.1484, 0.0]], [[2.0, 2.0, 2.0], [2.0, 2.0, 1.9475]])
    """
    if not isinstance(path, CompositePath):
        raise InputError("path", "a CompositePath", type(path).__name__)
    if not isinstance(formation, Formation):
        raise InputError("formation", "a Formation", type(formation).__name__)
    s_lead = np.atleast_1d(check_array("s_lead", s_lead, ndim=(0, 1)))
    T, H = s_lead.shape[0], formation.n_handles
    if t is None:
        times = np.full(s_lead.shape, np.nan)
    else:
        times = np.atleast_1d(check_array("t", t, ndim=(0, 1)))
        if times.shape != s_lead.shape:
            raise InputError("t", f"one time per lead position, shape ({T},)", f"shape {times.shape}")
    v = _lead_speed(lead_speed, T)
    require(placement_cost(T, H, field="s_lead" if T >= H else "formation"))
    check_resolution(path, formation)
    off = ~((s_lead >= path.s_min) & (s_lead <= path.s_max))
    if off.any():
        i = int(np.flatnonzero(off)[0])
        when = f"t = {times[i]:.6g} s" if t is not None else f"lead s = {s_lead[i]:.6g} m"
        raise PlacementError(
            f"the lead is off the path at {when}: its arc position {s_lead[i]:.6g} m is outside "
            f"[{path.s_min:.6g}, {path.s_max:.6g}] m"
        )
    seg0, q0 = path.locate(s_lead)
    where, label = (times, "t = {:.6g} s") if t is not None else (s_lead, "lead s = {:.6g} m")
    small = vectorised_placement(T, H) if vectorised is None else bool(vectorised)  # before _kernel: imports numba
    if not small and not _FORCE_NUMPY and path.table.polar and _kernel.AVAILABLE:
        # Compiled per-time loop over handles (same algorithm, scalar code).
        seg, q, x, y, fail, why = _kernel.place_followers(path, seg0, q0, formation.links)
        if fail.any():
            i = int(np.flatnonzero(fail)[0])
            k = int(fail[i])
            raise PlacementError(_failure(k, label.format(where[i]), float(formation.links[k - 1]), int(why[i])))
    else:
        # Handle-major storage, so each handle's row is written contiguously.
        seg = np.empty((H, T), dtype=np.intp)
        q = np.empty((H, T))
        x = np.empty((H, T))
        y = np.empty((H, T))
        seg[0], q[0] = seg0, q0
        x[0], y[0], _, _ = path.frame_q(seg0, q0)
        for k, row in enumerate(follow_handles(path, formation.links, seg0, q0, x[0], y[0], where, label)):
            seg[k + 1], q[k + 1], x[k + 1], y[k + 1] = row
    seg, q, x, y = seg.T, q.T, x.T, y.T
    # Arc length, tangents and speeds for all handles at once.
    s = path.arc_length(seg, q)
    _, _, dx, dy = path.frame_q(seg, q)
    norm = np.sqrt(dx * dx + dy * dy)
    tx, ty = dx / norm, dy / norm
    # Along-link velocity components agree: v_{k+1} (T_{k+1}·u) = v_k (T_k·u).
    ux = x[:, :-1] - x[:, 1:]
    uy = y[:, :-1] - y[:, 1:]
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = (tx[:, :-1] * ux + ty[:, :-1] * uy) / (tx[:, 1:] * ux + ty[:, 1:] * uy)
    speed = np.empty((T, H))
    speed[:, 0] = 1.0
    np.cumprod(ratio, axis=1, out=speed[:, 1:])
    try:  # a lead speed near the float range overflows the followers' speeds: bad input, not inf
        with np.errstate(over="raise"):
            speed *= v
    except FloatingPointError:
        raise InputError("lead_speed", "a speed whose agents' speeds are finite floats (m/s)", v) from None
    tan = np.stack((tx, ty), axis=-1)
    xy = np.stack((x, y), axis=-1)
    seg = np.ascontiguousarray(seg)
    return ChainState(t=times, s=s, xy=xy, tangent=tan, speed=speed, segment=seg)


def follow_handles(path, links, seg, q, x, y, where, label="t = {:.6g} s", counts=None):
    """Handles 1, 2, … behind a lead at (``seg``, ``q``) = (``x``, ``y``), placed by the numpy solver.

    The vectorised solver of :func:`place_chain` as a generator: one ``(seg, q, x, y)`` row (arrays over
    the positions) per link of ``links``. ``where`` (shape (T,)) and ``label`` name a position in errors.
    With ``counts``, handle ``k + 1`` is placed at the first ``counts[k]`` positions only (non-increasing
    counts: the positions that follow it); each position is placed on its own, so its values do not
    depend on the others. No argument checks (see :func:`place_chain`).

    Examples
    --------
    >>> from coilpath.paths import LineSegment
    >>> line = CompositePath([LineSegment((0.0, 0.0), (10.0, 0.0))])
    >>> seg, q = line.locate(np.array([9.0, 5.0]))
    >>> rows = follow_handles(line, [2.0, 2.0], seg, q, q.copy(), np.zeros(2), q, counts=[2, 1])
    >>> [x.round(9).tolist() for _, _, x, _ in rows]
    [[7.0, 3.0], [5.0]]
    """
    # Degenerate Newton steps (a zero derivative) give NaN or inf, which _solve sends to
    # the bracketing fallback: they are expected there, not warnings for the user.
    with np.errstate(divide="ignore", invalid="ignore"):
        for k, L in enumerate(links):
            if counts is not None:
                m = int(counts[k])
                seg, q, x, y, where = seg[:m], q[:m], x[:m], y[:m], where[:m]
            seg, q, x, y = _follow(path, seg, q, x, y, float(L), k, where, label)
            yield seg, q, x, y


def speed_ratios(path: CompositePath, state: ChainState) -> SpeedRatios:
    """Speed ratios of a placed chain and their exact derivatives along the lead's path.

    Parameters
    ----------
    path : CompositePath
        The path ``state`` was placed on.
    state : ChainState

    Returns
    -------
    SpeedRatios
        ``ratio``, ``slope = dr/ds`` (1/m), ``curvature`` at the handles (1/m) and the
        bodies' turn per metre of lead travel (rad/m), from :func:`coilpath.motion.ratio_derivatives`.

    Examples
    --------
    Half-way round a semicircle of radius 2 m, the rear handle, still on the line, slower
    than the lead but catching up (``r' > 0``):

    >>> from coilpath.paths import CircularArc, LineSegment
    >>> f = Formation.uniform(2, 2.0, 0.3, 0.2)
    >>> turn = [LineSegment((-10.0, 0.0), (0.0, 0.0)), CircularArc((0.0, 2.0), 2.0, -np.pi / 2, np.pi)]
    >>> path = CompositePath(turn, s_start=-10.0)
    >>> r = speed_ratios(path, place_chain(path, f, [np.pi]))
    >>> r.slope.round(4).tolist(), r.lateral(2.0).round(4).tolist()
    ([[0.0, 0.0, 0.1346]], [[2.0, 2.0, 0.0]])
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = state.speed / state.speed[:, :1]
    return ratio_derivatives(path, state.xy, state.tangent, state.s, ratio, state.segment)


def simulate(
    path: CompositePath,
    formation: Formation,
    t: ArrayLike,
    lead_speed: float = 1.0,
    s0: float = 0.0,
    *,
    schedule: LeadSchedule | None = None,
    vectorised: bool | None = None,
) -> ChainState:
    """The formation at times ``t`` with the lead at constant speed, or following a schedule.

    Parameters
    ----------
    path : CompositePath
    formation : Formation
    t : array_like, shape (T,)
        Times (s).
    lead_speed : float, default 1
        Lead speed (m/s), > 0.
    s0 : float, default 0
        Lead arc-length coordinate at ``t = 0`` (m).
    schedule : LeadSchedule, optional
        The lead's motion instead (``lead_speed`` and ``s0`` are then not used): ``t``
        counts from its first knot and lies within its duration. The state then also
        carries the exact accelerations (``accel_tangential``, ``accel_lateral``).
    vectorised : bool, optional
        As :func:`place_chain`: a run split in chunks passes the whole run's choice to each.

    Returns
    -------
    ChainState
        With the lead at ``s0 + lead_speed * t`` (or where the schedule puts it).

    Examples
    --------
    The 223-agent echelon coiling in on a 0.55 m pitch (the paper's lead position
    and handle-1 speed at 0 s and 300 s):

    >>> from coilpath.formation import bench_dragon
    >>> from coilpath.studies.trajectory import default_spiral_path
    >>> f = bench_dragon()
    >>> st = simulate(default_spiral_path(f, 0.55), f, [0.0, 300.0])
    >>> st.xy[1, 0].round(6).tolist(), st.speed[:, 1].round(6).tolist()
    ([4.420274, 2.320429], [0.999971, 0.999709])

    A lead speeding up from 1 to 2 m/s over the first 3 m of a straight line:

    >>> from coilpath.paths import LineSegment
    >>> line = CompositePath([LineSegment((0.0, 0.0), (10.0, 0.0))])
    >>> sch = LeadSchedule.from_speeds([4.0, 7.0], [1.0, 2.0])
    >>> st = simulate(line, Formation.uniform(2, 2.0, 0.3, 0.2), [0.0, 2.0], schedule=sch)
    >>> st.speed.tolist(), st.accel_tangential.tolist()
    ([[1.0, 1.0, 1.0], [2.0, 2.0, 2.0]], [[0.5, 0.5, 0.5], [0.5, 0.5, 0.5]])
    """
    if schedule is not None:
        return _follow_schedule(path, formation, t, schedule, vectorised)
    v = check_positive("lead_speed", lead_speed, "m/s")
    t = np.atleast_1d(check_array("t", t, ndim=(0, 1)))
    s0 = check_finite("s0", s0)
    with np.errstate(over="ignore", invalid="ignore"):
        s = s0 + v * t
    if s.size and not np.isfinite(s).all():
        raise InputError("t", f"times at which the lead's arc position s0 + {v:g}·t is a finite number", t)
    return place_chain(path, formation, s, lead_speed=v, t=t, vectorised=vectorised)


def _follow_schedule(
    path: CompositePath, formation: Formation, t: ArrayLike, schedule: LeadSchedule, vec
) -> ChainState:
    """:func:`simulate` along a :class:`LeadSchedule`: the chain at its positions, with speeds and accelerations."""
    if not isinstance(schedule, LeadSchedule):
        raise InputError("schedule", "a LeadSchedule", type(schedule).__name__)
    s, v, a = schedule.at(t)
    # Placed at unit lead speed (the speeds are then the ratios), so a lead at rest is allowed.
    state = place_chain(path, formation, s, t=np.atleast_1d(np.asarray(t, dtype=float)), vectorised=vec)
    r = speed_ratios(path, state)
    return dataclasses.replace(
        state,
        speed=r.ratio * v[:, None],
        accel_tangential=r.tangential(v, a),
        accel_lateral=r.lateral(v),
    )
