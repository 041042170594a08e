"""Compiled batch evaluation of turnaround designs: genes to objectives and constraints, designs on all cores.

The per-design Python of :func:`coilpath.turn.design.fast.evaluate_chunk` (decoding the genes,
the design's path and its curve table) ported to scalar loops, each expression in the order of
the Python and numpy code it replaces, so a batch gives the same numbers **bit for bit**
(``tests/test_turn_design_batch.py``):

* the decoding (:func:`coilpath.turn.design.genes.decode`) uses the same libm calls as
  :mod:`math`; numpy's two-vector dot products are ``fma(a1, b1, a0 b0)`` (what its BLAS
  computes) and Python's ``math.hypot`` is CPython's own correctly rounded ``vector_norm``,
  both reproduced here;
* the spirals' arc lengths call numpy's ``arcsinh``, whose SIMD (SVML) results differ from
  libm's in the last bit: those few vectorised steps (:func:`spiral_terms`,
  :func:`spiral_angles`) stay in numpy, one call per batch, with the same per-call Newton
  stopping rule as :func:`coilpath.paths.spiral_arc_length_inverse`;
* the follower maps, chain, peak and contacts are the compiled kernels of
  :mod:`coilpath.turn.design._fast_kernel`.

The batch runs in three compiled stages (decode; the path's knots; tables, peak and
contacts with ``prange`` over the designs, nearly all the time) around the two numpy steps.
Each design is a pure function of its genes, so the results do not depend on the number of
threads or of chunks.
"""

from __future__ import annotations

import math

import numpy as np

from ._fast_kernel import AVAILABLE, OK, clearance_arrays, peak_arrays

if AVAILABLE:  # numba (and its llvmlite) installed
    from llvmlite import ir
    from numba import njit, prange, types
    from numba.extending import intrinsic
else:  # pragma: no cover - the Python loops stay importable; fast.evaluate_chunk does not call them
    prange = range

__all__ = [
    "AVAILABLE",
    "FALLBACK",
    "MAX_ARCS",
    "SCREENED",
    "decode_batch",
    "evaluate_genes",
    "evaluate_tables",
    "knot_batch",
    "spiral_angles",
    "spiral_terms",
]

#: Arcs of a decoded design: three biarcs at most.
MAX_ARCS = 6
#: Status of a design in :func:`decode_batch`: decoded; outside the circle (screened); a case the
#: Python decoder handles (its error, or a degenerate arc), evaluated there instead.
DECODED = 0
SCREENED = 1
FALLBACK = 2
_PI = math.pi
_TWO_PI = 2.0 * math.pi
_HALF_PI = 0.5 * math.pi
# genes.py's constants (the same values; a test checks them against the module).
_SWEEP_MIN = 1e-5
_LEG_MIN = 1e-4
_NUDGES = (0.0, 1e-3, -1e-3, 3e-3, -3e-3, 1e-2, -1e-2)
_DBL_MIN = 2.2250738585072014e-308
# The spiral Newton of coilpath.paths.spiral: at most 60 steps, relative tolerance 1e-15.
_NEWTON_STEPS = 60


if AVAILABLE:

    @intrinsic
    def _fma(typingctx, a, b, c):
        """``a b + c`` rounded once (LLVM's ``fma``)."""
        sig = types.float64(types.float64, types.float64, types.float64)

        def codegen(context, builder, signature, args):
            d = ir.DoubleType()
            fn = builder.module.declare_intrinsic("llvm.fma", [d], ir.FunctionType(d, [d, d, d]))
            return builder.call(fn, args)

        return sig, codegen

else:  # pragma: no cover

    def _fma(a, b, c):
        return a * b + c


def _dot(a0, a1, b0, b1):
    """``np.array([a0, a1]) @ np.array([b0, b1])``: BLAS's fused ``fma(a1, b1, a0 b0)``."""
    return _fma(a1, b1, a0 * b0)


def _two_sum_fast(a, b):
    x = a + b
    return x, (a - x) + b


def _square(x):
    """``x²`` as an exact pair (CPython's ``dl_mul``)."""
    z = x * x
    return z, _fma(x, x, -z)


