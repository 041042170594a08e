"""Compiled upper sums of the collision-probability bound (numba): one loop per corner term, no temporaries.

:func:`upper_sum` is the same sum as the numpy code of
:func:`coilpath.collision.bound.collision_probability_bound` (``_upper_sum``): for each
corner term the cells of ``|v|`` and ``s`` at their upper edges, ``Φ(z₁) + Φ(−z₂)`` (the
second only where it can exceed float's smallest value), 1 where the quadratic has no
real root, each weighted by the cell's probability, plus the mass beyond the grid. The
formulas are the numpy code's, term by term; ``Φ(x) = erfc(−x/√2)/2`` (the same function
as ``scipy.special.ndtr``, to rounding), and the sums run in one fixed order, so the
result does not depend on threads (it runs in parallel over the terms). The proof is in
docs/model.md ("Collision probability: the upper bound").
"""

from __future__ import annotations

import math

import numpy as np

try:
    from numba import njit, prange
except ImportError:  # pragma: no cover - exercised where numba is absent
    njit, prange = None, range

__all__ = ["AVAILABLE", "PARALLEL_CELLS", "cheap_bound", "corner_terms", "pack_grids", "pair_sums", "upper_sum"]

AVAILABLE = njit is not None
#: Cells (terms × grid cells) from which the terms are spread over the cores: below, one thread
#: (waking the pool costs ~ms, more than the work of a small call, e.g. the designer's).
PARALLEL_CELLS = 1 << 18
_INV_SQRT2 = 1.0 / math.sqrt(2.0)


def _phi(x: float) -> float:
    return 0.5 * math.erfc(-x * _INV_SQRT2)


def _below_half_ulp(z1: float, z2: float) -> bool:
    """Whether ``Φ(−z₂) < 2⁻⁵⁴ Φ(z₁)`` is certain, so that ``Φ(z₁) + Φ(−z₂)`` rounds to ``Φ(z₁)``.

    From ``Φ(−t) <= φ(t)/t`` and ``Φ(−t) >= φ(t) t/(1 + t²)`` (t > 0, Mills' ratio): for
    ``z₁ >= 0`` (``Φ(z₁) >= 1/2``) ``z₂ > 8.5`` suffices (``φ(8.5)/8.5 < 1e-17``), for
    ``−1 < z₁ < 0`` (``Φ(z₁) > 0.158``) ``z₂ > 9``, and for ``−37 < z₁ <= −1`` (``Φ(z₁)``
    a normal float) ``(z₂² − z₁²)/2 > 37.5 + |z₁|`` (``ln 2⁵⁴ < 37.5``, ``ln(|z₁| + 1/|z₁|) <= |z₁|``),
    each with room for the rounding of both ``Φ``. Skipping that addition changes no bit
    of the sum and saves half the ``erfc`` calls of the default turn's bound.
    """
    if z1 >= 0.0:
        return z2 > 8.5
    if z1 > -1.0:
        return z2 > 9.0
    return z1 > -37.0 and 0.5 * (z2 * z2 - z1 * z1) > 37.5 - z1


def _one(g0, gamma, c, sigma, eta, v_edges, s_edges, v_p, s_p, tail, stop=math.inf):
    """The upper sum of one corner term (see :func:`coilpath.collision.bound.collision_probability_bound`).

    Returns early, with a partial sum ``>= stop``, once the sum is known to reach ``stop``
    (every cell adds ``>= 0``, so a partial sum is a lower bound of the whole).
    """
    b2 = 2.0 * gamma * gamma
    beta2 = 1.0 + b2
    beta = math.sqrt(beta2)
    k = 2.0 * sigma * c
    kap = k * (1.0 + eta) * b2 / beta2
    a = -g0 / sigma
    kv = k * (1.0 + 1.0 / eta) / beta2
    far = 2.0 * kap * 38.0 > beta
    total = 0.0
    for iv in range(v_p.size):
        ve = v_edges[iv + 1]
        row = 0.0
        for js in range(s_p.size):
            R = a + k * s_edges[js + 1] + kv * ve * ve
            disc = beta2 - 4.0 * kap * R
            if disc > 0.0:
                root = math.sqrt(disc)
                z1 = 2.0 * R / (beta + root)
                p = _phi(z1)
                if far:
                    z2 = (beta + root) / (2.0 * kap)
                    if not _below_half_ulp(z1, z2):
                        p += _phi(-z2)
                if p > 1.0:
                    p = 1.0
            else:
                p = 1.0
            row += p * s_p[js]
        total += row * v_p[iv]
        if total >= stop:
            return total
    return total + tail


