"""Collision probability under handle position errors.

Independent isotropic Gaussian errors ``N(0, σ² I)`` on every handle.
:func:`coilpath.collision.bound.collision_probability_bound` is a proven upper bound
on the probability that any two non-neighbour bodies come within a margin of each other
(docs/model.md, "Collision probability: the upper bound"); :func:`collision_probability_mc` samples
the errors (seeded, reproducible) and tests the bodies exactly (or with point sets),
with a Clopper–Pearson interval (:func:`mc_interval`); :func:`collision_probability`
is an older closed-form *estimate* (linearised vertex–face gaps, no bound: it is
known to overestimate where a corner lies on the line of a face just past its end).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from ..budget import Cost, require
from ..checks import check_finite, check_int, check_positive
from ..errors import InputError
from ..formation import Formation
from ..geometry import body_frames, rectangle_frames, sat_separation
from ..kinematics import ChainState
from .exact import FloatArray, IntArray, PairSeparations, candidate_pairs, check_state, pair_separation
from .pointset import body_points, pointset_grid, pointset_overlap

__all__ = [
    "PROBABILITY_BATCH",
    "check_margin",
    "check_sigma",
    "collision_probability",
    "collision_probability_mc",
    "mc_interval",
]


_SQRT2 = math.sqrt(2.0)
#: Pairs per batch of the closed-form collision probability (its gradients are 2 KiB a pair).
PROBABILITY_BATCH = 4096
# Collision probability: closed form per near pair, Monte Carlo per pair and sample
# (46–75 µs and 0.24–0.4 µs measured on the default trajectory at sigma 0.01–0.05 m).
_PROBABILITY_SECONDS_PER_PAIR = 8e-5
_MC_SECONDS_PER_PAIR_SAMPLE = 5e-7


def check_sigma(sigma: float) -> float:
    """A handle position error (m): a finite number >= 0, else an InputError naming ``sigma``.

    Examples
    --------
    >>> check_sigma(0.02)
    0.02
    """
    s = check_finite("sigma", sigma)
    if s < 0:
        raise InputError("sigma", ">= 0 m (standard deviation of the handle position error)", sigma)
    return s


def check_margin(margin: float) -> float:
    """A safety margin (m): a finite number >= 0, else an InputError naming ``margin``.

    Examples
    --------
    >>> check_margin(0.05)
    0.05
    """
    m = check_finite("margin", margin)
    if m < 0:
        raise InputError("margin", ">= 0 m (the smallest clearance that counts as safe)", margin)
    return m


def mc_interval(p: ArrayLike, n_samples: int, level: float = 0.95) -> tuple[FloatArray, FloatArray]:
    """Clopper–Pearson (exact binomial) confidence interval of Monte Carlo frequencies.

    Parameters
    ----------
    p : array_like
        Observed frequencies ``hits / n_samples``.
    n_samples : int
        Samples behind each frequency, >= 1.
    level : float, default 0.95
        Coverage, in (0, 1).

    Returns
    -------
    lo, hi : ndarray
        Bounds of the interval (0 and 1 at the ends).

    Examples
    --------
    >>> lo, hi = mc_interval([0.0, 0.5], 100)
    >>> lo.round(4).tolist(), hi.round(4).tolist()
    ([0.0, 0.3983], [0.0362, 0.6017])
    """
    from scipy.stats import beta as beta_dist  # here: scipy.stats costs ~0.3 s of every command's start-up

    n = check_int("n_samples", n_samples, 1)
    level = check_finite("level", level)
    if not 0.0 < level < 1.0:
        raise InputError("level", "in (0, 1)", level)
    k = np.rint(np.asarray(p, dtype=float) * n)
    a = 0.5 * (1.0 - level)
    with np.errstate(invalid="ignore"):
        lo = np.where(k > 0, beta_dist.ppf(a, k, n - k + 1), 0.0)
        hi = np.where(k < n, beta_dist.ppf(1.0 - a, k + 1, n - k), 1.0)
    return np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)


def _pair_sep_from_handles(hd: FloatArray, e: FloatArray, h: FloatArray) -> FloatArray:
    """Separation of pairs from their 4 handles ``hd (..., 4, 2)`` (F_A, R_A, F_B, R_B); ``e, h`` of shape (..., 2)."""
    A = (*rectangle_frames(hd[..., 0, :], hd[..., 1, :], e[..., 0]), h[..., 0])
    return sat_separation(*A, *rectangle_frames(hd[..., 2, :], hd[..., 3, :], e[..., 1]), h[..., 1])


def _near_pairs(xy: FloatArray, formation: Formation, reach: float) -> PairSeparations:
    c, u, a, h = body_frames(xy, formation)
    radius = np.sqrt(a * a + h * h)
    tt, i, j = candidate_pairs(c, radius, _SQRT2 * reach)
    sep = sat_separation(c[tt, i], u[tt, i], a[tt, i], h[i], c[tt, j], u[tt, j], a[tt, j], h[j])
    keep = sep < reach
    return PairSeparations(tt[keep], i[keep], j[keep], sep[keep])


def _probability_pairs(state, formation, sigma, pairs, z_max, margin=0.0):
    """Handles ``(T, H, 2)`` and the (time, i, j) pairs a collision probability looks at.

    Either the pairs within ``z_max·3σ`` of the margin (with their separations), or the
    given body pairs at every time (separation ``None``: not computed here).
    """
    xy = check_state(state, formation)
    z_max = check_positive("z_max", z_max)
    T = xy.shape[0]
    if pairs is None:
        require(Cost(seconds=5e-6 * T * formation.n_bodies, what=f"the near pairs of {T:,} times"), "state")
        ps = _near_pairs(xy, formation, max(z_max * 3.0 * sigma + margin, 1e-12))
        return xy, ps.t_index, ps.i, ps.j, ps.sep
    allowed = f"body pairs (i, j) with |i − j| >= 2 in [0, {formation.n_bodies - 1}], shape (M, 2)"
    raw = np.asarray(pairs) if not isinstance(pairs, np.ndarray) else pairs
    if raw.dtype.kind not in "iu" and not (raw.dtype.kind == "f" and raw.size == 0):
        raise InputError("pairs", allowed, pairs)
    if raw.size % 2 or (raw.ndim == 2 and raw.shape[1] != 2) or raw.ndim > 2:
        raise InputError("pairs", allowed, f"shape {raw.shape}")
    pr = raw.astype(np.intp).reshape(-1, 2)
    if pr.size and (np.any(np.abs(pr[:, 1] - pr[:, 0]) < 2) or pr.min() < 0 or pr.max() >= formation.n_bodies):
        raise InputError("pairs", allowed, pr.tolist() if pr.size <= 20 else f"{pr.shape[0]} pairs")
    i0, j0 = np.minimum(pr[:, 0], pr[:, 1]), np.maximum(pr[:, 0], pr[:, 1])
    return xy, np.repeat(np.arange(T), i0.size), np.tile(i0, T), np.tile(j0, T), None


def collision_probability_mc(
    state: ChainState | ArrayLike,
    formation: Formation,
    sigma: float,
    *,
    n_samples: int = 2000,
    seed: int = 0,
    method: str = "exact",
    density: float = 20.0,
    pairs: ArrayLike | None = None,
    z_max: float = 8.0,
    margin: float = 0.0,
) -> tuple[FloatArray, FloatArray]:
    """Monte Carlo probability that some non-neighbour bodies overlap (or come within ``margin``).

    Every handle gets an independent ``N(0, σ² I₂)`` error; the perturbed bodies are
    rebuilt from their perturbed handles (axis through them, reaching ``e`` beyond
    each, so hinged neighbours stay hinged) and tested exactly (SAT ``sep <= margin``)
    or with the paper's point sets (overlap only).

    Parameters
    ----------
    state, formation, sigma
        As in :func:`collision_probability`.
    n_samples : int, default 2000
    seed : int, default 0
        Seed of ``numpy.random.default_rng``; the same seed gives the same result.
    method : {"exact", "pointset"}
    density : float, default 20
        Point-set density (points per metre) when ``method="pointset"``.
    pairs : array_like of int, shape (M, 2), optional
        Only these body pairs. Default: pairs whose nominal separation is below
        ``z_max·3σ`` (a pair further away overlaps with probability far below 1e-12;
        ``3σ`` bounds the gap's standard deviation, see :func:`collision_probability`).
    z_max : float, default 8
    margin : float, default 0
        Count a pair whose SAT separation is ``<= margin`` (m); 0 = overlap or touching.

    Returns
    -------
    p : ndarray, shape (T,)
        Estimated probability.
    stderr : ndarray, shape (T,)
        Its binomial standard error ``√(p(1−p)/n)`` (:func:`mc_interval` gives the
        exact 95 % interval).

    Examples
    --------
    Bodies 0 and 2 of a folded chain, parallel and 5 cm apart, with 2 cm errors:

    >>> f = Formation.uniform(3, 2.0, 0.3, 0.2)
    >>> folded = [[0.0, 0.0], [1.6, 0.0], [1.9, 0.35], [0.3, 0.35]]
    >>> p, se = collision_probability_mc(folded, f, 0.02, n_samples=4000)
    >>> bool(abs(p[0] - collision_probability(folded, f, 0.02)[0][0]) < 4 * se[0])
    True
    >>> collision_probability_mc(folded, f, 0.0, n_samples=10)[0].tolist()
    [0.0]
    """
    sigma = check_sigma(sigma)
    n_samples = check_int("n_samples", n_samples, 1)
    seed = check_int("seed", seed, 0)
    if method not in ("exact", "pointset"):
        raise InputError("method", "'exact' or 'pointset'", method)
    margin = check_margin(margin)
    if method == "pointset":
        density = check_positive("density", density, "points per metre")
        if margin > 0:
            raise InputError("margin", "0 with method='pointset' (point sets test overlap only)", margin)
    xy, tt, i, j, _ = _probability_pairs(state, formation, sigma, pairs, z_max, margin)
    T = xy.shape[0]
    p = np.zeros(T)
    if i.size == 0:
        return p, np.zeros(T)
    require(
        Cost(
            bytes=2_000_000 * 16 * 3.0 + 64.0 * i.size * 4,
            seconds=_MC_SECONDS_PER_PAIR_SAMPLE * i.size * n_samples * (20.0 if method == "pointset" else 1.0),
            what=f"{n_samples:,} samples × {i.size:,} pairs",
        ),
        "n_samples",
    )
    rng = np.random.default_rng(seed)
    # Perturb every handle once per sample (handles are shared between pairs and neighbours).
    handles = np.unique(np.concatenate((i, i + 1, j, j + 1)))
    pos = np.searchsorted(handles, np.stack((i, i + 1, j, j + 1), axis=-1))
    e = np.stack((formation.holes[i], formation.holes[j]), -1)
    h = np.stack((0.5 * formation.widths[i], 0.5 * formation.widths[j]), -1)
    hits = np.zeros(T, dtype=np.int64)
    batch = max(1, int(2_000_000 // max(1, handles.size * T)))
    grid = pointset_grid(formation, density) if method == "pointset" else None
    done = 0
    while done < n_samples:
        nb = min(batch, n_samples - done)
        noise = rng.standard_normal((nb, T, handles.size, 2)) * sigma
        P = xy[:, handles, :][None] + noise  # (nb, T, K, 2)
        hd = P[:, tt[:, None], pos, :]  # (nb, M, 4, 2)
        if method == "exact":
            over = _pair_sep_from_handles(hd, e, h) <= margin
        else:
            over = _pointset_from_handles(hd, formation, grid, i, j)
        any_t = np.zeros((nb, T), dtype=bool)
        hit_b, hit_m = np.nonzero(over)
        any_t[hit_b, tt[hit_m]] = True
        hits += any_t.sum(axis=0)
        done += nb
    p = hits / n_samples
    return p, np.sqrt(p * (1.0 - p) / n_samples)


def _pointset_from_handles(hd, formation, grid, i, j):
    """Point-set overlap of the pairs ``(i, j)`` from their perturbed handles ``hd (samples, M, 4, 2)``."""
    nb, M = hd.shape[0], hd.shape[1]
    out = np.empty((nb, M), dtype=bool)
    for b in range(nb):
        fr = []
        for k, idx in ((0, i), (1, j)):
            c, u, a = rectangle_frames(hd[b, :, 2 * k, :], hd[b, :, 2 * k + 1, :], formation.holes[idx])
            fr.append((c, u, body_points(grid, formation, idx, a), a, 0.5 * formation.widths[idx]))
        out[b] = pointset_overlap(*fr[0], *fr[1])[0]
    return out


# --- closed form -------------------------------------------------------------------------------

# Corner local coordinates relative to the front handle, in units of (axis, normal):
# front-left, rear-left, rear-right, front-right; "rear" corners sit at −(L + e).


def _features(hd: FloatArray, e: FloatArray, h: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Signed vertex–face distances of a pair and where each vertex projects on the face.

    ``hd (..., 4, 2)`` are the handles (F_A, R_A, F_B, R_B). Returns ``dist (..., 32)``
    (4 vertices of A against the 4 edge lines of B, then B against A; positive
    outside), ``along (..., 32)``: where the vertex projects along the face (m from
    its first end), and ``length (..., 32)``: the face length (m).
    """
    corners, edges = [], []
    for k in (0, 1):
        F, R = hd[..., 2 * k, :], hd[..., 2 * k + 1, :]
        d = F - R
        dist = np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2)[..., None]
        u = d / dist
        n = np.stack((-u[..., 1], u[..., 0]), -1)
        ee, hh = e[..., k, None], h[..., k, None]
        cf, cr = F + ee * u, R - ee * u
        cs = np.stack((cf + hh * n, cr + hh * n, cr - hh * n, cf - hh * n), axis=-2)  # CCW
        corners.append(cs)
        edges.append(cs)
    out_d, out_s, out_l = [], [], []
    for va, fb in ((0, 1), (1, 0)):
        V = corners[va]  # (..., 4, 2)
        C = edges[fb]
        P0 = C
        P1 = np.roll(C, -1, axis=-2)
        ed = P1 - P0
        el = np.sqrt(ed[..., 0] ** 2 + ed[..., 1] ** 2)
        # Outward normal of a CCW polygon edge: (dy, −dx)/len.
        nx, ny = ed[..., 1] / el, -ed[..., 0] / el
        rel = V[..., :, None, :] - P0[..., None, :, :]  # (..., 4 vertices, 4 edges, 2)
        dist = rel[..., 0] * nx[..., None, :] + rel[..., 1] * ny[..., None, :]
        along = (rel[..., 0] * ed[..., None, :, 0] + rel[..., 1] * ed[..., None, :, 1]) / el[..., None, :]
        out_d.append(dist.reshape(*dist.shape[:-2], 16))
        out_s.append(along.reshape(*along.shape[:-2], 16))
        out_l.append(np.broadcast_to(el[..., None, :], along.shape).reshape(*along.shape[:-2], 16))
    return np.concatenate(out_d, -1), np.concatenate(out_s, -1), np.concatenate(out_l, -1)