def _py_hypot(x, y):
    """Python's ``math.hypot(x, y)``: CPython's ``vector_norm`` (differs from libm's ``hypot`` in the last bit)."""
    ax, ay = abs(x), abs(y)
    mx = 0.0
    if ax > mx:
        mx = ax
    if ay > mx:
        mx = ay
    if math.isinf(mx):
        return mx
    if ax != ax or ay != ay:
        return math.nan
    if mx == 0.0:
        return mx
    post = 1.0
    _, e = math.frexp(mx)
    if e < -1023:  # subnormals: brought into the normal range first, as CPython does
        ax, ay, mx, post = ax / _DBL_MIN, ay / _DBL_MIN, mx / _DBL_MIN, _DBL_MIN
        _, e = math.frexp(mx)
    scale = math.ldexp(1.0, -e)
    csum, f1, f2 = 1.0, 0.0, 0.0
    for v in (ax, ay):
        hi, lo = _square(v * scale)
        csum, sl = _two_sum_fast(csum, hi)
        f1 += lo
        f2 += sl
    h = math.sqrt(csum - 1.0 + (f1 + f2))
    z = -h * h
    hi, lo = z, _fma(-h, h, -z)
    csum, sl = _two_sum_fast(csum, hi)
    f1 += lo
    f2 += sl
    x2 = csum - 1.0 + (f1 + f2)
    h += x2 / (2.0 * h)
    return post * (h / scale)


def _py_mod(x, w):
    """Python's float ``x % w`` (the sign of ``w``)."""
    m = np.fmod(x, w)
    if m != 0.0:
        if (w < 0.0) != (m < 0.0):
            m += w
    else:
        m = math.copysign(0.0, w)
    return m


def _abs_remainder(x, y):
    """``abs(math.remainder(x, y))`` for finite ``x`` and ``y > 0`` (CPython's ``m_remainder``)."""
    ax, ay = abs(x), abs(y)
    m = np.fmod(ax, ay)
    c = ay - m
    if m < c:
        r = m
    elif m > c:
        r = -c
    else:
        r = m - 2.0 * np.fmod(0.5 * (ax - m), ay)
    return abs(r)


def _arc_to(ax, ay, tx, ty, ex, ey, arcs, k):
    """``genes._arc_to`` into ``arcs[k] = (cx, cy, r, start, sweep)``: 1, or 0 if too flat, or 2 where
    :class:`~coilpath.paths.CircularArc` would refuse the arc (the Python decoder then raises its error)."""
    cx, cy = ex - ax, ey - ay
    sweep = 2.0 * math.atan2(tx * cy - ty * cx, tx * cx + ty * cy)
    chord = _py_hypot(cx, cy)
    if abs(sweep) < _SWEEP_MIN:
        return 0
    r = chord / (2.0 * abs(math.sin(0.5 * sweep)))
    sgn = 1.0 if sweep > 0 else -1.0
    sr = sgn * r
    ccx, ccy = ax + sr * -ty, ay + sr * tx
    start = math.atan2(ay - ccy, ax - ccx)
    finite = math.isfinite(ccx) and math.isfinite(ccy) and math.isfinite(start) and math.isfinite(r * abs(sweep))
    if not (r > 0.0 and math.isfinite(r) and math.isfinite(sweep) and finite):
        return 2
    arcs[k, 0], arcs[k, 1], arcs[k, 2], arcs[k, 3], arcs[k, 4] = ccx, ccy, r, start, sweep
    return 1


def _biarc(ax, ay, tax, tay, bx, by, tbx, tby, log_ratio, arcs, k):
    """``genes._biarc`` into ``arcs[k], arcs[k + 1]``: 1, or 0 if degenerate, or 2 (see :func:`_arc_to`)."""
    vx, vy = bx - ax, by - ay
    c = _dot(vx, vy, vx, vy)
    for nudge in _NUDGES:
        rho = math.exp(log_ratio + nudge)
        qa = 2.0 * rho * (_dot(tax, tay, tbx, tby) - 1.0)
        qb = -2.0 * (rho * _dot(vx, vy, tax, tay) + _dot(vx, vy, tbx, tby))
        disc = qb * qb - 4.0 * qa * c
        den = -qb + math.sqrt(0.0 if 0.0 > disc else disc)  # Python's max(disc, 0.0)
        if not den > 1e-12 * math.sqrt(c):
            continue
        d2 = 2.0 * c / den
        d1 = rho * d2
        q1x, q1y, q2x, q2y = ax + d1 * tax, ay + d1 * tay, bx - d2 * tbx, by - d2 * tby
        wx, wy = q2x - q1x, q2y - q1y
        nw = _py_hypot(wx, wy)
        if not nw > 0:
            continue
        tjx, tjy = wx / nw, wy / nw
        jx, jy = q1x + d1 * tjx, q1y + d1 * tjy
        r1 = _arc_to(ax, ay, tax, tay, jx, jy, arcs, k)
        r2 = _arc_to(jx, jy, tjx, tjy, bx, by, arcs, k + 1) if r1 != 2 else 2
        if r1 == 2 or r2 == 2:
            return 2
        if r1 == 0 or r2 == 0:
            continue
        if min(arcs[k, 2] * abs(arcs[k, 4]), arcs[k + 1, 2] * abs(arcs[k + 1, 4])) < 1e-7:
            continue
        return 1
    return 0


