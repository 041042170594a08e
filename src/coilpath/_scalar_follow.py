"""The numpy solvers' steps at one lead position, in Python floats: the same operations without array overhead.

A placement at one lead position (a traversal window's Newton steps place all 224 handles
of the default chain at one position, four times), the envelope of a few lead positions
(a peak search's brackets) and the forward chains of the orbit scan (nine starts followed
225 handles ahead) spend most of the numpy solvers' time in numpy's per-call overhead on
arrays of one to twenty elements. The functions here are those solvers' steps for one
element on a path of polar segments, with the same IEEE operations in the same order on
Python floats and :mod:`math`'s ``cos``, ``sin`` and ``sqrt``:

* :func:`scalar_step` (and its array form :func:`follow_one`) is
  :func:`coilpath.kinematics.place_chain`'s vectorised step (``kinematics._follow``: the
  circular-chord step back, the stop at a joint and the step onto the previous segment, the
  Newton solve and its bracket checks, and its fallback: steps of ``L/4`` back and safeguarded
  Newton); it answers ``None`` wherever that solver raises, and the caller then runs the array
  solver for its error;
* :func:`orbits` is :func:`coilpath.ratios.chains_ahead`'s numpy chains (bracket, then
  safeguarded Newton), start by start.

Their results are the numpy solvers' bit for bit where numpy's float64 ``cos`` and ``sin``
are the C library's, as :mod:`math`'s are (:func:`exact_scalars` checks this once; where it
does not hold, every function here answers ``None`` and the array solvers run). An
arithmetic exception of Python floats (a division by zero, where numpy gives ``inf`` or NaN)
also answers ``None``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from math import cos, sin, sqrt
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from .paths import STEP_BACK_F_MAX, CompositePath

__all__ = [
    "MAX_BRACKET_STEPS",
    "STEP_FRACTION",
    "PolarTable",
    "exact_scalars",
    "follow_one",
    "front_row",
    "orbits",
    "polar_table",
    "scalar_step",
]

#: The bracket of a root behind a short first step, in links (the numpy solver's ``L/4``).
STEP_FRACTION = 0.25
_NEWTON_STEPS = 12  # the numpy solver's Newton steps before its fallback
_SAFE_NEWTON_STEPS = 100  # safeguarded Newton steps (kinematics._MAX_NEWTON, ratios._chord_newton's)
#: The fallback's most steps of ``L/4`` back (the kernels' bound, ``coilpath._chain_kernel.MAX_BRACKET_STEPS``).
MAX_BRACKET_STEPS = 1_000_000
_SHORT = ()  # _solve: the chord is short at the joint
_EXACT: list[bool] = []  # exact_scalars' answer, once computed
_TABLES: list[tuple[CompositePath, PolarTable | None]] = []  # the last few paths' tables (by identity)
_ERRORS = (ArithmeticError, ValueError)  # 0/0, x/0, cos(inf): numpy's special values, the array solver's


def exact_scalars() -> bool:
    """Whether numpy's float64 ``cos`` and ``sin`` are :mod:`math`'s here (then the scalar steps are exact).

    numpy computes them with the C library on most builds; a SIMD build would differ in the
    last bit for some arguments, which 1,024 arguments over many periods reveal.

    Examples
    --------
    >>> isinstance(exact_scalars(), bool)
    True
    """
    if not _EXACT:
        x = np.linspace(-700.0, 700.0, 1024) * (1.0 + 1e-9 * np.arange(1024))
        c, s = np.cos(x), np.sin(x)
        _EXACT.append(
            all(cos(v) == a and sin(v) == b for v, a, b in zip(x.tolist(), c.tolist(), s.tolist(), strict=True))
        )
    return _EXACT[0]


class PolarTable(NamedTuple):
    """A polar path's numbers as Python floats, with the branches numpy's polar functions take.

    A named tuple, not a frozen dataclass (whose creation would cost ~1 ms of every command's start-up).

    Attributes
    ----------
    q_start, q_end : tuple of float
        Native-parameter range of each segment.
    coef : tuple of tuple of 6 floats
        ``(Cx, Cy, ρ0, β, ω, a0)`` of each segment.
    plain_frame, plain_back : bool
        :func:`~coilpath.paths.polar_frame`'s and :func:`~coilpath.paths.polar_step_back`'s
        shortcuts for a spiral about the origin (taken only on a one-segment path, whose
        coefficients are floats).
    q_scale : float
        The path's ``q_scale``.
    """

    q_start: tuple[float, ...]
    q_end: tuple[float, ...]
    coef: tuple[tuple[float, ...], ...]
    plain_frame: bool
    plain_back: bool
    q_scale: float


def polar_table(path: CompositePath) -> PolarTable | None:
    """The :class:`PolarTable` of ``path``; ``None`` for a path with other segments or without exact scalars.

    Examples
    --------
    A line from (1, 0): its native parameter is its arc length; ``ρ0 = 0`` but its origin is not the centre.

    >>> from coilpath.paths import LineSegment
    >>> t = polar_table(CompositePath([LineSegment((1.0, 0.0), (3.0, 0.0))]))
    >>> (t.q_end, t.plain_back, t.plain_frame) if t else "numpy's trigonometry is not libm's here"
    ((2.0,), True, False)
    """
    for known, table in _TABLES:
        if known is path:
            return table
    table = _table(path) if path.table.polar and exact_scalars() else None
    _TABLES[:] = [*_TABLES[-3:], (path, table)]
    return table


def _table(path: CompositePath) -> PolarTable:
    t = path.table
    if len(t.q_start) == 1:
        c = path.coef_at(0)  # the segment's own coefficients: the polar functions' shortcuts test their types
        back = type(c[2]) is float and c[2] == 0.0
        plain = back and c[0] == 0.0 and c[1] == 0.0
        coef = (tuple(float(v) for v in c),)
    else:  # arrays per position: the general formulas
        plain = back = False
        coef = tuple(tuple(float(v) for v in row) for row in t.coef)
    start, end = tuple(float(v) for v in t.q_start), tuple(float(v) for v in t.q_end)
    return PolarTable(start, end, coef, plain, back, float(path.q_scale))


def _frame(c, plain, q):
    """:func:`~coilpath.paths.polar_frame` of one point: ``(x, y, dx/dq, dy/dq)``."""
    cx, cy, rho0, beta, omega, a0 = c
    a = omega * q + a0
    co, si = cos(a), sin(a)
    if plain:
        rho = beta * q
        x, y = rho * co, rho * si
    else:
        rho = rho0 + beta * q
        x, y = cx + rho * co, cy + rho * si
    rw = rho * omega
    return x, y, beta * co - rw * si, beta * si + rw * co


def _step_back(c, plain, q, L):
    """:func:`~coilpath.paths.polar_step_back` of one point."""
    _, _, rho0, beta, omega, _ = c
    rw = (beta * omega) * q if plain else (rho0 + beta * q) * omega
    rw2 = rw * rw
    b2 = beta * beta
    v2 = b2 + rw2
    num = 2.0 * b2 + rw2
    f = (L * L / 24.0) * (omega * omega) * (num * num) / (v2 * v2 * v2)
    return L * ((1.0 + f) if f <= STEP_BACK_F_MAX else 1.0) / sqrt(v2)


def _speed(c, q):
    """:func:`~coilpath.paths.polar_speed` of one point."""
    _, _, rho0, beta, omega, _ = c
    rw = (rho0 + beta * q) * omega
    return sqrt(beta * beta + rw * rw)


def scalar_step(
    t: PolarTable, seg: int, q: float, px: float, py: float, L: float, step_fraction: float = STEP_FRACTION
) -> tuple[int, float, float, float] | None:
    """The handle at chord ``L`` behind the one at (``seg``, ``q``) = (``px``, ``py``): ``(seg, q, x, y)``.

    The numpy solver's step for one position (bit for bit, module notes), ``None`` where it
    would raise (the path ends behind the leader, a step stalls, too many steps).

    Parameters
    ----------
    t : PolarTable
        The path's numbers (:func:`polar_table`).
    seg : int
        The leading handle's segment.
    q, px, py : float
        Its native parameter and position (m).
    L : float
        Chord (m), > 0.
    step_fraction : float, default 0.25
        The bracket of a root behind a short first step, in links.

    Returns
    -------
    (seg, q, x, y) : tuple of int and 3 floats, or None

    Raises
    ------
    ArithmeticError, ValueError
        Where numpy would compute ``inf`` or NaN (:func:`follow_one` answers ``None`` then).

    Examples
    --------
    >>> from coilpath.paths import LineSegment
    >>> t = polar_table(CompositePath([LineSegment((0.0, 0.0), (10.0, 0.0))]))
    >>> t is None or scalar_step(t, 0, 3.0, 3.0, 0.0, 2.0)
    (0, 1.0, 1.0, 0.0)
    """
    c, seg0 = t.coef[seg], seg
    back = _step_back(c, t.plain_back, q, L)
    lo = q - back
    qs = t.q_start[seg]
    if (lo - qs < 0.0) if len(t.q_start) > 1 else (lo < qs):  # the step leaves the leader's segment
        clamped = lo < qs
        if clamped:
            lo = qs
        one = _solve(t, c, seg, q, lo, px, py, L, step_fraction, clamped)
        if one is _SHORT:  # short at the joint: the root lies on the previous segment
            if seg == 0:
                return None  # the path ends: the array solver's error
            seg -= 1
            hi = t.q_end[seg]
            left = max(back - (q - qs), 0.0) * _speed(c, q)
            c = t.coef[seg]
            one = _solve(t, c, seg, hi, hi - max(left, 1e-3 * L) / _speed(c, hi), px, py, L, step_fraction, False)
    else:
        one = _solve(t, c, seg, q, lo, px, py, L, step_fraction, False)
    if one is None:  # double joints, stalls and odd shapes: steps of L/4 back and safeguarded Newton
        return _bracketed(t, seg0, q, lo, px, py, L, step_fraction)
    return (seg, *one)


def _safe_newton(c, plain, far, near, px, py, L, tol, frame=None):
    """Safeguarded Newton on ``|Γ(q) − P| = L`` from ``far`` (chord >= L) with ``near`` (shorter), one point.

    ``kinematics._safe_newton``'s and ``ratios._chord_newton``'s steps (they are the same): a step
    that leaves the bracket (or is not finite) bisects it; done within ``tol``, at most 100 steps.
    ``frame``: :func:`_frame` at ``far`` when the caller has it (the bracket's last point).
    """
    r = far
    for _ in range(_SAFE_NEWTON_STEPS):
        x, y, dx, dy = frame or _frame(c, plain, r)
        frame = None
        ex, ey = x - px, y - py
        d = sqrt(ex * ex + ey * ey)
        if d >= L:
            far = r
        else:
            near = r
        a, b = (far, near) if far <= near else (near, far)
        den = ex * dx + ey * dy
        nr = r - (d - L) * d / den if den != 0.0 else 0.5 * (a + b)  # numpy's ±inf or NaN: bisection
        if not (a <= nr <= b):
            nr = 0.5 * (a + b)
        done = abs(nr - r) <= tol or d == L or b - a <= tol
        r = nr
        if done:
            break
    return r


def _same(a: float, b: float) -> bool:
    """``a`` and ``b`` are the same float (so a function of one is bit for bit the function of the other)."""
    return a == b and a != 0.0  # ±0 compare equal and may not give the same result


def _bracketed(t: PolarTable, cs, hi, lo, px, py, L, step_fraction):
    """``kinematics._bracket`` and ``_safe_newton`` for one point: ``(seg, q, x, y)``, None where they raise.

    Steps back from ``lo`` (the leader at ``hi``) in ``L/4`` until the chord reaches ``L``, crossing
    joints, then Newton kept inside that bracket (bisection where a step leaves it).
    """
    L2 = L * L
    for _ in range(MAX_BRACKET_STEPS + 1):
        qs = t.q_start[cs]
        clamped = lo <= qs
        if clamped:
            lo = qs
        X, Y, _, _ = _frame(t.coef[cs], t.plain_frame, lo)
        ex, ey = X - px, Y - py
        if not ex * ex + ey * ey < L2:
            break
        if clamped:  # still short at the segment's start: on along the previous one
            if cs == 0:
                return None  # the path ends
            cs -= 1
            hi = t.q_end[cs]
        else:
            hi = lo
        lo = hi - (step_fraction * L) / _speed(t.coef[cs], hi)
        if not lo < hi:
            return None  # a step below the float spacing of q
    else:
        return None  # too many steps
    c, plain = t.coef[cs], t.plain_frame
    x = _safe_newton(c, plain, lo, hi, px, py, sqrt(L2), 1e-12 * t.q_scale)
    X, Y, _, _ = _frame(c, plain, x)
    return cs, x, X, Y


def _solve(t, c, cs, hi, lo, px, py, L, step_fraction, short_stops):
    """``kinematics._solve`` for one point: ``(q, x, y)``; ``None`` where the result is redone (and, with
    ``short_stops``, ``_SHORT`` where ``lo`` is short of the chord).

    The solver's first step from ``lo`` is pass 0 of the loop (the same operations; it is not a
    convergence test), then up to 12 Newton steps.
    """
    plain = t.plain_frame
    tol = 1e-9 * t.q_scale
    lo_b, hi_b, x = lo, hi, lo
    for n in range(_NEWTON_STEPS + 1):
        X, Y, DX, DY = _frame(c, plain, x)
        ex, ey = X - px, Y - py
        d = sqrt(ex * ex + ey * ey)
        if n == 0 and d < L:
            if short_stops:
                return _SHORT
            # Newton goes on backwards: its root is accepted only within the next step back.
            lo_b, hi_b = max(lo - (step_fraction * L) / sqrt(DX * DX + DY * DY), t.q_start[cs]), lo
        step = (d - L) * d / (ex * DX + ey * DY)
        x = x - step
        if n and abs(step) <= tol:
            break
    else:
        return None
    if not (x - lo_b) * (hi_b - x) >= 0 or x < t.q_start[cs]:  # off the bracket or the segment (NaN too)
        return None
    return x, X - step * DX, Y - step * DY


def follow_one(
    path: CompositePath,
    seg: NDArray[np.intp],
    q: NDArray[np.float64],
    px: NDArray[np.float64],
    py: NDArray[np.float64],
    L: float,
    step_fraction: float,
) -> tuple[NDArray[np.intp], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]] | None:
    """:func:`scalar_step` on arrays of shape (1,), as :func:`coilpath.kinematics.place_chain` calls it.

    Parameters
    ----------
    path : CompositePath
        The path; only a polar one is solved here (else ``None``).
    seg, q, px, py : ndarray, shape (1,)
        The leading handle: segment index, native parameter, position (m).
    L : float
        Chord (m), > 0.
    step_fraction : float
        The bracket of a root behind a short first step, in links (the solver's ``L/4``).

    Returns
    -------
    (seg, q, x, y) : tuple of ndarray, shape (1,), or None
        As the numpy solver's step; ``None`` where it would raise or divide by zero.

    Examples
    --------
    Two metres of chord behind the point at 3 m on a straight line:

    >>> from coilpath.paths import LineSegment
    >>> line = CompositePath([LineSegment((0.0, 0.0), (10.0, 0.0))])
    >>> seg, q = line.locate(np.array([3.0]))
    >>> one = follow_one(line, seg, q, np.array([3.0]), np.array([0.0]), 2.0, 0.25)
    >>> one is None or (float(one[2][0]), float(one[3][0]))
    (1.0, 0.0)
    >>> follow_one(line, seg, q, np.array([3.0]), np.array([0.0]), 4.0, 0.25) is None  # past the start
    True
    """
    t = polar_table(path)
    if t is None:
        return None
    s0 = int(seg[0])
    try:
        one = scalar_step(t, s0, float(q[0]), float(px[0]), float(py[0]), float(L), step_fraction)
    except _ERRORS:
        return None
    if one is None:
        return None
    s1, x, X, Y = one
    return seg if s1 == s0 else np.array([s1], dtype=seg.dtype), np.array([x]), np.array([X]), np.array([Y])


def front_row(
    t: PolarTable,
    links: list[float],
    seg: int,
    q: float,
    x: float,
    y: float,
    tx: float,
    ty: float,
    fallback: Callable[[int, float, float, float, float], tuple[int, float, float, float] | None],
) -> tuple[list[float], int, float] | None:
    """Speed ratios ``v_k / v_lead`` of handles ``1 … len(links)`` behind a lead at one position, and the last handle.

    :func:`coilpath.ratios.front_ratios`' steps for one position: each handle placed by
    :func:`scalar_step` (or, where it answers ``None``, by ``fallback``: the numpy solver's step),
    its unit tangent taken where it lies, and its ratio formed as ``r_{k+1} = r_k (T_k·u)/(T_{k+1}·u)``.

    Parameters
    ----------
    t : PolarTable
    links : list of float
        The chords behind the lead (m).
    seg : int
        The lead's segment.
    q, x, y : float
        Its native parameter and position (m).
    tx, ty : float
        Its unit tangent.
    fallback : callable
        ``fallback(seg, q, x, y, L)``: the step :func:`scalar_step` leaves to the array solver,
        ``(seg, q, x, y)``, or ``None`` when it fails (then this answers ``None``).

    Returns
    -------
    (ratios, seg, q) : list of float, int, float; or None
        The ratios of handles ``1 …``, and the last handle's segment and native parameter;
        ``None`` where ``fallback`` fails or a ratio would divide by zero.

    Examples
    --------
    >>> from coilpath.paths import LineSegment
    >>> t = polar_table(CompositePath([LineSegment((0.0, 0.0), (10.0, 0.0))]))
    >>> t is None or front_row(t, [2.0, 2.0], 0, 9.0, 9.0, 0.0, 1.0, 0.0, lambda *a: None)
    ([1.0, 1.0], 0, 5.0)
    """
    r, row, coef, plain = 1.0, [], t.coef, t.plain_frame
    for L in links:
        try:
            one = scalar_step(t, seg, q, x, y, L)
        except _ERRORS:
            one = None
        if one is None:
            one = fallback(seg, q, x, y, L)
            if one is None:
                return None
        seg, q, x1, y1 = one
        # The handle's unit tangent where it lies, and its ratio (kinematics.place_chain's, ratios.front_ratios').
        _, _, dx, dy = _frame(coef[seg], plain, q)
        norm = sqrt(dx * dx + dy * dy)
        ux, uy = x - x1, y - y1
        try:
            tx1, ty1 = dx / norm, dy / norm
            r = r * ((tx * ux + ty * uy) / (tx1 * ux + ty1 * uy))
        except _ERRORS:
            return None
        row.append(r)
        x, y, tx, ty = x1, y1, tx1, ty1
    return row, seg, q


def orbits(
    path: CompositePath, q_sigma: NDArray[np.float64], L: float, L_lead: float, n_steps: int, max_bracket: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """:func:`coilpath.ratios.chains_ahead`'s numpy chains on a one-segment polar path, start by start.

    Parameters
    ----------
    path : CompositePath
        One polar segment.
    q_sigma : ndarray, shape (M,)
        Native parameters of the handle the chains start from.
    L, L_lead : float
        Link lengths (m), > 0.
    n_steps : int
        Steps ahead.
    max_bracket : int
        Most steps of ``L/4`` forward in a bracket.

    Returns
    -------
    lead_q, factor : ndarray, shape (M, n_steps), or None
        As the numpy chains (NaN where the segment ends first); ``None`` without exact scalars
        or where a step would divide by zero.

    Examples
    --------
    On a circle of radius 5 m a 3 m chord spans ``10·asin(0.3)`` of arc, and every handle is as fast:

    >>> from coilpath.paths import CircularArc
    >>> circle = CompositePath([CircularArc((0.0, 0.0), 5.0, 0.0, 6.0)])
    >>> out = orbits(circle, np.array([0.0]), 2.0, 3.0, 1, 100)
    >>> out is None or [round(float(v[0, 0]), 6) for v in out]
    [3.046927, 1.0]
    """
    t = polar_table(path)
    if t is None or len(t.q_start) != 1:
        return None
    M = len(q_sigma)
    lead_q = np.full((M, n_steps), np.nan)
    factor = np.full((M, n_steps), np.nan)
    try:
        for i, q in enumerate(np.asarray(q_sigma, dtype=float).tolist()):
            _orbit(t, q, L, L_lead, n_steps, max_bracket, lead_q[i], factor[i])
    except _ERRORS:
        return None
    return lead_q, factor


def _orbit(t: PolarTable, q, L, L_lead, n_steps, max_bracket, lead_q, factor):
    """One start of :func:`orbits` (``ratios._orbits``' steps for one element), into its rows."""
    c, plain = t.coef[0], t.plain_frame
    x, y, dx, dy = _frame(c, plain, q)
    norm = sqrt(dx * dx + dy * dy)
    tx, ty = dx / norm, dy / norm
    inner = 1.0  # speed of the handle at q_sigma over the first handle's
    for m in range(n_steps):
        ok, ql, lx, ly, ldx, ldy = _ahead(t, q, x, y, L_lead, max_bracket)
        ok2, q2, x2, y2, dx2, dy2 = _ahead(t, q, x, y, L, max_bracket)
        if ok:
            norm = sqrt(ldx * ldx + ldy * ldy)
            ux, uy = lx - x, ly - y
            lead_q[m] = ql
            factor[m] = inner * ((ldx / norm * ux + ldy / norm * uy) / (tx * ux + ty * uy))
        if not (ok and ok2):  # the chain leaves the segment: NaN from here
            return
        norm = sqrt(dx2 * dx2 + dy2 * dy2)
        nx, ny = dx2 / norm, dy2 / norm
        ux, uy = x2 - x, y2 - y
        inner = inner * ((nx * ux + ny * uy) / (tx * ux + ty * uy))
        q, x, y, tx, ty = q2, x2, y2, nx, ny


def _ahead(t: PolarTable, q, px, py, L, max_bracket):
    """``ratios._ahead`` for one point: ``(ok, q', x, y, dx, dy)`` at chord ``L`` ahead of ``q``."""
    c, plain, q_end = t.coef[0], t.plain_frame, t.q_end[0]
    lo, hi = q, q + _step_back(c, t.plain_back, q, L)
    ok, at = True, None
    for _ in range(max_bracket):
        if hi > q_end:
            hi = q_end
        x, y, _, _ = frame = _frame(c, plain, at := hi)
        h = math.hypot(x - px, y - py)
        if abs(h - L) <= 1e-12 * L:  # a near tie: numpy's hypot (the C library's), whose last bit may differ
            h = float(np.hypot(x - px, y - py))
        if not h < L:
            break
        if hi >= q_end:
            ok = False
            break
        lo = hi
        hi = hi + 0.25 * L / _speed(c, hi)
    frame = frame if at is not None and _same(at, hi) else None  # the Newton's first point: the bracket's last
    r = _safe_newton(c, plain, hi, lo, px, py, L, 1e-13 * t.q_scale, frame)  # ratios._chord_newton
    x, y, dx, dy = _frame(c, plain, r)
    return ok, r, x, y, dx, dy
