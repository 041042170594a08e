"""Compiled (numba) follower maps, chains and peak speed ratio of the fast design evaluation.

The same algorithm as the numpy path of :func:`coilpath.turn.design.fast.fast_evaluate`
(:mod:`coilpath.turn.design.tables`: the curve's cubic Hermite table, the follower maps of
both link lengths with their joint knots, the virtual chain behind the region, the steady
and lead phases and the bracket refinement of their peak), written as scalar loops so a
design costs no numpy call overhead. Every expression keeps the numpy path's operation
order, so both give the same numbers to rounding (``tests/test_turn_design_fast_kernel.py``
compares them on random designs). numba is optional: without it the numpy path is used.
"""

from __future__ import annotations

import math

import numpy as np

from ...geometry import sat_separation_scalar

try:
    from numba import njit
except ImportError:  # pragma: no cover - exercised where numba is absent
    njit = None

__all__ = [
    "AVAILABLE",
    "MAX_REFINE_STEPS",
    "OK",
    "UNFOLLOWABLE",
    "clearance",
    "clearance_arrays",
    "peak_arrays",
    "peak_tables",
]

AVAILABLE = njit is not None
#: Status of :func:`peak_tables`: the chain follows the curve / a follower map failed.
OK = 0
UNFOLLOWABLE = 1
#: Bracket refinements of a peak (each shrinks the bracket 16-fold: 3–4 are used; the bound
#: stops a NaN bracket, which the comparisons never end).
MAX_REFINE_STEPS = 64
_N_REFINE = 33


def _coeffs(xk, yk, dk):
    """Cubic Hermite coefficients per interval (rows: c0..c3), as :class:`tables.CubicHermite`."""
    K = xk.size
    c = np.empty((K - 1, 4))
    for i in range(K - 1):
        hh = xk[i + 1] - xk[i]
        m = (yk[i + 1] - yk[i]) / hh
        c[i, 0] = yk[i]
        c[i, 1] = dk[i]
        c[i, 2] = (3.0 * m - 2.0 * dk[i] - dk[i + 1]) / hh
        c[i, 3] = (dk[i] + dk[i + 1] - 2.0 * m) / (hh * hh)
    return c


def _knots(xk, h):
    """Knots ``xk`` with a bucket index on a uniform grid of step ``h``: ``(xk, bucket, x0, 1/h)``."""
    x0, ih = xk[0], 1.0 / h
    nb = int((xk[-1] - x0) * ih) + 2
    bk = np.empty(nb, dtype=np.intp)
    i = 0
    for b in range(nb):
        g = x0 + b * h
        while i + 1 < xk.size and xk[i + 1] <= g:
            i += 1
        bk[b] = i
    return xk, bk, x0, ih


def _interval(kt, x):
    """``clip(searchsorted(xk, x, "right") - 1, 0, K - 2)`` from the bucket of ``x`` and a few steps."""
    xk, bk, x0, ih = kt
    f = (x - x0) * ih
    i = 0 if not f >= 0.0 else (bk[-1] if f >= bk.size - 1 else bk[int(f)])
    while i + 1 < xk.size and xk[i + 1] <= x:
        i += 1
    while i > 0 and xk[i] > x:
        i -= 1
    return min(max(i, 0), xk.size - 2)


def _h1(kt, c, x):
    """Value of a 1-D Hermite table at ``x``."""
    i = _interval(kt, x)
    t = x - kt[0][i]
    return c[i, 0] + t * (c[i, 1] + t * (c[i, 2] + t * c[i, 3]))


def _h2(kt, cx, cy, x):
    """Point and unit tangent (x, y, tx, ty) of the curve table at ``x``."""
    i = _interval(kt, x)
    t = x - kt[0][i]
    px = cx[i, 0] + t * (cx[i, 1] + t * (cx[i, 2] + t * cx[i, 3]))
    py = cy[i, 0] + t * (cy[i, 1] + t * (cy[i, 2] + t * cy[i, 3]))
    dx = cx[i, 1] + t * (2.0 * cx[i, 2] + 3.0 * t * cx[i, 3])
    dy = cy[i, 1] + t * (2.0 * cy[i, 2] + 3.0 * t * cy[i, 3])
    return px, py, dx, dy