def _g1(arcs, n):
    """``genes._g1`` on ``arcs[:n]``."""
    for i in range(n - 1):
        cax, cay, ra, sa = arcs[i, 0], arcs[i, 1], arcs[i, 2], arcs[i, 3] + arcs[i, 4]
        cbx, cby, rb, sb = arcs[i + 1, 0], arcs[i + 1, 1], arcs[i + 1, 2], arcs[i + 1, 3]
        ex, ey = cax + ra * math.cos(sa), cay + ra * math.sin(sa)
        bx, by = cbx + rb * math.cos(sb), cby + rb * math.sin(sb)
        if _py_hypot(ex - bx, ey - by) > 0.5e-9:
            return False
        ta = sa + (_HALF_PI if arcs[i, 4] > 0 else -_HALF_PI)
        tb = sb + (_HALF_PI if arcs[i + 1, 4] > 0 else -_HALF_PI)
        if _abs_remainder(ta - tb, _TWO_PI) > 0.5e-9:
            return False
    return True


def _arc_max_radius(cx, cy, r, start, sweep):
    """``turn.geometry.arc_max_radius`` (libm ``hypot``, as numpy's)."""
    best = math.hypot(cx + r * math.cos(start), cy + r * math.sin(start))
    a = start + sweep
    v = math.hypot(cx + r * math.cos(a), cy + r * math.sin(a))
    if v > best:
        best = v
    ac = math.atan2(cy, cx)
    lo = min(start, start + sweep)
    off = _py_mod(ac - lo, _TWO_PI)
    if off <= abs(sweep):
        v = math.hypot(cx, cy) + r
        if v > best:
            best = v
    return best


def _decode_one(g, pitch, R, arcs):
    """``genes.decode`` of genes ``g`` (within the bounds): ``status, n_arcs, n_via, length, max_radius, theta,
    min_path_radius``."""
    Re = g[0] * R
    b = pitch / (2.0 * math.pi)
    th = Re / b
    c, s = math.cos(th), math.sin(th)
    Px, Py = Re * c, Re * s
    Tx, Ty = -(c - th * s), -(s + th * c)
    nT = _py_hypot(Tx, Ty)
    Tx, Ty = Tx / nT, Ty / nT
    aP, aT = math.atan2(Py, Px), math.atan2(Ty, Tx)
    # Points: start, via 1, via 2, end (x, y, tx, ty).
    pts = np.empty((4, 4))
    pts[0, 0], pts[0, 1], pts[0, 2], pts[0, 3] = Px, Py, Tx, Ty
    pts[3, 0], pts[3, 1], pts[3, 2], pts[3, 3] = -Px, -Py, Tx, Ty
    for v, k in ((1, 1), (2, 4)):
        uR = g[k] * R
        pts[v, 0], pts[v, 1] = uR * math.cos(aP + g[k + 1]), uR * math.sin(aP + g[k + 1])
        h = aT + g[k + 2]
        pts[v, 2], pts[v, 3] = math.cos(h), math.sin(h)
    order = np.empty(4, dtype=np.intp)
    for cand in range(4):
        # Fallbacks for degenerate via points: drop via 2, then via 1, then both (genes.decode).
        order[0] = 0
        if cand == 0:
            order[1], order[2], order[3], m = 1, 2, 3, 4
        elif cand == 1:
            order[1], order[2], m = 1, 3, 3
        elif cand == 2:
            order[1], order[2], m = 2, 3, 3
        else:
            order[1], m = 3, 2
        short = False
        for i in range(m - 1):
            p, q = order[i], order[i + 1]
            if math.hypot(pts[q, 0] - pts[p, 0], pts[q, 1] - pts[p, 1]) < _LEG_MIN:
                short = True
        if short:
            continue
        ok = True
        for i in range(m - 1):
            lr = g[7 + i] if m == 4 else (g[7] if i == 0 else g[9])
            p, q = order[i], order[i + 1]
            a, e = pts[p], pts[q]
            r = _biarc(a[0], a[1], a[2], a[3], e[0], e[1], e[2], e[3], lr, arcs, 2 * i)
            if r == 2:  # the Python decoder raises here: it reports the case
                return FALLBACK, 0, 0, 0.0, 0.0, th, 0.0
            if r == 0:
                ok = False
                break
        n = 2 * (m - 1)
        if not ok or not _g1(arcs, n):
            continue
        length = 0.0
        for i in range(n):
            length += arcs[i, 2] * abs(arcs[i, 4])
        rmax = _arc_max_radius(arcs[0, 0], arcs[0, 1], arcs[0, 2], arcs[0, 3], arcs[0, 4])
        for i in range(1, n):
            v = _arc_max_radius(arcs[i, 0], arcs[i, 1], arcs[i, 2], arcs[i, 3], arcs[i, 4])
            if v > rmax:
                rmax = v
        # fast_evaluate's smallest radius of curvature: the arcs' and the spiral's at the entry.
        kap = 1.0 / arcs[0, 2]
        for i in range(1, n):
            v = 1.0 / arcs[i, 2]
            if v > kap:
                kap = v
        ks = (Re * Re + 2.0 * b * b) / (Re * Re + b * b) ** 1.5
        r_min = 1.0 / (ks if ks > kap else kap)
        return DECODED, n, m - 2, length, rmax, th, r_min
    return FALLBACK, 0, 0, 0.0, 0.0, th, 0.0