def _all(g0, gamma, c, sigma, eta, v_edges, s_edges, v_p, s_p, tail, out):
    for m in prange(g0.size):
        out[m] = _one(g0[m], gamma[m], c[m], sigma, eta, v_edges, s_edges, v_p, s_p, tail)


def _all_serial(g0, gamma, c, sigma, eta, v_edges, s_edges, v_p, s_p, tail, out):
    for m in range(g0.size):
        out[m] = _one(g0[m], gamma[m], c[m], sigma, eta, v_edges, s_edges, v_p, s_p, tail)


def _grid_sum(g0, gamma, c, z, sigma, eta, fine_z, coarse_z, grids, stop):
    """One corner term on the grid of its tier (fine below ``fine_z``, coarse below ``coarse_z``, rough beyond)."""
    v_edges, s_edges, v_p, s_p, n_v, n_s, tails = grids
    g = 0 if z < fine_z else (1 if z < coarse_z else 2)
    nv, ns = n_v[g], n_s[g]
    return _one(
        g0, gamma, c, sigma, eta, v_edges[g, : nv + 1], s_edges[g, : ns + 1], v_p[g, :nv], s_p[g, :ns], tails[g], stop
    )


def _pair_one(g0, gamma, c, z, sums, cheap, sigma, eta, fine_z, coarse_z, grids):
    """The sum of one pair's 4 corner terms, or a partial sum ``> cheap`` as soon as the sum is known to exceed it.

    ``sums`` (4,) is scratch. No allocation: this runs ~10⁵ times a study.
    """
    # The partial sums are added in another order than the whole; the margin covers the rounding.
    target = cheap * (1.0 + 1e-12)
    done, left = 0.0, 15  # bit q of left: corner q still to do
    for _ in range(4):
        q = -1  # the largest term left (smallest first-order z) first: the sum passes cheap soonest where it does
        for k in range(4):
            if (left >> k) & 1 and (q < 0 or z[k] < z[q]):
                q = k
        left &= ~(1 << q)
        sums[q] = _grid_sum(g0[q], gamma[q], c[q], z[q], sigma, eta, fine_z, coarse_z, grids, target - done)
        done += sums[q]
        if done >= target:
            return done
    return ((sums[0] + sums[1]) + sums[2]) + sums[3]


def _pairs(g0, gamma, c, z, sums, cheap, sigma, eta, fine_z, coarse_z, ve, se, vp, sp, nv, ns, tails, out):
    for m in prange(cheap.size):
        grids = (ve, se, vp, sp, nv, ns, tails)  # built inside: numba's parallel loops take no tuple arguments
        out[m] = _pair_one(g0[m], gamma[m], c[m], z[m], sums[m], cheap[m], sigma, eta, fine_z, coarse_z, grids)


def _pairs_serial(g0, gamma, c, z, sums, cheap, sigma, eta, fine_z, coarse_z, ve, se, vp, sp, nv, ns, tails, out):
    grids = (ve, se, vp, sp, nv, ns, tails)
    for m in range(cheap.size):
        out[m] = _pair_one(g0[m], gamma[m], c[m], z[m], sums[m], cheap[m], sigma, eta, fine_z, coarse_z, grids)


# Corner signs (axial, lateral) and face normals in a body's frame (u, Ju): ±Ju sides, ±u ends (as bound.py's).
_S = (1.0, 1.0, -1.0, -1.0)
_T = (1.0, -1.0, 1.0, -1.0)
_FACE_U = (0.0, 0.0, 1.0, -1.0)
_FACE_JU = (1.0, -1.0, 0.0, 0.0)