def _ratio(pfx, pfy, tfx, tfy, prx, pry, trx, try_):
    """``v_rear / v_front = (T_f·u)/(T_r·u)`` of one link (``fast._link_ratio``)."""
    ux, uy = pfx - prx, pfy - pry
    return (tfx * ux + tfy * uy) / (trx * ux + try_ * uy)


def _argmax(a):
    """``np.argmax`` of a flat array: the first NaN, else the first maximum."""
    k = 0
    for i in range(a.size):
        v = a[i]
        if v != v:
            return i
        if v > a[k]:
            k = i
    return k


def _max(a):
    """``np.max`` of a flat array (NaN if any is NaN)."""
    m = a[0]
    for v in a:
        if v != v:
            return v
        if v > m:
            m = v
    return m


def _linspace(lo, hi):
    """``np.linspace(lo, hi, 33)`` in numpy's operation order."""
    y = np.empty(_N_REFINE)
    div = _N_REFINE - 1
    step = (hi - lo) / div
    for i in range(_N_REFINE):
        y[i] = (i / div) * (hi - lo) + lo if step == 0.0 else i * step + lo
    y[-1] = hi
    return y


def _chord_newton(kt, cx, cy, x, a, b, px0, py0, L, iters):
    """Newton steps on the chord ``|Γ(x) − P| = L``, kept in ``[a, b]`` (a non-finite step is skipped)."""
    for _ in range(iters):
        px, py, dx, dy = _h2(kt, cx, cy, x)
        ex, ey = px - px0, py - py0
        dist = math.sqrt(ex * ex + ey * ey)
        step = (dist - L) * dist / (ex * dx + ey * dy)
        x = x - (step if math.isfinite(step) else 0.0)
        x = a if x < a else x  # np.maximum then np.minimum: NaN stays NaN
        x = b if x > b else x
    return x


def _follower(sk, kt, cx, cy, su, lo, hi, L, h, s0, pux, puy):
    """The follower map of links of chord ``L`` (``tables.follower_map``): sf, sr, rho, ok, min_rho."""
    n = su.size
    cnt = 0
    for i in range(n):
        if su[i] >= lo and su[i] <= hi:
            cnt += 1
    if cnt < 2:
        e = np.empty(0)
        return e, e, e, False, -math.inf
    base = np.empty(cnt)
    cnt = 0
    for i in range(n):
        if su[i] >= lo and su[i] <= hi:
            base[cnt] = su[i]
            cnt += 1
    extra = sk[(sk > base[0]) & (sk < base[-1])]
    sf = np.unique(np.concatenate((base, extra)))
    m = sf.size
    # Rear hinges: first knot behind at chord >= L, regula falsi, 3 safeguarded Newton steps.
    K = math.ceil(L / h) + 2
    sr = np.empty(m)
    found = np.zeros(m, dtype=np.bool_)
    for r in range(m):
        pfx, pfy, _, _ = _h2(kt, cx, cy, sf[r])
        jf = math.ceil((sf[r] - L - s0) / h - 1e-12)
        j = jf - K  # deterministic when no knot is far enough (the map is then not ok)
        for t in range(1, K + 1):
            idx = jf - t
            if idx >= 0:
                ic = min(idx, n - 1)
                dx, dy = pux[ic] - pfx, puy[ic] - pfy
                if dx * dx + dy * dy >= L * L:
                    j, found[r] = idx, True
                    break
        ja, jb = min(max(j, 0), n - 1), min(max(j + 1, 0), n - 1)
        a = s0 + h * ja
        b = min(a + h, sf[r])
        ex, ey = pux[ja] - pfx, puy[ja] - pfy
        ga = math.sqrt(ex * ex + ey * ey) - L
        ex, ey = pux[jb] - pfx, puy[jb] - pfy
        gb = math.sqrt(ex * ex + ey * ey) - L
        x = a + (b - a) * ga / (ga - gb) if ga - gb > 0 else 0.5 * (a + b)
        sr[r] = _chord_newton(kt, cx, cy, x, a, b, pfx, pfy, L, 3)
    # Fronts whose rear is on a joint (a non-uniform knot): knots of the map too.
    nj = 0
    joints = np.empty(sk.size)
    for q in range(sk.size):
        v = sk[q]
        iu = np.searchsorted(su, v)
        if not (iu < n and su[iu] == v):
            joints[nj] = v
            nj += 1
    add_f = np.empty(m * nj if nj else 0)
    add_r = np.empty(add_f.size)
    na = 0
    for i in range(m - 1):
        for q in range(nj):
            sj = joints[q]
            if sr[i] < sj and sr[i + 1] >= sj:
                pjx, pjy, _, _ = _h2(kt, cx, cy, sj)
                a, b = sf[i], sf[i + 1]
                x = a + (b - a) * (sj - sr[i]) / max(sr[i + 1] - sr[i], 1e-300)
                x = _chord_newton(kt, cx, cy, x, a, b, pjx, pjy, L, 4)
                k = np.searchsorted(sf, x)
                if not (k < m and sf[k] == x):
                    add_f[na], add_r[na] = x, sj
                    na += 1
    if na:
        allf = np.concatenate((sf, add_f[:na]))
        allr = np.concatenate((sr, add_r[:na]))
        allo = np.concatenate((found, np.ones(na, dtype=np.bool_)))
        o = np.argsort(allf, kind="mergesort")
        sf, sr, found = allf[o], allr[o], allo[o]
        m = sf.size
    rho = np.empty(m)
    all_finite = True
    for r in range(m):
        pfx, pfy, tfx, tfy = _h2(kt, cx, cy, sf[r])
        prx, pry, trx, try_ = _h2(kt, cx, cy, sr[r])
        ux, uy = (pfx - prx) / L, (pfy - pry) / L
        num, den = tfx * ux + tfy * uy, trx * ux + try_ * uy
        rho[r] = num / den
        if not math.isfinite(rho[r]):
            all_finite = False
    ok = all_finite and bool(found.all())
    if ok:
        # A jump of the first root behind shows as an increment inconsistent with F' = rho.
        for r in range(m - 1):
            ds = sf[r + 1] - sf[r]
            inc = sr[r + 1] - sr[r]
            pred = 0.5 * (rho[r] + rho[r + 1]) * ds
            if not (abs(inc - pred) <= 0.05 * ds + 1e-9) or not (inc >= 0):
                ok = False
                break
    min_rho = rho.min() if all_finite and found.all() else -math.inf  # unknown without a rear hinge
    for r in range(m):
        if not math.isfinite(rho[r]):
            rho[r] = 1e6
    return sf, sr, rho, ok, min_rho