def _decode_batch(X, pitch, R, screen_radius):
    n = X.shape[0]
    arcs = np.zeros((n, MAX_ARCS, 5))
    status = np.empty(n, dtype=np.intp)
    n_arcs = np.zeros(n, dtype=np.intp)
    n_via = np.zeros(n, dtype=np.intp)
    length = np.zeros(n)
    rmax = np.zeros(n)
    theta = np.zeros(n)
    r_min = np.zeros(n)
    for i in range(n):  # ~10 µs a design: serial (a parallel loop would only cost compile time)
        st, na, nv, ln, rm, th, rc = _decode_one(X[i], pitch, R, arcs[i])
        if st == DECODED and rm > screen_radius:
            st = SCREENED
        status[i], n_arcs[i], n_via[i], length[i], rmax[i], theta[i], r_min[i] = st, na, nv, ln, rm, th, rc
    return status, arcs, n_arcs, n_via, length, rmax, theta, r_min


def _knots_one(arcs, na, L_in, L_out, S_in, S_te, lo, hi, h, sk, seg, qv, target):
    """``CurveTable.build``'s knots of one design on its path (in-spiral, arcs, out-spiral).

    Fills ``sk`` (the knots), ``seg`` (0 in-spiral, 1.. arcs, na + 1 out-spiral), ``qv`` (the
    native parameter on the arcs) and ``target`` (the spirals' arc length from the centre,
    whose angle numpy computes next); returns ``(K, n)``: the knots and the uniform ones.
    """
    ns = na + 2
    off = np.empty(ns + 1)
    s_start = -L_in
    off[0] = s_start + 0.0
    cum = L_in
    off[1] = s_start + cum
    for i in range(na):
        cum = cum + arcs[i, 2] * abs(arcs[i, 4])
        off[i + 2] = s_start + cum
    cum = cum + L_out
    off[ns] = s_start + cum
    s_max = off[ns]
    n = math.ceil((hi - lo) / h) + 1
    nu = 0
    for i in range(n):
        if lo + h * i <= s_max:
            nu += 1
    last = lo + h * (nu - 1)
    # Merge the uniform knots with the joints strictly inside (np.unique of both).
    K = 0
    ju = 1
    for i in range(nu):
        u = lo + h * i
        while ju < ns and off[ju] < u:
            v = off[ju]
            if v > lo and v < last and (K == 0 or sk[K - 1] != v):
                sk[K] = v
                K += 1
            ju += 1
        if K == 0 or sk[K - 1] != u:
            sk[K] = u
            K += 1
    while ju < ns:
        v = off[ju]
        if v > lo and v < last and (K == 0 or sk[K - 1] != v):
            sk[K] = v
            K += 1
        ju += 1
    for k in range(K):
        s = sk[k]
        j = np.searchsorted(off, s, side="right") - 1
        j = min(max(j, 0), ns - 1)
        seg[k] = j
        u = s - off[j]
        if j == 0:
            target[k] = S_in + -u  # ArchimedeanSpiral.q_of_u: S_start + d u, d = -1 (inward)
        elif j == ns - 1:
            target[k] = S_te + u
        else:
            qv[k] = u
    return K, nu


def _knot_batch(arcs, n_arcs, L_in, L_out, S_in, S_te, lo, hi, h, kmax):
    n = arcs.shape[0]
    sk = np.zeros((n, kmax))
    seg = np.zeros((n, kmax), dtype=np.intp)
    qv = np.zeros((n, kmax))
    target = np.zeros((n, kmax))
    K = np.zeros(n, dtype=np.intp)
    nu = np.zeros(n, dtype=np.intp)
    for i in range(n):  # ~50 µs a design: serial, as the decoding
        K[i], nu[i] = _knots_one(
            arcs[i], n_arcs[i], L_in[i], L_out[i], S_in[i], S_te[i], lo[i], hi[i], h, sk[i], seg[i], qv[i], target[i]
        )
    return sk, seg, qv, target, K, nu


