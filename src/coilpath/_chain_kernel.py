"""Compiled follower placement for paths of the polar segment family (numba).

The same algorithm as the vectorised solver in :mod:`coilpath.kinematics`, written
as a scalar loop per time so that it runs at compiled speed: step back by the arc
of a circular chord at the leader's curvature, then by L/4, across joints, until
the chord reaches ``L``; then Newton on the chord ``|Γ(q) − P| − L``, kept inside
the bracket (bisection when a step leaves it). numba is optional: without it the
vectorised solver is used. Both are checked against each other in the tests.
"""

from __future__ import annotations

import math

import numpy as np

try:
    from numba import get_num_threads, njit, prange
except ImportError:  # pragma: no cover - exercised where numba is absent
    njit, prange = None, range

__all__ = [
    "AVAILABLE",
    "MAX_BRACKET_STEPS",
    "PARALLEL_HANDLE_TIMES",
    "PATH_ENDS",
    "STALLED",
    "TOO_MANY_STEPS",
    "envelope_followers",
    "orbits_ahead",
    "place_followers",
]

AVAILABLE = njit is not None

_STEP_FRACTION = 0.25
#: Failure reasons of :func:`_place` (``why``).
PATH_ENDS = 1
STALLED = 2
TOO_MANY_STEPS = 3
#: Steps back (L/4 each) allowed per handle before giving up: a chord still short
#: after 250,000 links of arc means the path coils tighter than the link, forever.
MAX_BRACKET_STEPS = 1_000_000
_STEP_BACK_F_MAX = 4.0 / 24.0  # L²κ²/24 at Lκ = 2
#: Handles × times from which the times are placed on all cores (blocks of times in
#: parallel; each time is placed on its own, so the result does not depend on it).
PARALLEL_HANDLE_TIMES = 1 << 16


def _frame(coef, j, q):
    cx, cy, rho0, beta, omega, a0 = coef[j, 0], coef[j, 1], coef[j, 2], coef[j, 3], coef[j, 4], coef[j, 5]
    a = omega * q + a0
    c, s = math.cos(a), math.sin(a)
    rho = rho0 + beta * q
    rw = rho * omega
    return cx + rho * c, cy + rho * s, beta * c - rw * s, beta * s + rw * c


def _speed(coef, j, q):
    rw = (coef[j, 2] + coef[j, 3] * q) * coef[j, 4]
    return math.sqrt(coef[j, 3] * coef[j, 3] + rw * rw)


def _step_back(coef, j, q, L):
    beta, omega = coef[j, 3], coef[j, 4]
    rw = (coef[j, 2] + beta * q) * omega
    rw2 = rw * rw
    b2 = beta * beta
    v2 = b2 + rw2
    num = 2.0 * b2 + rw2
    f = (L * L / 24.0) * (omega * omega) * (num * num) / (v2 * v2 * v2)  # L²κ²/24
    # Lκ > 2: no chord L on the circle of the local curvature; step L (see paths.polar_step_back).
    return L * ((1.0 + f) if f <= _STEP_BACK_F_MAX else 1.0) / math.sqrt(v2)


def _chord_newton(coef, j, far, near, px, py, L, tol):
    """Safeguarded Newton on the chord ``|Γ(q) − P| = L`` on segment ``j``, from the ``far`` end of its bracket.

    ``far`` is the end where the chord is at least ``L``, ``near`` where it is shorter
    (behind or ahead of ``P``: either order); a step that leaves the bracket bisects it.
    """
    r = far
    for _ in range(100):
        x, y, dx, dy = _frame(coef, j, r)
        ex, ey = x - px, y - py
        d = math.sqrt(ex * ex + ey * ey)
        if d >= L:
            far = r
        else:
            near = r
        lo, hi = min(far, near), max(far, near)
        den = ex * dx + ey * dy
        nr = r - (d - L) * d / den if den != 0.0 else 0.5 * (lo + hi)
        if not (lo <= nr <= hi):
            nr = 0.5 * (lo + hi)
        done = abs(nr - r) <= tol or d == L or hi - lo <= tol
        r = nr
        if done:
            break
    return r


