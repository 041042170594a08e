"""A proven upper bound on the probability that two bodies of a formation come within a margin.

Every handle has an independent ``N(0, σ² I₂)`` error and each body is rebuilt from
its two handles. :func:`collision_probability_bound` bounds, at every instant, the
probability that any two non-neighbour bodies overlap or come within ``margin``:
a union (Boole) over the pairs of a per-pair bound, plus the bounded probability of
everything it does not evaluate. The proof is in docs/model.md ("Collision
probability: the upper bound") and in the docstrings below;
:func:`coilpath.collision.probability.collision_probability_mc` is its check.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

# chdtr / chdtrc are the χ² CDF / survival function scipy.stats.chi2 evaluates (the same values), without
# importing scipy.stats (~0.3 s at start-up).
from scipy.special import chdtr, chdtrc, ndtr

from ..budget import Cost, require
from ..formation import Formation
from ..geometry import body_frames, sat_separation
from ..kinematics import ChainState
from . import _bound_kernel
from . import _grid as broad_phase
from .exact import FloatArray, IntArray, candidate_pairs, check_state
from .probability import check_margin, check_sigma

__all__ = ["FAR_PROBABILITY", "ProbabilityBound", "collision_probability_bound", "far_reach"]

_SQRT2 = math.sqrt(2.0)
#: Pairs beyond the broad phase's reach add at most this to the bound of every instant (they are
#: not evaluated: the reach is chosen so that their probability, all bodies together, is below it).
FAR_PROBABILITY = 1e-12
_BOUND_BATCH = 4096  # pairs per batch
# Upper sums over |v| (half-normal) and s (χ²₃): the directions of the handle differences other than
# the gap's own; a fine grid where the first-order z is below _FINE_Z, coarser ones further out
# (where every cell's term is far below 1e-14 anyway).
_FINE_Z, _COARSE_Z = 6.0, 10.0
_NEGLIGIBLE = 1e-16  # a pair whose cheap bound is below this is not refined


def _grid(v_edges, s_edges):
    v, s = np.asarray(v_edges, dtype=float), np.asarray(s_edges, dtype=float)
    tail = 2.0 * float(ndtr(-v[-1])) + float(chdtrc(3, s[-1]))
    return v, s, 2.0 * np.diff(ndtr(v)), np.diff(chdtr(3, s)), tail


_FINE = _grid(
    [0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0, 6.0, 8.0, 10.0],
    [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.5, 8.0, 10.0, 13.0, 17.0, 25.0, 40.0, 70.0, 110.0],
)
_COARSE = _grid([0.0, 1.0, 2.0, 3.0, 4.0, 5.5, 7.0, 10.0], [0, 2, 4, 7, 12, 20, 35, 60, 110])
_ROUGH = _grid([0.0, 2.0, 4.0, 5.5, 7.0, 10.0], [0, 4, 10, 25, 50, 110])
_PACKED = _bound_kernel.pack_grids((_FINE, _COARSE, _ROUGH))  # the three tiers, as the compiled sums take them
# The cheap bound's grid: χ²₄ cells (upper edges used) and the mass beyond.
_C4_EDGES = np.array([0.0, 1, 2, 3, 4, 5, 6, 8, 10, 12, 15, 19, 24, 30, 40, 55, 80, 120])
_C4_P = np.diff(chdtr(4, _C4_EDGES))
_C4_TAIL = float(chdtrc(4, _C4_EDGES[-1]))
_SQRT_C4 = np.sqrt(_C4_EDGES[1:])
_ETA = 0.5  # (v − b z)² <= (1 + 1/η) v² + (1 + η) b² z²
# Tests set this to compare the compiled upper sums with the numpy ones.
_FORCE_NUMPY = False
# Measured on the default turn (0.1 s steps, σ = 0.05 m), rounded up: per near pair, per body-time.
_BOUND_SECONDS_PER_PAIR = 2e-5
_BOUND_SECONDS_PER_BODY_TIME = 1e-6


@dataclass(frozen=True)
class ProbabilityBound:
    """Result of :func:`collision_probability_bound`.

    Attributes
    ----------
    bound : ndarray, shape (T,)
        Upper bound on P(some non-neighbour pair comes within ``margin_m``), per instant.
    pair : ndarray of int, shape (T, 2)
        The pair with the largest term at each instant (``(-1, -1)`` when none is near).
    pair_bound : ndarray, shape (T,)
        That pair's term.
    tail : ndarray, shape (T,)
        The part of ``bound`` that is not a pair's term: a body turned by more than the
        remainder's radius allows, and the pairs beyond the reach (``far``).
    far : float
        Added at every instant for the pairs beyond ``reach_m`` (<= :data:`FAR_PROBABILITY`).
    reach_m : float
        Pairs with nominal SAT separation (of the bodies grown by ``margin/2``) below this are
        evaluated one by one.
    sigma_m, margin_m : float
    """

    bound: FloatArray = field(repr=False)
    pair: IntArray = field(repr=False)
    pair_bound: FloatArray = field(repr=False)
    tail: FloatArray = field(repr=False)
    far: float
    reach_m: float
    sigma_m: float
    margin_m: float


def _chi2_tail(x: FloatArray, dof: int) -> FloatArray:
    """P(χ² > x) for an even number of degrees of freedom: e^(−x/2) Σ_{k < dof/2} (x/2)^k / k!."""
    h = 0.5 * np.asarray(x, dtype=float)
    term, total = np.ones_like(h), np.ones_like(h)
    for k in range(1, dof // 2):
        term = term * h / k
        total = total + term
    return np.exp(-h) * total


def far_reach(
    L: ArrayLike, kappa: ArrayLike, sigma: float, r_b: float, eps: float = FAR_PROBABILITY
) -> tuple[float, float]:
    """The broad phase's reach (m) and the probability it neglects (at most ``eps``), while every ``|W| <= r_b``.

    Every point of a perturbed body is within ``|V| + c|W|`` of its nominal place, ``V``
    the error of the midpoint of its handles (``N(0, σ²/2 I₂)``), ``W`` the difference of
    the two errors (``N(0, 2σ² I₂)``) and ``c = 1/2 + ξκ/L``: while ``|W| <= r_b < L`` the
    axis turns by ``|u' − u| <= |Δ| <= arcsin(|W|/L) <= ξ|W|/L`` (``ξ = arcsin(r_b/L)L/r_b``),
    and a corner is ``κ`` from the axis point it turns about.
    By Cauchy–Schwarz ``|V| + c|W| <= σ√(1/2 + 2c²)·χ₄``; two bodies whose nominal distance
    is ``d`` meet only if one of them moves by ``d/2``, so the pairs beyond ``d`` together
    have probability at most ``Σ_bodies P(χ²₄ > d²/(4σ²(1/2 + 2c²)))``.

    Parameters
    ----------
    L, kappa : array_like, shape (N,)
        Per body: handle distance (m) and lever ``√(e² + h²)`` (m).
    sigma : float
        > 0 (m).
    r_b : float
        The radius of the handle differences (m), ``0 < r_b < min(L)``.
    eps : float, default :data:`FAR_PROBABILITY`

    Returns
    -------
    reach : float
        m.
    neglected : float
        The bound on the neglected pairs' probability, <= ``eps``.

    Examples
    --------
    >>> reach, far = far_reach([1.65, 1.65], [0.313, 0.313], 0.05, 0.6)
    >>> round(reach, 3), far <= 1e-12
    (0.965, True)
    """
    L = np.asarray(L, dtype=float)
    c = 0.5 + np.arcsin(np.minimum(r_b / L, 1.0)) * np.asarray(kappa, dtype=float) / r_b
    s2 = 0.5 + 2.0 * c * c
    n = max(1, s2.size)
    lo, hi = 0.0, 4000.0  # x with n·P(χ²₄ > x) = eps, by bisection (60 halvings reach float resolution)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if n * _chi2_tail(mid, 4) > eps else (lo, mid)
    reach = 2.0 * sigma * math.sqrt(hi * float(s2.max(initial=0.5)))
    return reach, float(_chi2_tail(reach * reach / (4.0 * sigma * sigma * s2), 4).sum())


def _frames(F: FloatArray, R: FloatArray):
    D = F - R
    L = np.sqrt((D * D).sum(-1))
    u = D / L[..., None]
    return 0.5 * (F + R), D, L, u, np.stack((-u[..., 1], u[..., 0]), -1)


def _J(v: FloatArray) -> FloatArray:
    return np.stack((-v[..., 1], v[..., 0]), -1)


# Corner signs (axial, lateral) and face normals in a body's frame (u, Ju): ±Ju sides, ±u ends.
_S = np.array([1.0, 1.0, -1.0, -1.0])
_T = np.array([1.0, -1.0, 1.0, -1.0])
_FACE_U = np.array([0.0, 0.0, 1.0, -1.0])
_FACE_JU = np.array([1.0, -1.0, 0.0, 0.0])


def _corners(mid, D, u, ju, e, h):
    """The 4 corners ``(M, 4, 2)`` and their offsets ``o`` from the axis points ``mid ± D/2``."""
    o = _S[:, None] * e[:, None, None] * u[:, None, :] + _T[:, None] * h[:, None, None] * ju[:, None, :]
    return mid[:, None, :] + 0.5 * _S[:, None] * D[:, None, :] + o, o


def _facing(X, Y):
    """Per pair, the nominal gaps ``(M, 4)`` between X's nearest corner and each face line of Y (+Ju, −Ju, +u, −u)."""
    mX, DX, _, uX, jX, eX, hX, _ = X
    mY, _, LY, uY, jY, eY, hY, _ = Y
    a, _ = _corners(mX, DX, uX, jX, eX, hX)
    along = np.einsum("md,mkd->mk", uY, a - mY[:, None, :])
    across = np.einsum("md,mkd->mk", jY, a - mY[:, None, :])
    end = 0.5 * LY + eY
    return np.stack((across.min(1) - hY, -across.max(1) - hY, along.min(1) - end, -along.max(1) - end), axis=1)