def _bvn_lower(hh: FloatArray, kk: FloatArray, rho: FloatArray) -> FloatArray:
    """``P(X <= h, Y <= k)`` for standard bivariate normal with correlation ``rho`` (Owen's T)."""
    from scipy.special import ndtr, owens_t  # ~0.2 s to import: only where a probability is computed

    rho = np.clip(rho, -0.999999, 0.999999)
    # Owen's-T formula is singular at h = 0 or k = 0; the CDF is continuous there.
    hh = np.where(hh == 0.0, 1e-12, hh)
    kk = np.where(kk == 0.0, 1e-12, kk)
    sq = np.sqrt(1.0 - rho * rho)
    t1 = owens_t(hh, (kk - rho * hh) / (hh * sq))
    t2 = owens_t(kk, (hh - rho * kk) / (kk * sq))
    beta = np.where((hh * kk < 0) | ((hh * kk == 0) & (hh + kk < 0)), 0.5, 0.0)
    return np.clip(0.5 * ndtr(hh) + 0.5 * ndtr(kk) - t1 - t2 - beta, 0.0, 1.0)


def _pair_probability(hd: FloatArray, e: FloatArray, h: FloatArray, sigma: float, sep: FloatArray) -> FloatArray:
    """Closed-form overlap probability of pairs with handles ``hd (M, 4, 2)``."""
    if sigma == 0.0:
        return (sep <= 0.0).astype(float)
    # Batches keep the (pairs, 32, 8) gradients small; the difference step is the same for all.
    step = 1e-6 * max(1.0, float(np.abs(hd).max()))
    if hd.shape[0] <= PROBABILITY_BATCH:
        return _pair_probability_batch(hd, e, h, sigma, sep, step)
    out = np.empty(hd.shape[0])
    for k in range(0, hd.shape[0], PROBABILITY_BATCH):
        sl = slice(k, k + PROBABILITY_BATCH)
        out[sl] = _pair_probability_batch(hd[sl], e[sl], h[sl], sigma, sep[sl], step)
    return out