def _next(coef, q_start, q_end, j, q, px, py, L, tol):
    """The handle a chord ``L`` behind the one at ``(j, q)`` (position ``px, py``).

    Returns ``(reason, segment, q, x, y, dx, dy)``: ``reason`` 0 when placed, else why
    not (:data:`PATH_ENDS`, :data:`STALLED`, :data:`TOO_MANY_STEPS`); ``dx, dy`` the
    path's derivative there (its tangent, unnormalised).
    """
    # Bracket [lo, hi] on segment cs: chord(lo) >= L > chord(hi).
    cs = j
    hi = q
    lo = q - _step_back(coef, j, q, L)
    steps = 0
    while True:
        at_start = False
        if lo <= q_start[cs]:
            lo = q_start[cs]
            at_start = True
        x, y, _, _ = _frame(coef, cs, lo)
        if math.hypot(x - px, y - py) >= L:
            break
        steps += 1
        if steps > MAX_BRACKET_STEPS:
            return TOO_MANY_STEPS, cs, lo, x, y, 0.0, 0.0
        if at_start:
            if cs == 0:
                return PATH_ENDS, cs, lo, x, y, 0.0, 0.0
            cs -= 1
            hi = q_end[cs]
            lo = hi - _STEP_FRACTION * L / _speed(coef, cs, hi)
            if not lo < hi:  # the step is below the float spacing of q (or NaN)
                return STALLED, cs, lo, x, y, 0.0, 0.0
        else:
            hi = lo
            lo = lo - _STEP_FRACTION * L / _speed(coef, cs, lo)
            if not lo < hi:
                return STALLED, cs, lo, x, y, 0.0, 0.0
    r = _chord_newton(coef, cs, lo, hi, px, py, L, tol)
    x, y, dx, dy = _frame(coef, cs, r)
    return 0, cs, r, x, y, dx, dy


def _place(coef, q_start, q_end, seg0, q0, links, q_scale, seg, qq, xx, yy, why):
    """Fill ``seg, qq, xx, yy`` (H, T) from the lead's ``seg0, q0`` (T,); returns the failures.

    Returns an int array (T,): 0 where placed, else k + 1 for the first handle k + 1
    that could not be placed, with the reason in ``why`` (T,): :data:`PATH_ENDS`,
    :data:`STALLED` (a step back cannot move ``q`` in floating point) or
    :data:`TOO_MANY_STEPS` (more than :data:`MAX_BRACKET_STEPS` steps back).
    """
    T = seg0.shape[0]
    N = links.shape[0]
    fail = np.zeros(T, dtype=np.int64)
    tol = 1e-13 * q_scale
    for t in range(T):
        j = seg0[t]
        q = q0[t]
        px, py, _, _ = _frame(coef, j, q)
        seg[0, t] = j
        qq[0, t] = q
        xx[0, t] = px
        yy[0, t] = py
        for k in range(N):
            reason, j, q, px, py, _, _ = _next(coef, q_start, q_end, j, q, px, py, links[k], tol)
            if reason != 0:
                fail[t] = k + 1
                why[t] = reason
                break
            seg[k + 1, t] = j
            qq[k + 1, t] = q
            xx[k + 1, t] = px
            yy[k + 1, t] = py
    return fail


def _envelope(coef, q_start, q_end, seg0, q0, links, q_scale, n_links, env, arg, why):
    """Largest speed ratio over handles ``0 … n_links[t]`` and its first handle, per lead position (threads).

    The ratios as :func:`coilpath.kinematics.place_chain` forms them (unit tangents,
    ``r_{k+1} = r_k (T_k·u)/(T_{k+1}·u)`` with ``u = P_k − P_{k+1}``), without storing
    the chain. Returns the failures as :func:`_place` does.
    """
    T = seg0.shape[0]
    fail = np.zeros(T, dtype=np.int64)
    tol = 1e-13 * q_scale
    for t in prange(T):
        j, q = seg0[t], q0[t]
        px, py, dx, dy = _frame(coef, j, q)
        norm = math.sqrt(dx * dx + dy * dy)
        tx, ty = dx / norm, dy / norm
        ratio, best, best_k = 1.0, 1.0, 0
        for k in range(n_links[t]):
            reason, j, q, x, y, dx, dy = _next(coef, q_start, q_end, j, q, px, py, links[k], tol)
            if reason != 0:
                fail[t] = k + 1
                why[t] = reason
                break
            norm = math.sqrt(dx * dx + dy * dy)
            nx, ny = dx / norm, dy / norm
            ux, uy = px - x, py - y
            ratio = ratio * ((tx * ux + ty * uy) / (nx * ux + ny * uy))
            if ratio > best:
                best, best_k = ratio, k + 1
            px, py, tx, ty = x, y, nx, ny
        env[t] = best
        arg[t] = best_k
    return fail