def _face_features(X, Y, r_b, face):
    """The 4 corners of body X against one face line of body Y (moving with Y), per pair.

    ``X`` and ``Y`` are ``(mid, D, L, u, ju, e, h, kappa)``. Given the handle
    differences ``W``, the signed distance of corner ``a'`` to face line ``k'`` is
    ``Y_noise + G(W)``, ``Y_noise ~ N(0, σ²)`` exactly (the midpoints' errors along the
    turned normal); ``G(W) >= g0 + Γ·W − c|W|²`` while each ``|W| <= r_b``.
    ``face (M,)`` indexes Y's faces (+Ju, −Ju, +u, −u). Returns ``g0, |Γ|, c``, each (M, 1, 4 corners).
    """
    mX, DX, LX, uX, jX, eX, hX, kX = X
    mY, DY, LY, uY, jY, eY, hY, _ = Y
    fu, fj = _FACE_U[face][:, None], _FACE_JU[face][:, None]  # (M, 1)
    n = fu[..., None] * uY[:, None, :] + fj[..., None] * jY[:, None, :]  # (M, 1, 2)
    off = np.where(fu != 0, eY[:, None], hY[:, None])  # (M, 1)
    a, o = _corners(mX, DX, uX, jX, eX, hX)  # (M, 4 corners, 2)
    # Reference point P = mid_Y + μ D_Y on Y's axis: the corner's foot for a side face, the handle for an end.
    foot = np.einsum("md,mkd->mk", uY, a - mY[:, None, :]) / LY[:, None]
    mu = np.where(fu[..., None] != 0, 0.5 * fu[..., None], foot[:, None, :])  # (M, 1, 4)
    rel = a[:, None, :, :] - mY[:, None, None, :] - mu[..., None] * DY[:, None, None, :]
    d = np.einsum("mfd,mfkd->mfk", n, rel)
    tau = np.einsum("mfd,mfkd->mfk", _J(n), rel)
    g0 = d - off[..., None]
    jo = _J(o)  # (M, 4 corners, 2)
    gx = (
        0.5 * _S[None, None, :, None] * n[:, :, None, :]
        + (np.einsum("mfd,mkd->mfk", n, jo) / LX[:, None, None])[..., None] * jX[:, None, None, :]
    )
    gy = (tau / LY[:, None, None])[..., None] * jY[:, None, None, :] - mu[..., None] * n[:, :, None, :]
    gamma = np.sqrt((gx * gx).sum(-1) + (gy * gy).sum(-1))
    # Remainder |G − g0 − Γ·W| <= cX|W_X|² + cY|W_Y|² while |W_X|, |W_Y| <= r_b (docs/model.md).
    gX, gY = (LX - r_b)[:, None, None], (LY - r_b)[:, None, None]
    xiX = (np.arcsin(r_b / LX) * LX / r_b)[:, None, None]
    lever = 0.5 + kX[:, None, None] * xiX / LX[:, None, None]  # |b_X| <= lever·|W_X|
    side = np.where(fj != 0, 0.5, 1.0)[..., None]  # W∥·W⊥ <= |W|²/2 on a side face
    cross = 0.5 * lever / gY
    cX = kX[:, None, None] * np.sqrt(0.25 / gX**4 + 1.0 / (LX[:, None, None] ** 2 * gX**2)) + cross
    # (1 − cos Δ)|n·b| <= (Δ_max/2)|Δ||b|: the third-order term as a quadratic one.
    dmax = np.arcsin(r_b / LY)[:, None, None]  # the largest turn while |W_Y| <= r_b
    third = 0.5 * dmax * dmax / r_b  # = (Δ_max/2)·ξ_Y/L_Y
    cX = cX + third * 0.5 * lever
    cY = (
        np.abs(d) / (2.0 * gY * gY)
        + third * (0.5 * lever + np.abs(mu))
        + np.abs(tau) / (LY[:, None, None] * gY)
        + side * np.abs(mu) / gY
        + cross
    )
    return g0, gamma, np.maximum(cX, cY)