def _peak_tables(
    sk, pk, tk, pu, s0, h, n, lo1, hi1, lo0, hi0, L0, L1, x_ref, E, X0, delta, margin, N, prefactor, lead_offset, xo
):
    cx = _coeffs(sk, pk[:, 0], tk[:, 0])
    cy = _coeffs(sk, pk[:, 1], tk[:, 1])
    su = s0 + h * np.arange(n)
    pux, puy = pu[:, 0].copy(), pu[:, 1].copy()
    kt = _knots(sk, h)
    f1f, f1r, f1p, ok1, mr1 = _follower(sk, kt, cx, cy, su, lo1, hi1, L1, h, s0, pux, puy)
    f0f, f0r, f0p, ok0, mr0 = _follower(sk, kt, cx, cy, su, lo0, hi0, L0, h, s0, pux, puy)
    nr = x_ref.size
    e2 = np.empty((0, nr))
    e3 = np.empty((0, nr, 2))
    eb = np.empty((0, nr), dtype=np.bool_)
    if not (ok1 and ok0):
        return UNFOLLOWABLE, min(mr1, mr0), e2, e3, e3, e2, e2, e2, e2, eb, e3, e3, e2, (math.nan, math.nan, -1)
    c1 = _coeffs(f1f, f1r, f1p)
    c0i = _coeffs(f0r, f0f, 1.0 / f0p)  # the inverse map of the lead link
    k1, k0i = _knots(f1f, h), _knots(f0r, h)
    # Virtual chain of identical links behind x (handle 0 at x), until all are behind the region.
    Jmax = 4 * N
    S = np.empty((Jmax, nr))
    S[0] = x_ref
    J = 1
    while _max(S[J - 1]) >= -E and J < Jmax:
        for i in range(nr):
            S[J, i] = _h1(k1, c1, S[J - 1, i])
        J += 1
    S = S[:J].copy()
    xy = np.empty((J, nr, 2))
    tan = np.empty((J, nr, 2))
    for j in range(J):
        for i in range(nr):
            px, py, dx, dy = _h2(kt, cx, cy, S[j, i])
            xy[j, i, 0], xy[j, i, 1], tan[j, i, 0], tan[j, i, 1] = px, py, dx, dy
    rho = np.empty((J - 1, nr))
    C = np.empty((J, nr))
    C[0] = 1.0
    for j in range(J - 1):
        for i in range(nr):
            f, r = xy[j, i], xy[j + 1, i]
            rho[j, i] = _ratio(f[0], f[1], tan[j, i, 0], tan[j, i, 1], r[0], r[1], tan[j + 1, i, 0], tan[j + 1, i, 1])
            C[j + 1, i] = rho[j, i] if j == 0 else C[j, i] * rho[j, i]
    # Steady phase: handle x is m = N - j of the real chain (largest prefactor).
    steady = np.empty((J, nr))
    for j in range(J):
        m = N - j
        mc = min(max(m, 1), N)
        for i in range(nr):
            steady[j, i] = prefactor[mc, i] * C[j, i] if m >= 1 else -math.inf
    k = _argmax(steady.ravel())
    ks, ki = k // nr, k % nr
    r_off = N - ks if N - ks >= 0 else N - ks + lead_offset.shape[0]
    b_val, b_s, b_h = steady[ks, ki], X0 + lead_offset[r_off, ki], N
    # Lead phase: handle 1 at S[j, i] (j >= 1) with the lead ahead of it.
    s_lead = np.empty((J - 1, nr))
    lead_ok = np.empty((J - 1, nr), dtype=np.bool_)
    p_lead = np.empty((J - 1, nr, 2))
    t_lead = np.empty((J - 1, nr, 2))
    rho0 = np.empty((J - 1, nr))
    lead_ratio = np.empty((J - 1, nr))
    rm = C[J - 1].copy()  # max over handles behind, from the back
    for j in range(J - 1, 0, -1):
        for i in range(nr):
            if j < J - 1:
                v = C[j, i]
                rm[i] = v if (v > rm[i] or v != v) and rm[i] == rm[i] else rm[i]
            yv = S[j, i]
            sl = _h1(k0i, c0i, yv)
            s_lead[j - 1, i] = sl
            ok = sl >= -margin and yv <= X0
            lead_ok[j - 1, i] = ok
            plx, ply, tlx, tly = _h2(kt, cx, cy, sl)
            p_lead[j - 1, i, 0], p_lead[j - 1, i, 1], t_lead[j - 1, i, 0], t_lead[j - 1, i, 1] = plx, ply, tlx, tly
            r0 = _ratio(plx, ply, tlx, tly, xy[j, i, 0], xy[j, i, 1], tan[j, i, 0], tan[j, i, 1])
            rho0[j - 1, i] = r0
            lead_ratio[j - 1, i] = r0 * rm[i] / C[j, i] if ok else -math.inf
    fin = False
    for v in lead_ratio.ravel():
        if math.isfinite(v):
            fin = True
            break
    if fin:
        k = _argmax(lead_ratio.ravel())
        kj, ki2 = k // nr, k % nr
        if lead_ratio[kj, ki2] > b_val:
            # Refine by bracket shrinking (the envelope has kinks where a handle crosses a joint).
            y0 = S[kj + 1, ki2]
            w = 1.5 * delta / nr
            lo_y, hi_y = y0 - w, y0 + w
            for _ in range(MAX_REFINE_STEPS):
                yy = _linspace(lo_y, hi_y)
                tot, sl, handle = _lead_env(yy, kt, cx, cy, k1, c1, k0i, c0i, margin, X0, N)
                q = _argmax(tot)
                if math.isfinite(tot[q]) and tot[q] > b_val:
                    b_val, b_s, b_h = tot[q], sl[q], handle[q]
                if hi_y - lo_y <= 2e-4:
                    break
                lo_y, hi_y = yy[max(q - 1, 0)], yy[min(q + 1, yy.size - 1)]
    if steady[ks, ki] >= 0.98 * b_val:
        # The steady phase may hold the peak: refine it the same way over x.
        w = delta / nr
        lo_x, hi_x = x_ref[ki] - w, x_ref[ki] + w
        for _ in range(MAX_REFINE_STEPS):
            xx = _linspace(lo_x, hi_x)
            env = _steady_env(xx, kt, cx, cy, k1, c1, X0, xo, prefactor, N)
            q = _argmax(env)
            if env[q] > b_val:
                b_val, b_h = env[q], N
            if hi_x - lo_x <= 2e-4:
                break
            lo_x, hi_x = xx[max(q - 1, 0)], xx[min(q + 1, xx.size - 1)]
    best = (b_val, b_s, b_h)
    return OK, min(mr1, mr0), S, xy, tan, rho, C, steady, s_lead, lead_ok, p_lead, t_lead, rho0, best