def _pair_probability_batch(hd, e, h, sigma, sep, step):
    from scipy.special import ndtr  # ~0.2 s to import: only where a probability is computed

    M = hd.shape[0]
    d0, s0, el = _features(hd, e, h)
    # Gradients of the 32 vertex–face distances w.r.t. the 8 handle coordinates (central differences).
    grad = np.empty((M, 32, 8))
    for c in range(8):
        dp = np.zeros((4, 2))
        dp.flat[c] = step
        fp = _features(hd + dp, e, h)[0]
        fm = _features(hd - dp, e, h)[0]
        grad[:, :, c] = (fp - fm) / (2.0 * step)
    sd = sigma * np.sqrt((grad * grad).sum(-1))  # (M, 32)
    # A vertex can cross a face only where it projects onto it (small slack for the
    # error of its position along the face).
    valid = (s0 >= -3.0 * sigma) & (s0 <= el + 3.0 * sigma) & (d0 > -1e-12)
    z = np.where(valid, d0 / sd, np.inf)
    # Strongest feature, and the strongest one not (almost) the same event as it.
    k1 = np.argmin(z, axis=1)
    z1 = z[np.arange(M), k1]
    g1 = grad[np.arange(M), k1]
    n1 = np.linalg.norm(g1, axis=-1)
    corr = (grad @ g1[..., None])[..., 0] / (np.linalg.norm(grad, axis=-1) * n1[:, None])
    z2m = np.where(corr < 0.98, z, np.inf)
    k2 = np.argmin(z2m, axis=1)
    z2 = z2m[np.arange(M), k2]
    r12 = corr[np.arange(M), k2]
    # Fall back to the SAT separation with the strongest feature's spread (vertex–vertex cases).
    z1 = np.where(np.isfinite(z1), z1, sep / (sigma * np.sqrt(8.0)))
    p1 = ndtr(-z1)
    finite2 = np.isfinite(z2)
    z2f = np.where(finite2, z2, 0.0)
    p2 = np.where(finite2, ndtr(-z2f), 0.0)
    both = np.where(finite2, _bvn_lower(-z1, -z2f, r12), 0.0)
    p = np.clip(p1 + p2 - both, 0.0, 1.0)
    return np.where(sep <= 0.0, np.maximum(p, 0.5), p)