def _upper_sum(g0, gamma, c, sigma, grid):
    """Rigorous upper bound of ``P(y − b w <= a + k(w² + s))``, y, w ~ N(0, 1), s ~ χ²₃, all independent.

    Here ``a = −g0/σ``, ``b = √2|Γ|``, ``k = 2σc``. In the rotated variables
    ``z = (y − b w)/β`` and ``v = (b y + w)/β`` (``β = √(1 + b²)``, independent standard
    normals) ``w² <= ((1 + 1/η) v² + (1 + η) b² z²)/β²``, so the event lies in
    ``{β z − κ z² <= R}`` with ``κ = k(1 + η) b²/β²`` and ``R = a + k s + k(1 + 1/η) v²/β²``:
    ``z <= z₁`` or ``z >= z₂`` (the roots), probability ``Φ(z₁) + Φ(−z₂)``, which grows
    with ``R``. Summed over cells of ``|v|`` and ``s`` at their upper edges, plus the
    mass beyond the grid. Where numba is installed the compiled per-pair sums
    (:func:`coilpath.collision._bound_kernel.pair_sums`, the same sums to rounding) run instead.
    """
    v_edges, s_edges, v_p, s_p, tail = grid
    b2 = 2.0 * gamma * gamma
    beta2 = 1.0 + b2
    beta = np.sqrt(beta2)
    k = 2.0 * sigma * c
    kap = k * (1.0 + _ETA) * b2 / beta2
    R = (-g0 / sigma)[:, None, None] + (
        k[:, None, None] * s_edges[None, None, 1:]
        + (k * (1.0 + 1.0 / _ETA) / beta2)[:, None, None] * (v_edges[None, 1:, None] ** 2)
    )
    disc = beta2[:, None, None] - 4.0 * kap[:, None, None] * R
    root = np.sqrt(np.maximum(disc, 0.0))
    p = ndtr(2.0 * R / (beta[:, None, None] + root))  # Φ(z₁), z₁ the smaller root
    # Φ(−z₂) with z₂ >= β/(2κ): only where that can be above float's smallest value (z₂ < 38).
    far = np.nonzero(2.0 * kap * 38.0 > beta)[0]
    if far.size:
        z2 = (beta[far, None, None] + root[far]) / (2.0 * kap[far, None, None])
        p[far] += ndtr(-z2)
    p = np.where(disc > 0, np.minimum(p, 1.0), 1.0)
    return (p @ s_p) @ v_p + tail