def _lead_env(yy, kt, cx, cy, k1, c1, k0i, c0i, margin, X0, N):
    """Lead-phase speed-ratio envelope with handle 1 at ``yy`` (``fast_evaluate``'s ``lead_env``)."""
    M = yy.size
    tot = np.empty(M)
    sl = np.empty(M)
    handle = np.ones(M, dtype=np.intp)
    env = np.ones(M)
    cum = np.ones(M)
    cur = yy.copy()
    pc = np.empty((M, 4))
    for i in range(M):
        pc[i, 0], pc[i, 1], pc[i, 2], pc[i, 3] = _h2(kt, cx, cy, cur[i])
    for t in range(1, 4 * N):
        for i in range(M):
            nx_ = _h1(k1, c1, cur[i])
            px, py, dx, dy = _h2(kt, cx, cy, nx_)
            cum[i] = cum[i] * _ratio(pc[i, 0], pc[i, 1], pc[i, 2], pc[i, 3], px, py, dx, dy)
            if cum[i] > env[i] * (1.0 + 1e-9):
                env[i] = cum[i]
                handle[i] = t + 1
            cur[i] = nx_
            pc[i, 0], pc[i, 1], pc[i, 2], pc[i, 3] = px, py, dx, dy
        if _max(cur) < 0.0:  # all links now on the in-spiral: ratios <= 1 (Vogt)
            break
    for i in range(M):
        s = _h1(k0i, c0i, yy[i])
        sl[i] = s
        plx, ply, tlx, tly = _h2(kt, cx, cy, s)
        px, py, dx, dy = _h2(kt, cx, cy, yy[i])
        ok = s >= -margin and yy[i] <= X0
        tot[i] = _ratio(plx, ply, tlx, tly, px, py, dx, dy) * env[i] if ok else -math.inf
    return tot, sl, handle