def _table_one(arcs, na, b, sk, seg, qv, K, nu, lo, h):
    """Points and unit tangents at the knots (``polar_frame``), and the uniform knots' points."""
    pk = np.empty((K, 2))
    tk = np.empty((K, 2))
    last = na + 1
    for k in range(K):
        j = seg[k]
        q = qv[k]
        if j == 0:  # in-spiral: coef (0, 0, 0, -b, -1, 0)
            cx, cy, rho0, beta, omega, a0 = 0.0, 0.0, 0.0, -b, -1.0, 0.0
        elif j == last:  # out-spiral: coef (0, 0, 0, b, 1, π)
            cx, cy, rho0, beta, omega, a0 = 0.0, 0.0, 0.0, b, 1.0, _PI
        else:
            r, sw = arcs[j - 1, 2], arcs[j - 1, 4]  # CircularArc's coef (cx, cy, r, 0, ±1/r, start)
            cx, cy, rho0, beta, a0 = arcs[j - 1, 0], arcs[j - 1, 1], r, 0.0, arcs[j - 1, 3]
            omega = (1.0 if sw > 0 else -1.0) / r
        a = omega * q + a0
        c, s = math.cos(a), math.sin(a)
        rho = rho0 + beta * q
        x, y = cx + rho * c, cy + rho * s
        rw = rho * omega
        dx, dy = beta * c - rw * s, beta * s + rw * c
        nrm = math.sqrt(dx * dx + dy * dy)
        pk[k, 0], pk[k, 1], tk[k, 0], tk[k, 1] = x, y, dx / nrm, dy / nrm
    pu = np.empty((nu, 2))
    k = 0
    for i in range(nu):
        u = lo + h * i
        while sk[k] < u:
            k += 1
        pu[i, 0], pu[i, 1] = pk[k, 0], pk[k, 1]
    return pk, tk, pu


def _evaluate_tables(
    arcs, n_arcs, b, sk, seg, qv, K, nu, lo, h, E, X0, length, xo, delta, margin, N, L0, L1, prefactor,
    lead_offset, hole1, hole0, hw, hw0, hw0sq, reach, horizon,
):  # fmt: skip
    n = arcs.shape[0]
    status = np.empty(n, dtype=np.intp)
    out = np.empty((n, 5))  # min_rho, peak, peak_s, peak_handle, clearance
    for i in prange(n):
        pk, tk, pu = _table_one(arcs[i], n_arcs[i], b, sk[i], seg[i], qv[i], K[i], nu[i], lo[i], h)
        x_ref = X0[i] + xo
        r = peak_arrays(
            sk[i, : K[i]].copy(), pk, tk, pu, lo[i], h, nu[i], -E[i] - h, X0[i] + delta + h, -margin - h,
            X0[i] + 1.5 * L0 + h, L0, L1, x_ref, E[i], X0[i], delta, margin, N, prefactor, lead_offset, xo,
        )  # fmt: skip
        st, min_rho, S, xy, p_lead, lead_ok, best = r[0], r[1], r[2], r[3], r[10], r[9], r[13]
        status[i] = st
        out[i, 0] = min_rho
        if st != OK:
            continue
        out[i, 1], out[i, 2], out[i, 3] = best[0], best[1], best[2]
        cl = clearance_arrays(S, xy, p_lead, lead_ok, E[i], length[i], hole1, hole0, hw, hw0, hw0sq, reach, horizon)
        out[i, 4] = min(cl, horizon)
    return status, out


if AVAILABLE:
    _dot = njit(cache=True, inline="always")(_dot)
    _two_sum_fast = njit(cache=True, inline="always")(_two_sum_fast)
    _square = njit(cache=True, inline="always")(_square)
    _py_hypot = njit(cache=True)(_py_hypot)
    _py_mod = njit(cache=True)(_py_mod)
    _abs_remainder = njit(cache=True)(_abs_remainder)
    _arc_to = njit(cache=True)(_arc_to)
    _biarc = njit(cache=True)(_biarc)
    _g1 = njit(cache=True)(_g1)
    _arc_max_radius = njit(cache=True)(_arc_max_radius)
    _decode_one = njit(cache=True)(_decode_one)
    _decode_batch = njit(cache=True)(_decode_batch)
    _knots_one = njit(cache=True)(_knots_one)
    _knot_batch = njit(cache=True)(_knot_batch)
    _table_one = njit(cache=True, error_model="numpy")(_table_one)
    _evaluate_tables = njit(cache=True, parallel=True, error_model="numpy")(_evaluate_tables)