def _corner(k, i, m, D, u, ju, e, h):
    """Corner k of body row i and its offset from its axis point: ``a0, a1, o0, o1`` (bound.py's ``_corners``)."""
    sk, tk = _S[k], _T[k]
    o0, o1 = sk * e[i] * u[i, 0] + tk * h[i] * ju[i, 0], sk * e[i] * u[i, 1] + tk * h[i] * ju[i, 1]
    return m[i, 0] + 0.5 * sk * D[i, 0] + o0, m[i, 1] + 0.5 * sk * D[i, 1] + o1, o0, o1


def _best_face(i, mX, DX, uX, jX, eX, hX, mY, LY, uY, jY, eY, hY):
    """The face of Y (+Ju, −Ju, +u, −u) with the largest nominal gap to X's nearest corner (bound.py's ``_facing``)."""
    lo_al, hi_al, lo_ac, hi_ac = math.inf, -math.inf, math.inf, -math.inf
    for k in range(4):
        a0, a1, _, _ = _corner(k, i, mX, DX, uX, jX, eX, hX)
        r0, r1 = a0 - mY[i, 0], a1 - mY[i, 1]
        along, across = uY[i, 0] * r0 + uY[i, 1] * r1, jY[i, 0] * r0 + jY[i, 1] * r1
        lo_al, hi_al = min(lo_al, along), max(hi_al, along)
        lo_ac, hi_ac = min(lo_ac, across), max(hi_ac, across)
    end = 0.5 * LY[i] + eY[i]
    best, gap = 0, lo_ac - hY[i]
    for f, g in ((1, -hi_ac - hY[i]), (2, lo_al - end), (3, -hi_al - end)):
        if g > gap:  # the first of equal gaps, as numpy's argmax
            best, gap = f, g
    return best


def _features(i, X, Y, r_b, sigma, out):
    """Row i's corners of body X against Y's best face line: ``g0, |Γ|, c, z`` into row i of ``out``.

    Returns ``Σ Φ(−z)``. The formulas of bound.py's ``_face_features``, term by term; the
    arrays are indexed in place (no views: this runs ~10⁵ times a study).
    """
    mX, DX, LX, uX, jX, eX, hX, kX = X
    mY, DY, LY, uY, jY, eY, hY, _ = Y
    g0, gamma, c, z = out
    face = _best_face(i, mX, DX, uX, jX, eX, hX, mY, LY, uY, jY, eY, hY)
    fu, fj = _FACE_U[face], _FACE_JU[face]
    n0, n1 = fu * uY[i, 0] + fj * jY[i, 0], fu * uY[i, 1] + fj * jY[i, 1]
    off = eY[i] if fu != 0 else hY[i]
    lx, ly, kx = LX[i], LY[i], kX[i]
    gX, gY = lx - r_b, ly - r_b
    xiX = math.asin(r_b / lx) * lx / r_b
    lever = 0.5 + kx * xiX / lx
    side = 0.5 if fj != 0 else 1.0
    cross = 0.5 * lever / gY
    cX = kx * math.sqrt(0.25 / gX**4 + 1.0 / (lx**2 * gX**2)) + cross
    dmax = math.asin(r_b / ly)
    third = 0.5 * dmax * dmax / r_b
    cX = cX + third * 0.5 * lever
    first = 0.0
    for k in range(4):
        a0, a1, o0, o1 = _corner(k, i, mX, DX, uX, jX, eX, hX)
        r0, r1 = a0 - mY[i, 0], a1 - mY[i, 1]
        mu = 0.5 * fu if fu != 0 else (uY[i, 0] * r0 + uY[i, 1] * r1) / ly
        q0, q1 = r0 - mu * DY[i, 0], r1 - mu * DY[i, 1]
        d = n0 * q0 + n1 * q1
        tau = -n1 * q0 + n0 * q1
        g0[i, k] = d - off
        # Γ: the gradient in X's handle difference (gx) and in Y's (gy).
        njo = (n0 * -o1 + n1 * o0) / lx
        gx0, gx1 = 0.5 * _S[k] * n0 + njo * jX[i, 0], 0.5 * _S[k] * n1 + njo * jX[i, 1]
        gy0, gy1 = (tau / ly) * jY[i, 0] - mu * n0, (tau / ly) * jY[i, 1] - mu * n1
        gamma[i, k] = math.sqrt((gx0 * gx0 + gx1 * gx1) + (gy0 * gy0 + gy1 * gy1))
        cY = (
            abs(d) / (2.0 * gY * gY)
            + third * (0.5 * lever + abs(mu))
            + abs(tau) / (ly * gY)
            + side * abs(mu) / gY
            + cross
        )
        c[i, k] = max(cX, cY)
        z[i, k] = g0[i, k] / (sigma * math.sqrt(1.0 + 2.0 * gamma[i, k] * gamma[i, k]))
        first += _phi(-z[i, k])
    return first