def _steady_env(xx, kt, cx, cy, k1, c1, X0, xo, prefactor, N):
    """Steady-phase speed-ratio envelope with the first handle past the region at ``xx``."""
    M = xx.size
    cur = xx.copy()
    pc = np.empty((M, 4))
    for i in range(M):
        pc[i, 0], pc[i, 1], pc[i, 2], pc[i, 3] = _h2(kt, cx, cy, cur[i])
    cum = np.ones(M)
    rel = xx - X0
    env = np.interp(rel, xo, prefactor[N])
    for j in range(1, N):
        pj = np.interp(rel, xo, prefactor[N - j])
        for i in range(M):
            nx_ = _h1(k1, c1, cur[i])
            px, py, dx, dy = _h2(kt, cx, cy, nx_)
            cum[i] = cum[i] * _ratio(pc[i, 0], pc[i, 1], pc[i, 2], pc[i, 3], px, py, dx, dy)
            v = pj[i] * cum[i]
            env[i] = v if (v > env[i] or v != v) and env[i] == env[i] else env[i]
            cur[i] = nx_
            pc[i, 0], pc[i, 1], pc[i, 2], pc[i, 3] = px, py, dx, dy
        if _max(cur) < 0.0:
            break
    return env


def _frames(fx, fy, rx, ry, hole):
    """``geometry.rectangle_frames`` of one body: centre, unit axis, half-length."""
    dx, dy = fx - rx, fy - ry
    n = math.sqrt(dx * dx + dy * dy)
    d = n if n >= 1e-300 or n != n else 1e-300  # np.maximum: the floor only keeps coincident handles apart
    return 0.5 * (fx + rx), 0.5 * (fy + ry), dx / d, dy / d, 0.5 * n + hole