def _ahead(coef, j, q, q_end, px, py, L, tol):
    """The point ``L`` of chord *ahead* of ``(j, q)`` on segment ``j`` alone: ``(ok, q', x, y, dx, dy)``.

    Bracketed by steps of ``L/4`` of arc forward (the chord grows with the arc on a spiral
    arc shorter than half a turn), then :func:`_chord_newton` from the far end.
    ``ok`` is False when the segment ends first.
    """
    lo = q
    hi = q + _step_back(coef, j, q, L)
    for _ in range(MAX_BRACKET_STEPS):
        if hi >= q_end:
            hi = q_end
        x, y, _, _ = _frame(coef, j, hi)
        if math.hypot(x - px, y - py) >= L:
            break
        if hi >= q_end:
            return False, hi, x, y, 0.0, 0.0
        lo = hi
        hi = hi + _STEP_FRACTION * L / _speed(coef, j, hi)
    r = _chord_newton(coef, j, hi, lo, px, py, L, tol)
    x, y, dx, dy = _frame(coef, j, r)
    return True, r, x, y, dx, dy


def _ratio(ax, ay, tax, tay, bx, by, tbx, tby):
    """Speed of the rear handle ``b`` over the front one ``a`` of a rigid link, ``(T_a·u)/(T_b·u)``."""
    ux, uy = ax - bx, ay - by
    return (tax * ux + tay * uy) / (tbx * ux + tby * uy)


def _orbits(coef, q_end, q_sigma, L, L_lead, n_steps, q_scale, lead_q, factor):
    """Chains on one spiral segment ahead of a handle at each ``q_sigma`` (threads over the starts).

    For start ``i`` and step ``m``: the handle at ``q_sigma[i]`` is handle ``m + 1`` of a chain
    of links ``L`` whose lead link is ``L_lead``: ``lead_q[i, m]`` is the lead's parameter and
    ``factor[i, m]`` the speed of that handle over the lead's. NaN where the segment ends.
    """
    tol = 1e-13 * q_scale
    for i in prange(q_sigma.shape[0]):
        q = q_sigma[i]
        x, y, dx, dy = _frame(coef, 0, q)
        norm = math.sqrt(dx * dx + dy * dy)
        tx, ty = dx / norm, dy / norm
        inner = 1.0  # speed of the handle at q_sigma over handle 1's
        for m in range(n_steps):
            lead_q[i, m] = np.nan
            factor[i, m] = np.nan
        for m in range(n_steps):
            ok, ql, lx, ly, ldx, ldy = _ahead(coef, 0, q, q_end, x, y, L_lead, tol)
            if not ok:
                break
            norm = math.sqrt(ldx * ldx + ldy * ldy)
            lead_q[i, m] = ql
            factor[i, m] = inner * _ratio(lx, ly, ldx / norm, ldy / norm, x, y, tx, ty)
            ok, q2, x2, y2, dx2, dy2 = _ahead(coef, 0, q, q_end, x, y, L, tol)
            if not ok:
                break
            norm = math.sqrt(dx2 * dx2 + dy2 * dy2)
            nx, ny = dx2 / norm, dy2 / norm
            inner = inner * _ratio(x2, y2, nx, ny, x, y, tx, ty)
            q, x, y, tx, ty = q2, x2, y2, nx, ny


def _place_blocks(coef, q_start, q_end, seg0, q0, links, q_scale, seg, qq, xx, yy, why, n_blocks):
    """:func:`_place` on ``n_blocks`` blocks of times at once (numba ``prange``): the same failures."""
    T = seg0.shape[0]
    fail = np.zeros(T, dtype=np.int64)
    for b in prange(n_blocks):
        t0, t1 = b * T // n_blocks, (b + 1) * T // n_blocks
        fail[t0:t1] = _place(
            coef, q_start, q_end, seg0[t0:t1], q0[t0:t1], links, q_scale,
            seg[:, t0:t1], qq[:, t0:t1], xx[:, t0:t1], yy[:, t0:t1], why[t0:t1],
        )  # fmt: skip
    return fail


if AVAILABLE:
    _frame = njit(cache=True, inline="always")(_frame)
    _speed = njit(cache=True, inline="always")(_speed)
    _step_back = njit(cache=True, inline="always")(_step_back)
    _chord_newton = njit(cache=True, inline="always")(_chord_newton)
    _next = njit(cache=True, inline="always")(_next)
    _place = njit(cache=True)(_place)
    _envelope = njit(cache=True, parallel=True)(_envelope)
    _ahead = njit(cache=True, inline="always")(_ahead)
    _ratio = njit(cache=True, inline="always")(_ratio)
    _orbits = njit(cache=True, parallel=True)(_orbits)
    _place_blocks = njit(cache=True, parallel=True)(_place_blocks)