# ----------------------------------------------------------------------------------------------
# The batch stages (numpy where the Python path uses numpy's transcendental functions)
# ----------------------------------------------------------------------------------------------


def decode_batch(X, pitch: float, turn_radius: float, screen_radius: float):
    """Decode a batch of gene vectors (compiled, bit for bit :func:`coilpath.turn.design.genes.decode`).

    Parameters
    ----------
    X : ndarray, shape (n, 10)
        Genes within the bounds (not checked here: the caller does).
    pitch, turn_radius : float
        m.
    screen_radius : float
        Designs reaching beyond it (m) are marked :data:`SCREENED` (``inf``: none).

    Returns
    -------
    status, arcs, n_arcs, n_via, length, max_radius, theta_entry, min_path_radius : ndarray
        ``arcs[i, k] = (cx, cy, r, start, sweep)`` (m, m, m, rad, rad) of the ``n_arcs[i]`` arcs; the
        smallest radius of curvature of the arcs and of the spiral at the entry (m).

    Examples
    --------
    >>> from coilpath.turn.design.genes import s_curve_genes
    >>> st, arcs, na, nv, length, rmax, th, rc = decode_batch(s_curve_genes()[None], 1.7, 4.5, math.inf)
    >>> int(st[0]), int(na[0]), round(float(length[0]), 6)
    (0, 6, 13.621245)
    """
    return _decode_batch(np.ascontiguousarray(X, dtype=float), float(pitch), float(turn_radius), float(screen_radius))


def _arc_S(phi, b: float):
    # coilpath.paths.spiral's S(φ), the same expression (numpy's arcsinh).
    return 0.5 * b * (phi * np.sqrt(1.0 + phi * phi) + np.arcsinh(phi))


def spiral_angles(s, group, n_groups: int, b: float):
    """Spiral angles ``φ`` with ``S(φ) = s``: the Newton of :func:`coilpath.paths.spiral_arc_length_inverse`.

    Each group stops as one call of it on the group's values would (all steps of the group
    small), so the results are the same bit for bit; one vectorised numpy pass per step.

    Parameters
    ----------
    s : ndarray, shape (m,)
        Arc lengths from the centre (m), >= 0.
    group : ndarray of int, shape (m,)
        The call each value belongs to, in ``[0, n_groups)``.
    n_groups : int
    b : float
        ``pitch / 2π`` (m/rad).

    Returns
    -------
    ndarray, shape (m,)
        rad.

    Examples
    --------
    >>> from coilpath.paths import spiral_arc_length_inverse
    >>> b, s = 1.7 / (2 * math.pi), np.array([3.0, 40.0, 41.0])
    >>> bool(np.array_equal(spiral_angles(s, np.array([0, 1, 1]), 2, b), spiral_arc_length_inverse(s, b)))
    True
    """
    phi = np.sqrt(2.0 * np.maximum(s, 0.0) / b)
    active = np.ones(n_groups, dtype=bool)
    sel = None  # the values of the groups still iterating (None: all of them, no gathers)
    for _ in range(_NEWTON_STEPS):
        p, t = (phi, s) if sel is None else (phi[sel], s[sel])
        root = np.sqrt(1.0 + p * p)
        step = (0.5 * b * (p * root + np.arcsinh(p)) - t) / (b * root)
        p = p - step
        if sel is None:
            phi = p
        else:
            phi[sel] = p
        big = ~(np.abs(step) <= 1e-15 * (1.0 + p))
        if not big.any():
            break
        active &= np.bincount((group if sel is None else group[sel])[big], minlength=n_groups) > 0
        if sel is not None or not active[group].all():
            sel = np.flatnonzero(active[group])
    return np.maximum(phi, 0.0)