def _clearance(S, xy, p_lead, lead_ok, E, length, hole1, hole0, hw, hw0, hw0sq, reach, horizon):
    J, nr = S.shape
    nb = J - 1
    c = np.empty((nb, nr, 2))
    u = np.empty((nb, nr, 2))
    a = np.empty((nb, nr))
    inreg = np.zeros(nb, dtype=np.bool_)
    on_in = np.empty(nb, dtype=np.bool_)
    on_out = np.empty(nb, dtype=np.bool_)
    rad = np.empty(nb)
    box = np.empty((nb, 4))  # x lo, y lo, x hi, y hi
    for j in range(nb):
        amax, smax, smin = -math.inf, -math.inf, math.inf
        xlo, ylo, xhi, yhi = math.inf, math.inf, -math.inf, -math.inf
        for i in range(nr):
            cxv, cyv, ux, uy, av = _frames(xy[j, i, 0], xy[j, i, 1], xy[j + 1, i, 0], xy[j + 1, i, 1], hole1)
            c[j, i, 0], c[j, i, 1], u[j, i, 0], u[j, i, 1], a[j, i] = cxv, cyv, ux, uy, av
            amax, xlo, xhi, ylo, yhi = max(amax, av), min(xlo, cxv), max(xhi, cxv), min(ylo, cyv), max(yhi, cyv)
            inreg[j] = inreg[j] or S[j, i] >= -E
            smax, smin = max(smax, S[j, i]), min(smin, S[j + 1, i])
        on_in[j], on_out[j] = smax < 0.0, smin > length
        rad[j] = math.sqrt(amax * amax + hw * hw) + 0.5 * reach
        box[j, 0], box[j, 1], box[j, 2], box[j, 3] = xlo - rad[j], ylo - rad[j], xhi + rad[j], yhi + rad[j]
    # Steady phase: non-neighbour pairs of region bodies, not both on one spiral, boxes overlapping.
    clear = math.inf
    for ja in range(nb):
        if not inreg[ja]:
            continue
        for jb in range(ja + 2, nb):
            if not inreg[jb] or (on_in[ja] and on_in[jb]) or (on_out[ja] and on_out[jb]):
                continue
            if not (box[ja, 0] <= box[jb, 2] and box[jb, 0] <= box[ja, 2]):
                continue
            if not (box[ja, 1] <= box[jb, 3] and box[jb, 1] <= box[ja, 3]):
                continue
            for i in range(nr):
                dx, dy = c[ja, i, 0] - c[jb, i, 0], c[ja, i, 1] - c[jb, i, 1]
                lim = math.sqrt(a[ja, i] * a[ja, i] + hw * hw) + math.sqrt(a[jb, i] * a[jb, i] + hw * hw) + reach
                if dx * dx + dy * dy < lim * lim:
                    g = sat_separation_scalar(
                        c[ja, i, 0], c[ja, i, 1], u[ja, i, 0], u[ja, i, 1], a[ja, i], hw,
                        c[jb, i, 0], c[jb, i, 1], u[jb, i, 0], u[jb, i, 1], a[jb, i], hw,
                    )  # fmt: skip
                    clear = min(clear, g)
    # Lead phase: body 0 (lead at s_lead, handle 1 at S[j]) against virtual bodies j+1 ...
    nl = 0
    a0max = -math.inf
    for jl in range(nb):
        for i in range(nr):
            if lead_ok[jl, i]:
                nl += 1
                dx, dy = p_lead[jl, i, 0] - xy[jl + 1, i, 0], p_lead[jl, i, 1] - xy[jl + 1, i, 1]
                a0max = max(a0max, 0.5 * math.sqrt(dx * dx + dy * dy) + hole0)
    if nl:
        r0 = math.sqrt(a0max * a0max + hw0sq)
        for jl in range(nb):
            j1 = jl + 1
            for i in range(nr):
                if not lead_ok[jl, i]:
                    continue
                c0x, c0y, u0x, u0y, a0 = _frames(p_lead[jl, i, 0], p_lead[jl, i, 1], xy[j1, i, 0], xy[j1, i, 1], hole0)
                for bj in range(j1 + 1, nb):
                    if not inreg[bj]:
                        continue
                    dx, dy = c[bj, i, 0] - c0x, c[bj, i, 1] - c0y
                    lim = r0 + rad[bj] + 0.5 * reach
                    if dx * dx + dy * dy < lim * lim:
                        cb, ub = c[bj, i], u[bj, i]
                        g = sat_separation_scalar(c0x, c0y, u0x, u0y, a0, hw0, cb[0], cb[1], ub[0], ub[1], a[bj, i], hw)
                        clear = min(clear, g)
    return min(clear, horizon)