def _chain_args(path, seg0, q0, links):
    """The kernels' first arguments: the path's table, the lead's segments and parameters, the links."""
    table = path.table
    return (
        np.ascontiguousarray(table.coef, dtype=np.float64),
        np.ascontiguousarray(table.q_start, dtype=np.float64),
        np.ascontiguousarray(table.q_end, dtype=np.float64),
        np.ascontiguousarray(seg0, dtype=np.int64),
        np.ascontiguousarray(q0, dtype=np.float64),
        np.ascontiguousarray(links, dtype=np.float64),
        float(table.q_scale),
    )


def place_followers(path, seg0, q0, links):
    """Compiled placement of every handle; see :func:`_place`.

    Parameters
    ----------
    path : CompositePath
        All segments polar (``path.table.polar``): the kernel reads ``path.table``.
    seg0, q0 : ndarray, shape (T,)
        The lead's segment indices and native parameters.
    links : ndarray, shape (N,)
        Link lengths (m).

    Returns
    -------
    seg, q, x, y : ndarray, shape (N + 1, T)
    fail : ndarray of int, shape (T,)
        0 where placed, else the first handle that could not be placed.
    why : ndarray of int, shape (T,)
        Why (where ``fail`` is set): :data:`PATH_ENDS`, :data:`STALLED` or :data:`TOO_MANY_STEPS`.
    """
    T, H = seg0.shape[0], links.shape[0] + 1
    seg = np.empty((H, T), dtype=np.int64)
    q = np.empty((H, T))
    x = np.empty((H, T))
    y = np.empty((H, T))
    why = np.zeros(T, dtype=np.int64)
    args = (*_chain_args(path, seg0, q0, links), seg, q, x, y, why)
    if T * H >= PARALLEL_HANDLE_TIMES and T > 1:
        # A few blocks per thread, so a thread slowed by the machine's other work holds up little.
        fail = _place_blocks(*args, min(T, 4 * get_num_threads()))
    else:
        fail = _place(*args)
    return seg, q, x, y, fail, why


def envelope_followers(path, seg0, q0, links, n_links):
    """Compiled speed-ratio envelope: the largest ``v_k / v_lead`` of handles ``0 … n_links[t]`` (:func:`_envelope`).

    Parameters
    ----------
    path : CompositePath
        All segments polar (``path.table.polar``).
    seg0, q0 : ndarray, shape (T,)
        The lead's segment indices and native parameters.
    links : ndarray, shape (N,)
        Link lengths (m).
    n_links : ndarray of int, shape (T,)
        Links followed at each lead position, ``0 … N``.

    Returns
    -------
    env : ndarray, shape (T,)
        Largest speed ratio (1 for the lead alone).
    arg : ndarray of int, shape (T,)
        First handle attaining it.
    fail, why : ndarray of int, shape (T,)
        As :func:`place_followers`.
    """
    T = seg0.shape[0]
    env = np.empty(T)
    arg = np.zeros(T, dtype=np.int64)
    why = np.zeros(T, dtype=np.int64)
    n = np.ascontiguousarray(np.minimum(n_links, links.shape[0]), dtype=np.int64)
    fail = _envelope(*_chain_args(path, seg0, q0, links), n, env, arg, why)
    return env, arg, fail, why


def orbits_ahead(segment_path, q_sigma, L, L_lead, n_steps):
    """Chains ahead of handles at ``q_sigma`` on a one-segment polar path; see :func:`_orbits`.

    Returns
    -------
    lead_q, factor : ndarray, shape (len(q_sigma), n_steps)
        The lead's native parameter and the speed of the handle at ``q_sigma[i]`` (handle
        ``m + 1``) over the lead's; NaN beyond the segment's end.
    """
    table = segment_path.table
    q_sigma = np.ascontiguousarray(q_sigma, dtype=np.float64)
    lead_q = np.empty((q_sigma.size, n_steps))
    factor = np.empty((q_sigma.size, n_steps))
    _orbits(
        np.ascontiguousarray(table.coef, dtype=np.float64), float(table.q_end[0]), q_sigma, float(L),
        float(L_lead), int(n_steps), float(table.q_scale), lead_q, factor,
    )  # fmt: skip
    return lead_q, factor