def spiral_terms(theta_entry, length, ctx):
    """The spiral numbers of a batch of designs (``fast_evaluate`` and ``Design.path``), vectorised.

    Returns ``E, X0, lo, hi, S_te, S_in, L_in, L_out``: the region entry distance, the
    out-spiral's region crossing, the curve table's range (m), the arc lengths from the
    centre of the entry point and of the in-spiral's start, and both legs' lengths (m).

    Examples
    --------
    The region entry distance: the in-spiral's arc from radius ``R + 1`` m in to the entry.

    >>> from coilpath.paths import spiral_arc_length
    >>> from coilpath.turn.design.fast import make_context
    >>> from coilpath.turn.design.genes import s_curve_design
    >>> d, ctx, b = s_curve_design(), make_context(), 1.7 / (2 * math.pi)
    >>> E = spiral_terms(np.array([d.theta_entry]), np.array([d.length]), ctx)[0]
    >>> bool(E[0] == spiral_arc_length(5.5 / b, b) - spiral_arc_length(d.theta_entry, b)), round(float(E[0]), 6)
    (True, 18.507084)
    """
    b = ctx.pitch / (2.0 * math.pi)
    R, L0, L1 = ctx.turn_radius, ctx.link0, ctx.link1
    Sc = _arc_S(np.asarray((R + ctx.region_margin) / b, dtype=float), b)
    S_te = _arc_S(theta_entry, b)
    E = Sc - S_te
    X0 = length + E
    lo = -E - 2.2 * max(L0, L1) - 2.0
    hi = X0 + ctx.delta + 2.2 * L0 + 2.0
    before, after = -lo + 1.0, hi - length + 1.0
    n = theta_entry.size
    th = spiral_angles(np.concatenate((S_te + before, S_te + after)), np.arange(2 * n), 2 * n, b)
    S_in = _arc_S(th[:n], b)
    S_out = _arc_S(th[n:], b)
    return E, X0, lo, hi, S_te, S_in, np.abs(S_te - S_in), np.abs(S_out - S_te)


def knot_batch(arcs, n_arcs, L_in, L_out, S_in, S_te, lo, hi, h: float, b: float):
    """The curve tables' knots of a batch (``CurveTable.build`` on ``Design.path``): positions and parameters.

    Returns ``sk, seg, q, K, nu``: per design the ``K`` knots (m), their segment (0 the
    in-spiral, ``n_arcs + 1`` the out-spiral), their native parameters, and the number of
    uniform knots.

    Examples
    --------
    >>> from coilpath.turn.design.fast import make_context
    >>> from coilpath.turn.design.genes import s_curve_genes
    >>> ctx = make_context()
    >>> st, arcs, na, nv, length, rmax, th, rc = decode_batch(s_curve_genes()[None], 1.7, 4.5, math.inf)
    >>> E, X0, lo, hi, S_te, S_in, L_in, L_out = spiral_terms(th, length, ctx)
    >>> sk, seg, q, K, nu = knot_batch(arcs, na, L_in, L_out, S_in, S_te, lo, hi, ctx.h, 1.7 / (2 * math.pi))
    >>> int(K[0]) - int(nu[0])  # the five joints inside the table
    7
    """
    kmax = int(np.max(np.ceil((hi - lo) / h))) + 2 + MAX_ARCS + 1
    sk, seg, q, target, K, nu = _knot_batch(arcs, n_arcs, L_in, L_out, S_in, S_te, lo, hi, float(h), kmax)
    # The spirals' knots: one Newton call per design and spiral, as Design.path's segments do.
    n = arcs.shape[0]
    cols = np.arange(kmax)[None, :]
    live = cols < K[:, None]
    on_in = live & (seg == 0)
    on_out = live & (seg == (n_arcs + 1)[:, None])
    rows = np.broadcast_to(np.arange(n)[:, None], seg.shape)
    for mask, sign, side in ((on_in, -1.0, 0), (on_out, 1.0, 1)):
        phi = spiral_angles(target[mask], 2 * rows[mask] + side, 2 * n, b)
        q[mask] = sign * phi
    return sk, seg, q, K, nu


def evaluate_tables(arcs, n_arcs, sk, seg, q, K, nu, lo, E, X0, length, ctx):
    """Curve tables, follower maps, chain, peak and contacts of a batch (compiled, ``prange`` over designs).

    Returns ``status, out``: per design :data:`~coilpath.turn.design._fast_kernel.OK` or not,
    and ``min_rho, peak, peak_s, peak_handle, min_clearance`` (the clearance saturated at the
    horizon).

    Examples
    --------
    >>> from coilpath.turn.design.fast import make_context
    >>> from coilpath.turn.design.genes import s_curve_genes
    >>> ctx, b = make_context(), 1.7 / (2 * math.pi)
    >>> st, arcs, na, nv, length, rmax, th, rc = decode_batch(s_curve_genes()[None], 1.7, 4.5, math.inf)
    >>> E, X0, lo, hi, S_te, S_in, L_in, L_out = spiral_terms(th, length, ctx)
    >>> sk, seg, q, K, nu = knot_batch(arcs, na, L_in, L_out, S_in, S_te, lo, hi, ctx.h, b)
    >>> status, out = evaluate_tables(arcs, na, sk, seg, q, K, nu, lo, E, X0, length, ctx)
    >>> int(status[0]), round(float(out[0, 1]), 5), round(float(out[0, 4]), 5)
    (0, 1.60479, 0.27905)
    """
    b = ctx.pitch / (2.0 * math.pi)
    return _evaluate_tables(
        arcs, n_arcs, b, sk, seg, q, K, nu, lo, ctx.h, E, X0, length, np.ascontiguousarray(ctx.steady_offsets),
        ctx.delta, ctx.margin, ctx.n_bodies, ctx.link0, ctx.link1, ctx.prefactor, ctx.lead_offset, ctx.hole1,
        ctx.hole0, 0.5 * ctx.width1, 0.5 * ctx.width0, 0.25 * ctx.width0**2, math.sqrt(2.0) * ctx.horizon,
        ctx.horizon,
    )  # fmt: skip