if AVAILABLE:
    _coeffs = njit(cache=True, error_model="numpy")(_coeffs)
    _knots = njit(cache=True)(_knots)
    _interval = njit(cache=True, inline="always")(_interval)
    _h1 = njit(cache=True, inline="always")(_h1)
    _h2 = njit(cache=True, inline="always")(_h2)
    _ratio = njit(cache=True, inline="always", error_model="numpy")(_ratio)
    _argmax = njit(cache=True)(_argmax)
    _max = njit(cache=True)(_max)
    _linspace = njit(cache=True)(_linspace)
    _chord_newton = njit(cache=True, inline="always", error_model="numpy")(_chord_newton)
    _follower = njit(cache=True, error_model="numpy")(_follower)
    _lead_env = njit(cache=True, error_model="numpy")(_lead_env)
    _steady_env = njit(cache=True, error_model="numpy")(_steady_env)
    _peak_tables = njit(cache=True, error_model="numpy")(_peak_tables)
    _frames = njit(cache=True, inline="always")(_frames)
    _clearance = njit(cache=True, error_model="numpy")(_clearance)

#: The compiled kernels on plain arrays, for the batch evaluation of
#: :mod:`coilpath.turn.design._batch_kernel` (compiled code calls them directly):
#: ``peak_arrays`` takes :func:`peak_tables`' arguments unpacked, ``clearance_arrays`` :func:`clearance`'s.
peak_arrays = _peak_tables
clearance_arrays = _clearance


def peak_tables(ct, lo1, hi1, lo0, hi0, x_ref, E, X0, ctx):
    """Follower maps, virtual chain and peak speed ratio of one design (compiled).

    Parameters
    ----------
    ct : coilpath.turn.design.tables.CurveTable
        The design's curve table.
    lo1, hi1, lo0, hi0 : float
        Front ranges of the follower maps of the followers' and the lead's links (m).
    x_ref : ndarray, shape (n,)
        Sampled positions of the first handle past the region (m).
    E, X0 : float
        Region entry distance before the turn and the out-spiral's region crossing (m).
    ctx : coilpath.turn.design.fast.DesignContext

    Returns
    -------
    tuple
        ``status, min_rho, S, xy, tan, rho, C, steady, s_lead, lead_ok, p_lead, t_lead, rho0,
        (peak, peak_s, peak_handle)`` as the numpy path of ``fast_evaluate`` names them;
        ``status`` is :data:`OK` or :data:`UNFOLLOWABLE` (then only ``min_rho`` is set).

    Examples
    --------
    >>> from coilpath.turn.design.fast import fast_evaluate, make_context
    >>> from coilpath.turn.design.genes import s_curve_design
    >>> round(fast_evaluate(s_curve_design(), make_context(), compiled=True).peak_ratio, 5)
    1.60479
    """
    return _peak_tables(
        ct.sk, ct.pk, ct.tk, ct.pu, ct.s0, ct.h, ct.n, lo1, hi1, lo0, hi0, ctx.link0, ctx.link1,
        np.ascontiguousarray(x_ref), E, X0, ctx.delta, ctx.margin, ctx.n_bodies, ctx.prefactor, ctx.lead_offset,
        ctx.steady_offsets,
    )  # fmt: skip


def clearance(S, xy, p_lead, lead_ok, E, length, ctx):
    """Smallest separation of non-neighbour bodies around the turn, saturated at the horizon (m; compiled).

    Parameters
    ----------
    S, xy, p_lead, lead_ok : ndarray
        The virtual chain's positions (m), its handle points (m), the lead's points and
        where the lead phase applies, as :func:`peak_tables` returns them.
    E, length : float
        Region entry distance before the turn and the turn's length (m).
    ctx : coilpath.turn.design.fast.DesignContext

    Returns
    -------
    float
        The same number as the numpy path of ``fast_evaluate`` (min over the same pairs).

    Examples
    --------
    >>> from coilpath.turn.design.fast import fast_evaluate, make_context
    >>> from coilpath.turn.design.genes import s_curve_design
    >>> ctx, d = make_context(), s_curve_design()
    >>> [round(fast_evaluate(d, ctx, compiled=c).min_clearance, 6) for c in (True, False)]  # exact: 0.279043
    [0.279045, 0.279045]
    """
    hw0 = 0.5 * ctx.width0
    return _clearance(
        S, xy, p_lead, lead_ok, E, length, ctx.hole1, ctx.hole0, 0.5 * ctx.width1, hw0, 0.25 * ctx.width0**2,
        math.sqrt(2.0) * ctx.horizon, ctx.horizon,
    )  # fmt: skip