def collision_probability(
    state: ChainState | ArrayLike,
    formation: Formation,
    sigma: float,
    *,
    pairs: ArrayLike | None = None,
    z_max: float = 8.0,
) -> tuple[FloatArray, IntArray]:
    """Closed-form probability that some non-neighbour bodies overlap, per time.

    Model: every handle has an independent ``N(0, σ² I₂)`` error. When two bodies are
    disjoint, a small perturbation makes them overlap when a vertex of one crosses
    the line of a face of the other (where it projects onto that face). Each such
    vertex–face distance ``g_k`` is a smooth function of the 4 handles of the pair;
    linearised, ``g_k ~ N(g_k⁰, σ²|∇g_k|²)``, so

    ``σ_eff,k = σ |∇g_k|``  and  ``P_k = Φ(−g_k⁰/σ_eff,k)``.

    The gradient is taken with respect to all 8 handle coordinates (central
    differences of the exact geometry), so it contains the lever arms: a corner
    ``e`` beyond its handle moves by ``(1 + e/L)δF − (e/L)δR`` across the face, and
    a face point at fraction ``λ`` between the other body's handles by
    ``(1 − λ)δF + λδR``; for two parallel bodies face to face this gives
    ``σ_eff = σ√((1 + ε)² + ε² + (1 − λ)² + λ²)`` with ``ε = e/L``. Parallel faces
    have *two* critical features (the two ends of the overlap of the faces); the
    pair probability is ``P(min(g_1, g_2) <= 0) = P_1 + P_2 − Φ₂(−z_1, −z_2; ρ)``
    with the correlation ``ρ`` of the two linearised gaps (bivariate normal by
    Owen's T). Other features are ignored. Across pairs the events are treated as
    independent: ``P = 1 − Π(1 − P_pair)``. Overlapping pairs (``sep <= 0``) get at
    least 1/2; for ``σ = 0`` the result is exactly 1 for overlap (touching included)
    and 0 otherwise.

    Parameters
    ----------
    state : ChainState or array_like of shape (T, H, 2)
    formation : Formation
    sigma : float
        Standard deviation of each position coordinate (m), >= 0.
    pairs : array_like of int, shape (M, 2), optional
        Only these pairs; default: pairs with separation below ``z_max·3σ``.
    z_max : float, default 8

    Returns
    -------
    p : ndarray, shape (T,)
    pair : ndarray of int, shape (T, 2)
        The pair with the largest probability (``(-1, -1)`` when none is near).

    Examples
    --------
    Bodies 0 and 2 of a folded chain, parallel and 5 cm apart:

    >>> f = Formation.uniform(3, 2.0, 0.3, 0.2)
    >>> folded = [[0.0, 0.0], [1.6, 0.0], [1.9, 0.35], [0.3, 0.35]]
    >>> for sigma in (0.01, 0.02, 0.04):
    ...     p, pair = collision_probability(folded, f, sigma)
    ...     print(sigma, p.round(4).tolist(), pair.tolist())
    0.01 [0.0007] [[0, 2]]
    0.02 [0.0876] [[0, 2]]
    0.04 [0.3597] [[0, 2]]
    """
    sigma = check_sigma(sigma)
    xy, tt, i, j, sep = _probability_pairs(state, formation, sigma, pairs, z_max)
    T = xy.shape[0]
    if sep is None:
        sep = pair_separation(xy, formation, i, j, tt)
    p = np.zeros(T)
    best = np.full((T, 2), -1, dtype=np.intp)
    if i.size == 0:
        return p, best
    hd = np.stack((xy[tt, i], xy[tt, i + 1], xy[tt, j], xy[tt, j + 1]), axis=-2)
    e = np.stack((formation.holes[i], formation.holes[j]), -1)
    h = np.stack((0.5 * formation.widths[i], 0.5 * formation.widths[j]), -1)
    require(
        Cost(
            bytes=hd.nbytes * 3 + 10_000.0 * min(i.size, PROBABILITY_BATCH),
            seconds=_PROBABILITY_SECONDS_PER_PAIR * i.size,
            what=f"the closed-form probability of {i.size:,} near pairs",
        ),
        "sigma" if pairs is None else "pairs",
    )
    pp = _pair_probability(hd, e, h, sigma, sep)
    log_q = np.zeros(T)
    np.add.at(log_q, tt, np.log1p(-np.where(pp < 1.0, pp, 0.0)))
    p = -np.expm1(log_q)
    p = np.where(np.bincount(tt[pp >= 1.0], minlength=T) > 0, 1.0, p)
    order = np.lexsort((-pp, tt))
    ut, first = np.unique(tt[order], return_index=True)
    sel = order[first]
    has = pp[sel] > 0
    best[ut[has], 0], best[ut[has], 1] = i[sel][has], j[sel][has]
    return p, best