def evaluate_genes(X, ctx, broken: float):
    """Objectives, constraints and info of a batch of genes, as ``fast.evaluate_chunk`` computes them.

    For contexts without agility or probability constraints (``fast.evaluate_chunk`` checks),
    genes within the bounds.

    Parameters
    ----------
    X : ndarray, shape (n, 10)
    ctx : coilpath.turn.design.fast.DesignContext
    broken : float
        The constraint value of a chain that cannot be simulated.

    Returns
    -------
    F, G, info : ndarray
        As :class:`~coilpath.turn.design.fast.ChunkResult` holds them.
    redo : ndarray of bool, shape (n,)
        Designs the Python decoder handles (it raises its error there), not filled in.

    Examples
    --------
    >>> from coilpath.turn.design.fast import make_context
    >>> from coilpath.turn.design.genes import s_curve_genes
    >>> F, G, info, redo = evaluate_genes(s_curve_genes()[None], make_context(), 1e3)
    >>> round(float(F[0, 0]), 6), bool((G <= 0).all()), bool(redo[0])
    (13.621245, True, False)
    """
    R, lim = ctx.turn_radius, ctx.limits
    n = X.shape[0]
    b = ctx.pitch / (2.0 * math.pi)
    R_in = R * (1.0 + 1e-12)  # rounding: an S-curve touches the circle at P
    status, arcs, na, _, length, rmax, theta, r_min = decode_batch(X, ctx.pitch, R, R_in if ctx.screen else math.inf)
    peak = np.full(n, math.inf)
    clear = np.full(n, math.nan)
    min_rho = np.full(n, math.nan)
    simulated = np.zeros(n, dtype=bool)
    sim = np.flatnonzero(status == DECODED)
    if sim.size:
        E, X0, lo, hi, S_te, S_in, L_in, L_out = spiral_terms(theta[sim], length[sim], ctx)
        sk, seg, q, K, nu = knot_batch(arcs[sim], na[sim], L_in, L_out, S_in, S_te, lo, hi, ctx.h, b)
        st, out = evaluate_tables(arcs[sim], na[sim], sk, seg, q, K, nu, lo, E, X0, length[sim], ctx)
        ok = st == OK
        min_rho[sim] = out[:, 0]
        peak[sim[ok]], clear[sim[ok]] = out[ok, 1], out[ok, 4]
        simulated[sim[ok]] = True
    with np.errstate(divide="ignore", invalid="ignore"):
        v_adm = np.where(np.isfinite(peak) & (peak > 0), ctx.speed_limit / peak, 0.0)
    if ctx.objective == "length":
        F = length[:, None].copy()
    elif ctx.objective == "speed":
        F = -v_adm[:, None]
    else:
        F = np.column_stack((length, -v_adm))
    g0 = rmax - R_in
    G = np.zeros((n, 7))
    G[:, 0] = g0
    turn_limit = lim.min_turn_radius is not None
    # The chain cannot follow the curve: its other constraints are broken (fast._limit_constraints).
    bad = (status == DECODED) & ~simulated
    G[bad, 1] = G[bad, 2] = broken
    G[bad, 3] = np.where(np.isfinite(min_rho[bad]), ctx.ratio_floor - min_rho[bad] + 1.0, broken)
    if turn_limit:
        G[bad, 5] = broken
    s = simulated
    G[s, 1] = ctx.clearance_margin - clear[s]
    G[s, 2] = peak[s] * ctx.lead_speed - ctx.speed_limit
    G[s, 3] = ctx.ratio_floor - min_rho[s]
    if turn_limit:
        G[s, 5] = lim.min_turn_radius - r_min[s]
    info = np.column_stack((length, v_adm, peak, clear, min_rho, rmax))
    return F, G, info, status == FALLBACK