def _terms_one(A, B, m, r_b, sigma, out, other):
    """Pair m's 4 corner terms on the better of its 2 faces (the smaller first-order sum) into row m of ``out``."""
    first = _features(m, A, B, r_b, sigma, out)
    second = _features(m, B, A, r_b, sigma, other)  # into scratch
    if second < first:  # the first of equal sums, as numpy's argmin
        for k in range(4):
            for q in range(4):
                out[q][m, k] = other[q][m, k]


def _terms(
    mA, DA, LA, uA, jA, eA, hA, kA, mB, DB, LB, uB, jB, eB, hB, kB, r_b, sigma, g0, gamma, c, z, g1, gm1, c1, z1
):
    for m in prange(LA.size):
        A, B = (mA, DA, LA, uA, jA, eA, hA, kA), (mB, DB, LB, uB, jB, eB, hB, kB)
        _terms_one(A, B, m, r_b, sigma, (g0, gamma, c, z), (g1, gm1, c1, z1))


def _terms_serial(
    mA, DA, LA, uA, jA, eA, hA, kA, mB, DB, LB, uB, jB, eB, hB, kB, r_b, sigma, g0, gamma, c, z, g1, gm1, c1, z1
):
    A, B = (mA, DA, LA, uA, jA, eA, hA, kA), (mB, DB, LB, uB, jB, eB, hB, kB)
    for m in range(LA.size):
        _terms_one(A, B, m, r_b, sigma, (g0, gamma, c, z), (g1, gm1, c1, z1))


def _cheap_one(sep, beta, sigma, sqrt_edges, p, tail):
    total = 0.0
    for q in range(p.size):
        total += _phi(-(sep / sigma - beta * sqrt_edges[q])) * p[q]
    total += tail
    return total if total < 1.0 else 1.0


def _cheap_all(sep, beta, sigma, sqrt_edges, p, tail, out):
    for m in prange(sep.size):
        out[m] = _cheap_one(sep[m], beta[m], sigma, sqrt_edges, p, tail)


def _cheap_all_serial(sep, beta, sigma, sqrt_edges, p, tail, out):
    for m in range(sep.size):
        out[m] = _cheap_one(sep[m], beta[m], sigma, sqrt_edges, p, tail)


if AVAILABLE:  # pragma: no branch
    _phi = njit(cache=True, inline="always")(_phi)
    _below_half_ulp = njit(cache=True, inline="always")(_below_half_ulp)
    _one = njit(cache=True)(_one)
    _all = njit(cache=True, parallel=True)(_all)
    _all_serial = njit(cache=True)(_all_serial)
    _corner = njit(cache=True, inline="always")(_corner)
    _best_face = njit(cache=True)(_best_face)
    _features = njit(cache=True)(_features)
    _terms_one = njit(cache=True)(_terms_one)
    _terms = njit(cache=True, parallel=True)(_terms)
    _terms_serial = njit(cache=True)(_terms_serial)
    _grid_sum = njit(cache=True)(_grid_sum)
    _pair_one = njit(cache=True)(_pair_one)
    _pairs = njit(cache=True, parallel=True)(_pairs)
    _pairs_serial = njit(cache=True)(_pairs_serial)
    _cheap_one = njit(cache=True, inline="always")(_cheap_one)
    _cheap_all = njit(cache=True, parallel=True)(_cheap_all)
    _cheap_all_serial = njit(cache=True)(_cheap_all_serial)