def _cheap_bound(sep, cA, cB, sigma):
    """``P(Y + √2(c_A χ_A + c_B χ_B) >= sep/σ)``, bounded by an upper sum over χ²₄ (docs/model.md)."""
    beta = math.sqrt(2.0) * np.sqrt(cA * cA + cB * cB)
    if _bound_kernel.AVAILABLE and not _FORCE_NUMPY:
        return _bound_kernel.cheap_bound(sep, beta, sigma, _SQRT_C4, _C4_P, _C4_TAIL)
    z = sep[:, None] / sigma - beta[:, None] * np.sqrt(_C4_EDGES[None, 1:])
    return np.minimum(ndtr(-z) @ _C4_P + _C4_TAIL, 1.0)


def _pair_bounds(xy, tt, i, j, e, h, kappa, sigma, r_b, sep):
    """Per pair: the cheap bound, or (when it is not negligible) the better of it and the face-line bound."""
    mA, DA, LA, uA, jA = _frames(xy[tt, i], xy[tt, i + 1])
    mB, DB, LB, uB, jB = _frames(xy[tt, j], xy[tt, j + 1])
    # While |W| <= r_b a corner turns about its axis point by at most |u' − u| <= ξ|W|/L (ξ = arcsin(ρ)/ρ, ρ = r_b/L).
    cA = 0.5 + np.arcsin(r_b / LA) * kappa[i] / r_b
    cB = 0.5 + np.arcsin(r_b / LB) * kappa[j] / r_b
    best = _cheap_bound(sep, cA, cB, sigma)
    sel = np.nonzero(best > _NEGLIGIBLE)[0]
    if sel.size == 0:
        return best
    A = (mA[sel], DA[sel], LA[sel], uA[sel], jA[sel], e[i[sel]], h[i[sel]], kappa[i[sel]])
    B = (mB[sel], DB[sel], LB[sel], uB[sel], jB[sel], e[j[sel]], h[j[sel]], kappa[j[sel]])
    if _bound_kernel.AVAILABLE and not _FORCE_NUMPY:
        # The same terms and sums, compiled per pair; a pair whose partial sum passes its cheap bound stops
        # there (the min below is the cheap bound either way).
        g0, gamma, c, z = _bound_kernel.corner_terms(A, B, r_b, sigma)
        out = _bound_kernel.pair_sums(g0, gamma, c, z, best[sel], sigma, _ETA, _FINE_Z, _COARSE_Z, _PACKED)
        best[sel] = np.minimum(best[sel], out)
        return best
    # One face of each body: the one facing the other body best (any face gives a valid bound).
    fB, fA = np.argmax(_facing(A, B), axis=1), np.argmax(_facing(B, A), axis=1)
    g0, gamma, c = (
        np.concatenate(v, axis=1)
        for v in zip(_face_features(A, B, r_b, fB), _face_features(B, A, r_b, fA), strict=True)
    )  # (S, 2 faces, 4 corners)
    z = g0 / (sigma * np.sqrt(1.0 + 2.0 * gamma * gamma))
    face = np.argmin(ndtr(-z).sum(-1), axis=1)  # the better face by the first-order terms
    m = np.arange(sel.size)
    g0, gamma, c = g0[m, face], gamma[m, face], c[m, face]  # (S, 4)
    zf = z[m, face].ravel()
    out = np.empty(zf.size)
    tiers = ((zf < _FINE_Z, _FINE), ((zf >= _FINE_Z) & (zf < _COARSE_Z), _COARSE), (zf >= _COARSE_Z, _ROUGH))
    for mask, grid in tiers:
        if mask.any():
            out[mask] = _upper_sum(g0.ravel()[mask], gamma.ravel()[mask], c.ravel()[mask], sigma, grid)
    out = out.reshape(-1, 4).sum(-1)
    best[sel] = np.minimum(best[sel], out)
    return best