def cheap_bound(sep, beta, sigma: float, sqrt_edges, p, tail: float) -> np.ndarray:
    """``min(Σ_q Φ(−(sep/σ − β √e_q)) p_q + tail, 1)`` per pair: the cheap bound's χ²₄ upper sum.

    Examples
    --------
    >>> from scipy.special import chdtr, chdtrc
    >>> e = np.array([0.0, 4.0, 120.0])
    >>> p = cheap_bound(np.array([0.3]), np.array([1.4]), 0.05, np.sqrt(e[1:]), np.diff(chdtr(4, e)), chdtrc(4, 120.0))
    >>> round(float(p[0]), 6)
    0.406414
    """
    sep, beta = (np.ascontiguousarray(x, dtype=float) for x in (sep, beta))
    out = np.empty(sep.size)
    run = _cheap_all if sep.size * p.size >= PARALLEL_CELLS else _cheap_all_serial
    run(sep, beta, float(sigma), np.ascontiguousarray(sqrt_edges), np.ascontiguousarray(p), float(tail), out)
    return out


def upper_sum(g0, gamma, c, sigma: float, eta: float, grid) -> np.ndarray:
    """Upper sums of the corner terms ``(g0, gamma, c)`` (each shape (M,)) on ``grid`` (edges, cell masses, tail).

    Examples
    --------
    >>> from scipy.special import ndtr
    >>> from scipy.stats import chi2
    >>> v, s = np.array([0.0, 1.0, 10.0]), np.array([0.0, 3.0, 110.0])
    >>> grid = (v, s, 2.0 * np.diff(ndtr(v)), np.diff(chi2.cdf(s, 3)), 2.0 * ndtr(-10.0) + chi2.sf(110.0, 3))
    >>> p = upper_sum(np.array([0.2]), np.array([0.5]), np.array([0.3]), 0.05, 0.5, grid)
    >>> round(float(p[0]), 6)  # the numpy sums of coilpath.collision.bound give the same
    0.390664
    """
    v_edges, s_edges, v_p, s_p, tail = grid
    g0, gamma, c = (np.ascontiguousarray(x, dtype=float) for x in (g0, gamma, c))
    out = np.empty(g0.size)
    run = _all if g0.size * v_p.size * s_p.size >= PARALLEL_CELLS else _all_serial
    run(g0, gamma, c, float(sigma), float(eta), v_edges, s_edges, v_p, s_p, float(tail), out)
    return out


def pack_grids(grids) -> tuple[np.ndarray, ...]:
    """The 3 tiers' grids ``(v_edges, s_edges, v_p, s_p, tail)`` as :func:`pair_sums` takes them.

    Padded rows of 2-d arrays with their sizes and tails (one argument type for every tier):
    ``v_edges (3, V+1), s_edges (3, S+1), v_p (3, V), s_p (3, S), n_v (3,), n_s (3,), tails (3,)``.

    Examples
    --------
    >>> g = (np.array([0.0, 1.0]), np.array([0.0, 2.0, 9.0]), np.array([0.7]), np.array([0.6, 0.3]), 0.1)
    >>> [x.shape for x in pack_grids((g, g, g))]
    [(3, 2), (3, 3), (3, 1), (3, 2), (3,), (3,), (3,)]
    """
    nv, ns = (np.array([g[k].size for g in grids], dtype=np.int64) for k in (2, 3))
    packed = []
    for k, width in ((0, nv.max() + 1), (1, ns.max() + 1), (2, nv.max()), (3, ns.max())):
        rows = np.zeros((3, width))
        for r, g in enumerate(grids):
            rows[r, : g[k].size] = g[k]
        packed.append(rows)
    return (*packed, nv, ns, np.array([float(g[4]) for g in grids]))