def collision_probability_bound(
    state: ChainState | ArrayLike,
    formation: Formation,
    sigma: float,
    *,
    margin: float = 0.0,
) -> ProbabilityBound:
    """A proven upper bound on P(some non-neighbour pair comes within ``margin``), per instant.

    Every handle has an independent ``N(0, σ² I₂)`` error and each body is rebuilt
    from its two handles (as :func:`collision_probability_mc` does). The bound is
    proved step by step in docs/model.md ("Collision probability: the upper bound"):

    1. *Margin.* Two bodies with SAT separation ``<= margin`` overlap once each is
       grown by ``margin/2`` on every side (every SAT gap shrinks by ``>= margin``).
    2. *One face line.* Overlapping rectangles overlap in projection on every axis
       of either, so for each of the 8 faces of the pair some corner of the other
       body lies on the inner side of that face's (moving) line: ``P(overlap) <=
       Σ_corners P(corner beyond face line)`` for every face; the smallest is kept.
    3. *Exact in the midpoints, bounded in the turns.* A body's error is its midpoint
       error ``V`` plus its handle difference ``W``; given the ``W`` of both bodies the
       corner's distance to the face line is exactly ``N(G(W), σ²)``, and
       ``G(W) >= g0 + Γ·W − c|W|²`` while each ``|W| <= r_b`` (``r_b = min(L_min/2,
       2σ√(ln 10¹⁶))``, ``c`` from the lever arms, docs/model.md). The expectation over
       ``W`` is bounded by an upper sum over a grid of the gradient's direction and the
       χ²₃ rest; a cheaper per-pair bound along the nominal separating axis is used where
       it is smaller or negligible.
    4. *Union.* Over all near pairs (Boole's inequality, no independence assumed),
       plus ``N e^(−r_b²/4σ²)`` for any body's ``|W| > r_b`` and the pairs beyond the
       reach (:func:`far_reach`, <= :data:`FAR_PROBABILITY`), at every instant.

    For ``σ = 0`` the result is exactly the contact test: 1 where two (grown) bodies
    overlap or touch (``sep <= 0`` for ``margin = 0``), else 0.

    Parameters
    ----------
    state : ChainState or array_like, shape (T, H, 2)
        Handle positions (m) at T instants.
    formation : Formation
    sigma : float
        Standard deviation of each handle coordinate (m), >= 0.
    margin : float, default 0
        Clearance (m), >= 0, below which two bodies count as colliding.

    Returns
    -------
    ProbabilityBound

    Examples
    --------
    Bodies 0 and 2 of a folded chain, parallel and 5 cm apart; the Monte Carlo value
    (20 000 samples) is 0.0886 ± 0.0020 at σ = 0.02 m:

    >>> f = Formation.uniform(3, 2.0, 0.3, 0.2)
    >>> folded = [[0.0, 0.0], [1.6, 0.0], [1.9, 0.35], [0.3, 0.35]]
    >>> b = collision_probability_bound(folded, f, 0.02)
    >>> round(float(b.bound[0]), 4), b.pair.tolist()
    (0.1474, [[0, 2]])
    >>> collision_probability_bound(folded, f, 0.0).bound.tolist()
    [0.0]
    """
    sigma = check_sigma(sigma)
    margin = check_margin(margin)
    xy = check_state(state, formation)
    T, N = xy.shape[0], formation.n_bodies
    d = xy[:, :-1, :] - xy[:, 1:, :]
    L = np.sqrt((d * d).sum(-1)).min(axis=0)
    e, h = formation.holes + 0.5 * margin, 0.5 * formation.widths + 0.5 * margin
    kappa = np.sqrt(e * e + h * h)
    # The radius of every body's handle difference: half the shortest link, or where e^(−r²/4σ²) is 1e-16.
    r_b = min(0.5 * float(L.min(initial=np.inf)), 2.0 * sigma * math.sqrt(math.log(1e16)))
    reach, far = far_reach(L, kappa, sigma, r_b) if sigma > 0 else (0.0, 0.0)
    require(
        Cost(seconds=_BOUND_SECONDS_PER_BODY_TIME * T * N, what=f"the near pairs of {T:,} times × {N:,} bodies"),
        "state",
    )
    c, u, a, hw = body_frames(xy, formation)
    a, hw = a + 0.5 * margin, hw + 0.5 * margin
    if not _FORCE_NUMPY:  # the same pairs and separations, compiled (collision._grid)
        tt, i, j, sep = broad_phase.candidate_separations(c, u, a, hw, _SQRT2 * reach)
    else:
        tt, i, j = candidate_pairs(c, np.sqrt(a * a + hw * hw), _SQRT2 * reach)
        sep = sat_separation(c[tt, i], u[tt, i], a[tt, i], hw[i], c[tt, j], u[tt, j], a[tt, j], hw[j])
    keep = sep < reach if sigma > 0 else sep <= 0.0
    tt, i, j, sep = tt[keep], i[keep], j[keep], sep[keep]
    pair = np.full((T, 2), -1, dtype=np.intp)
    pb = np.zeros(T)
    if sigma == 0.0:
        pair[tt, 0], pair[tt, 1], pb[tt] = i, j, 1.0
        bound = (np.bincount(tt, minlength=T) > 0).astype(float)
        return ProbabilityBound(bound, pair, pb, np.zeros(T), 0.0, 0.0, 0.0, margin)
    require(
        Cost(
            bytes=60_000.0 * min(i.size, _BOUND_BATCH),
            seconds=_BOUND_SECONDS_PER_PAIR * i.size,
            what=f"the probability bound of {i.size:,} near pairs",
        ),
        "sigma",
    )
    term = np.zeros(i.size)
    for k in range(0, i.size, _BOUND_BATCH):
        sl = slice(k, k + _BOUND_BATCH)
        term[sl] = _pair_bounds(xy, tt[sl], i[sl], j[sl], e, h, kappa, sigma, r_b, sep[sl])
    # Any body's handle difference may exceed r_b: e^(−r_b²/4σ²) once per body and instant.
    tail = np.full(T, min(N * math.exp(-0.25 * r_b * r_b / (sigma * sigma)) + far, 1.0))
    bound = np.minimum(np.bincount(tt, term, minlength=T) + tail, 1.0)
    order = np.lexsort((-term, tt))
    ut, first = np.unique(tt[order], return_index=True)
    sel = order[first]
    pair[ut, 0], pair[ut, 1], pb[ut] = i[sel], j[sel], term[sel]
    return ProbabilityBound(bound, pair, pb, tail, far, reach, sigma, margin)