def pair_sums(g0, gamma, c, z, cheap, sigma: float, eta: float, fine_z: float, coarse_z: float, grids) -> np.ndarray:
    """Per pair, the sum of its 4 corner terms' upper sums, each on the grid of its tier; or a number ``> cheap``.

    ``g0, gamma, c, z`` have shape (S, 4): the corner terms and their first-order ``z``
    (the tier: the first grid below ``fine_z``, the second below ``coarse_z``, the third
    beyond; ``grids`` as :func:`pack_grids` makes them); ``cheap`` (S,) is the pair's other
    bound. The caller keeps ``min(cheap, sum)``, so once the partial sum (every cell adds
    ``>= 0``) exceeds ``cheap`` the rest is not computed and that partial sum is returned:
    ``min`` is ``cheap`` either way. Otherwise the result is :func:`upper_sum` of each term,
    added in corner order (the numpy code's sum).

    Examples
    --------
    Four equal corner terms on a 2 × 2 grid (cell masses rounded, nothing beyond):

    >>> edges_v, edges_s = np.array([0.0, 1.0, 10.0]), np.array([0.0, 3.0, 110.0])
    >>> grid = (edges_v, edges_s, np.array([0.68, 0.32]), np.array([0.6, 0.4]), 0.0)
    >>> g0, gamma, c, z = (np.full((1, 4), x) for x in (0.2, 0.5, 0.3, 3.0))
    >>> rest = (0.05, 0.5, 6.0, 10.0, pack_grids((grid, grid, grid)))
    >>> whole = pair_sums(g0, gamma, c, z, np.array([2.0]), *rest)[0]
    >>> one = upper_sum(g0[0, :1], gamma[0, :1], c[0, :1], 0.05, 0.5, grid)[0]
    >>> round(float(whole), 6), bool(np.isclose(whole, 4 * one, rtol=1e-15))
    (1.579153, True)
    >>> bool(pair_sums(g0, gamma, c, z, np.array([0.5]), *rest)[0] > 0.5)  # stopped early, above the cheap bound
    True
    """
    g0, gamma, c, z = (np.ascontiguousarray(x, dtype=float).reshape(-1, 4) for x in (g0, gamma, c, z))
    cheap = np.ascontiguousarray(cheap, dtype=float)
    nv, ns = grids[4], grids[5]
    # Work: the cells of each term's tier (the early stop only shortens it).
    tier = (z >= fine_z).astype(np.int64) + (z >= coarse_z)
    cells = int((nv * ns)[tier].sum())
    out, sums = np.empty(cheap.size), np.empty((cheap.size, 4))
    run = _pairs if cells >= PARALLEL_CELLS else _pairs_serial
    run(
        g0,
        gamma,
        c,
        z,
        sums,
        cheap,
        float(sigma),
        float(eta),
        float(fine_z),
        float(coarse_z),
        *grids,
        out,
    )
    return out


def corner_terms(A, B, r_b: float, sigma: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per pair, the 4 corner terms ``g0, |Γ|, c`` and first-order ``z`` (each (S, 4)) of the better face line.

    ``A`` and ``B`` are ``(mid (S, 2), D (S, 2), L (S,), u (S, 2), ju (S, 2), e, h, kappa (S,))``
    of the pairs' two bodies (m). Each body's corners are taken against the face of the other
    that faces them best, and of these 2 faces the one with the smaller first-order sum
    ``Σ Φ(−z)`` is kept: the compiled form of the numpy code in
    :func:`coilpath.collision.bound.collision_probability_bound` (the same formulas, to rounding).

    Examples
    --------
    Two 1.65 m bodies side by side, 0.4 m apart (0.3 m wide): the 0.1 m gap, from either side.

    >>> def body(y):
    ...     mid, D, L, u, ju = [[0.0, y]], [[1.65, 0.0]], [1.65], [[1.0, 0.0]], [[0.0, 1.0]]
    ...     return tuple(np.array(x) for x in (mid, D, L, u, ju, [0.275], [0.15], [np.hypot(0.275, 0.15)]))
    >>> g0, gamma, c, z = corner_terms(body(0.0), body(0.4), 0.5, 0.05)
    >>> g0.round(6).tolist()
    [[0.1, 0.4, 0.1, 0.4]]
    """
    A = tuple(np.ascontiguousarray(x, dtype=float) for x in A)
    B = tuple(np.ascontiguousarray(x, dtype=float) for x in B)
    g0, gamma, c, z, *other = (np.empty((A[2].size, 4)) for _ in range(8))
    # ~0.5 µs a pair: spread over the cores only from a few ms of work (PARALLEL_CELLS's reason).
    run = _terms if A[2].size >= PARALLEL_CELLS >> 5 else _terms_serial
    run(*A, *B, float(r_b), float(sigma), g0, gamma, c, z, *other)
    return g0, gamma, c, z
