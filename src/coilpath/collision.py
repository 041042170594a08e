"""Collision model: body rectangles, exact signed separation, clearance, point sets, probability.

Bodies are rectangles. Body ``k`` joins handle ``k`` (front, ``F``) and handle ``k + 1``
(rear, ``R``); its rectangle reaches the hole offset ``e`` beyond each handle along
the body axis ``u = (F − R)/|F − R|`` and ``w/2`` to each side. Only bodies whose
indices differ by at least 2 can collide (hinged neighbours share a handle).

Exact test
    The separating-axis test (SAT) on the four edge normals of two rectangles gives
    the *signed separation*

    ``sep = max over the 4 axes n of  max(min_B n·y − max_A n·x,  min_A n·x − max_B n·y)``.

    ``sep > 0``: the rectangles are disjoint; ``sep`` is the gap along the best axis,
    a lower bound on the Euclidean distance ``δ`` and exact when the closest features
    are a vertex and a face (always ``δ/√2 <= sep <= δ``, see :func:`separation`).
    ``sep < 0``: they overlap and ``−sep`` is the penetration depth (the minimum
    translation distance). ``sep = 0``: they touch. ``sep`` is a continuous
    (piecewise smooth) function of the corners.

Broad phase
    Two rectangles whose centres are further apart than the sum of their
    half-diagonals plus ``√2·horizon`` are at Euclidean distance ``>= √2·horizon``
    and hence at separation ``>= horizon``. :func:`clearance` finds the candidate
    pairs with one k-d tree over the points ``(t_index·BIG, x, y)`` of a batch of
    times (about 2¹⁵ bodies × times, so the tree and its pairs stay cache-sized)
    and evaluates the exact separation only on them, so the clearance *saturated at
    the horizon* is exact: ``value = min(horizon, min over all non-neighbour pairs
    of sep)``. :func:`clearance_chunked` also simulates in time chunks, so memory
    stays bounded for large formations (10,000 bodies × 1,000 steps: 24 s, 0.7 GiB).

Point-set model (the paper's, Section III)
    A grid of points in each body, rotated into the other body's frame by the unit
    quaternion rotation about z (the paper's eq. (10) restricted to
    ``q = (cos φ/2, 0, 0, sin φ/2)``), then a point-in-rectangle test, after the
    paper's centre-distance pre-check. See :func:`pointset_overlap` and
    :func:`pointset_contact`.

Collision probability
    Independent isotropic Gaussian errors ``N(0, σ² I)`` on every handle.
    :func:`collision_probability_mc` samples them (seeded, reproducible) and tests
    overlap exactly (or with point sets); :func:`collision_probability` is the closed
    form from linearised vertex–face gaps (see its docstring).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree
from scipy.special import ndtr, owens_t

from .budget import Cost, require
from .checks import check_array, check_finite, check_int, check_positive
from .errors import CoilpathError, InputError
from .formation import Formation
from .kinematics import ChainState, _count_arg, format_count, placement_cost, simulate
from .paths import CompositePath

__all__ = [
    "DEFAULT_HORIZON",
    "Clearance",
    "PairSeparations",
    "PointsetContact",
    "PointsetGrid",
    "body_corners",
    "body_frames",
    "candidate_pairs",
    "clearance",
    "clearance_all_pairs",
    "clearance_chunked",
    "clearance_cost",
    "collision_probability",
    "collision_probability_mc",
    "pair_separation",
    "pointset_contact",
    "pointset_grid",
    "pointset_overlap",
    "quaternion_z_rotation",
    "rectangle_params",
    "separation",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: Default saturation level of :func:`clearance` (m): separations at or above it are reported as it.
DEFAULT_HORIZON = 0.5
_SQRT2 = math.sqrt(2.0)
#: Bodies × times per batch of :func:`clearance`: the k-d tree (and its ~10 candidate
#: pairs per body on a dense coil) then stays cache-sized; bigger batches are slower.
_BATCH_BODY_TIMES = 1 << 15
#: Candidate pairs per batch of the exact separation (its temporaries stay in L2 cache).
_NARROW_BATCH = 1 << 14
#: Handles × times simulated at once by :func:`clearance_chunked` (0.7 GiB peak RSS at 10,000 bodies).
_KINEMATIC_HANDLE_TIMES = 1 << 22
#: Pairs per batch of the closed-form collision probability (its gradients are 2 KiB a pair).
_PROBABILITY_BATCH = 4096
# Throughput of clearance(), measured (wall time, tracemalloc) on the 2-core Xeon of
# docs/performance.md for 301 × 223, 100 × 2,000 and 20 × 10,000 bodies × times at
# horizons 0.5 and 2 m (1.9–5.1 µs and 330–1,430 B per body-time of a batch), and
# all pairs (86 ns per pair-time), rounded up:
_CLEARANCE_SECONDS_PER_BODY_TIME = 2e-6  # plus the next, per metre of horizon
_CLEARANCE_SECONDS_PER_BODY_TIME_M = 1.5e-6
_CLEARANCE_SECONDS_PER_PAIR_TIME = 1e-7  # exact separation of one pair at one time
_CLEARANCE_BYTES_PER_BODY_TIME = 400.0  # plus the next, per metre of horizon (up to 10 m)
_CLEARANCE_BYTES_PER_BODY_TIME_M = 600.0
# Collision probability: closed form per near pair, Monte Carlo per pair and sample
# (46–75 µs and 0.24–0.4 µs measured on the default trajectory at sigma 0.01–0.05 m).
_PROBABILITY_SECONDS_PER_PAIR = 8e-5
_MC_SECONDS_PER_PAIR_SAMPLE = 5e-7


# ----------------------------------------------------------------------------------------------
# Rectangles
# ----------------------------------------------------------------------------------------------


def _handles_xy(state: ChainState | ArrayLike) -> FloatArray:
    if isinstance(state, ChainState):
        xy = state.xy
        if xy.ndim < 2 or xy.shape[-1] != 2:
            raise InputError("state.xy", "an array of handle positions of shape (..., H, 2)", xy.shape)
        if xy.size and not np.isfinite(xy).all():
            raise InputError("state.xy", "finite handle positions (m)", float(xy[~np.isfinite(xy)].flat[0]))
        return xy
    xy = check_array("state", state, last=2)
    if xy.ndim < 2:
        raise InputError("state", "an array of handle positions of shape (..., H, 2)", f"shape {xy.shape}")
    return xy


def _check_handles(xy: FloatArray, formation: Formation) -> None:
    if not isinstance(formation, Formation):
        raise InputError("formation", "a Formation", type(formation).__name__)
    if xy.shape[-2] != formation.n_handles:
        raise InputError(
            "state.xy",
            f"{formation.n_handles} handles (the formation's N + 1), got shape {xy.shape}",
            xy.shape[-2],
        )


def body_frames(
    state: ChainState | ArrayLike, formation: Formation
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Centre, axis, half-length and half-width of every body rectangle.

    Parameters
    ----------
    state : ChainState or array_like of shape (..., H, 2)
        Handle positions (m); ``H = N + 1``.
    formation : Formation

    Returns
    -------
    centre : ndarray, shape (..., N, 2)
        Rectangle centres (m): the midpoint of the two handles.
    axis : ndarray, shape (..., N, 2)
        Unit body axes, rear handle to front handle.
    half_length : ndarray, shape (..., N)
        ``|F − R|/2 + e`` (m); equals ``l/2`` when the handles are a link apart.
    half_width : ndarray, shape (N,)
        ``w/2`` (m).
    """
    xy = _handles_xy(state)
    _check_handles(xy, formation)
    front, rear = xy[..., :-1, :], xy[..., 1:, :]
    d = front - rear
    dist = np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2)
    if np.any(dist <= 0):
        raise CoilpathError("a body has coincident handles: its axis is undefined")
    axis = d / dist[..., None]
    return 0.5 * (front + rear), axis, 0.5 * dist + formation.holes, 0.5 * formation.widths


def rectangle_params(corners: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Centre, unit axis (along edge 0→1), half-length and half-width of rectangles from corners.

    Parameters
    ----------
    corners : array_like, shape (..., 4, 2)
        Corners in order around the rectangle (either sense).

    Returns
    -------
    centre (..., 2), axis (..., 2), half_length (...), half_width (...)
    """
    c = check_array("corners", corners, last=2)
    if c.shape[-2:] != (4, 2):
        raise InputError("corners", "an array of shape (..., 4, 2)", c.shape)
    e1 = c[..., 1, :] - c[..., 0, :]
    e2 = c[..., 2, :] - c[..., 1, :]
    n1 = np.sqrt(e1[..., 0] ** 2 + e1[..., 1] ** 2)
    n2 = np.sqrt(e2[..., 0] ** 2 + e2[..., 1] ** 2)
    if np.any(n1 <= 0) or np.any(n2 <= 0):
        raise InputError("corners", "rectangles with edges of positive length", "a degenerate rectangle")
    return 0.5 * (c[..., 0, :] + c[..., 2, :]), e1 / n1[..., None], 0.5 * n1, 0.5 * n2


def body_corners(state: ChainState | ArrayLike, formation: Formation) -> FloatArray:
    """World corners of every body at every time.

    Parameters
    ----------
    state : ChainState or array_like of shape (T, H, 2)
    formation : Formation

    Returns
    -------
    ndarray, shape (T, N, 4, 2)
        Counter-clockwise: front-left, rear-left, rear-right, front-right (m), where
        "left" is to the left of the axis pointing from the rear handle to the front one.
    """
    c, u, a, h = body_frames(state, formation)
    n = np.stack((-u[..., 1], u[..., 0]), axis=-1)
    au, hn = a[..., None] * u, h[..., None] * n
    return np.stack((c + au + hn, c - au + hn, c - au - hn, c + au - hn), axis=-2)


def _sep_kernel(cA, uA, aA, hA, cB, uB, aB, hB):
    """SAT signed separation of rectangles (c, u, a, h); every argument broadcasts.

    With ``cos = uA·uB`` and ``sin = uA×uB`` the projection half-extent of B on A's
    axis is ``aB|cos| + hB|sin|`` and on A's normal ``aB|sin| + hB|cos|`` (and
    symmetrically), so each of the four axis gaps is ``|Δc·n| − extents``.
    """
    dx = cB[..., 0] - cA[..., 0]
    dy = cB[..., 1] - cA[..., 1]
    uax, uay = uA[..., 0], uA[..., 1]
    ubx, uby = uB[..., 0], uB[..., 1]
    cs = np.abs(uax * ubx + uay * uby)
    sn = np.abs(uax * uby - uay * ubx)
    g1 = np.abs(dx * uax + dy * uay) - aA - aB * cs - hB * sn
    g2 = np.abs(dy * uax - dx * uay) - hA - aB * sn - hB * cs
    g3 = np.abs(dx * ubx + dy * uby) - aB - aA * cs - hA * sn
    g4 = np.abs(dy * ubx - dx * uby) - hB - aA * sn - hA * cs
    return np.maximum(np.maximum(g1, g2), np.maximum(g3, g4))


def separation(A: ArrayLike, B: ArrayLike) -> FloatArray:
    """Signed separating-axis separation of two batches of rectangles.

    Parameters
    ----------
    A, B : array_like, shape (..., 4, 2)
        Rectangle corners in order around each rectangle (m); the batch shapes broadcast.

    Returns
    -------
    ndarray, shape (...)
        Signed separation (m): the largest gap between the projections of A and B over
        the four edge normals. Positive: disjoint, and the value is a lower bound on the
        Euclidean distance ``δ``, exact along the separating axis (``= δ`` when the
        closest features are a vertex and a face; ``>= δ/√2`` always). Negative: they
        overlap by that much along the best axis (penetration depth). Exactly zero
        when they touch.

    Notes
    -----
    Why ``sep >= δ/√2``: if the closest points are vertices ``a*``, ``b*`` with
    direction ``d``, then ``d`` lies in A's normal cone at ``a*`` (between its two
    perpendicular edge normals, at angle ``θ`` from one of them) and ``−d`` in B's
    (angle ``φ``); the edge normal of the body with the larger of the two angles
    gives a gap ``>= δ max(cos φ, sin θ) >= δ/√2``.
    """
    ra, rb = rectangle_params(A), rectangle_params(B)
    try:
        np.broadcast_shapes(ra[2].shape, rb[2].shape)
    except ValueError:
        raise InputError("B", f"rectangles whose batch shape broadcasts with A's {ra[2].shape}", rb[2].shape) from None
    return _sep_kernel(*ra, *rb)


# ----------------------------------------------------------------------------------------------
# Broad phase and clearance
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PairSeparations:
    """Exact separations of the broad-phase candidate pairs.

    Attributes
    ----------
    t_index : ndarray of int, shape (M,)
        Time index of each candidate.
    i, j : ndarray of int, shape (M,)
        Body indices, ``j - i >= 2``.
    sep : ndarray, shape (M,)
        Signed separation (m).
    """

    t_index: IntArray
    i: IntArray
    j: IntArray
    sep: FloatArray


def _candidates_flat(c: FloatArray, r: FloatArray, reach: float, min_gap: int) -> tuple[IntArray, IntArray]:
    """Broad phase on centres ``c (T, N, 2)``: flat indices ``t·N + i`` and ``t·N + j``, ``j − i >= min_gap``.

    See :func:`candidate_pairs`. The k-d tree's pairs come out with the first flat
    index the smaller one, and the time shift keeps every pair within one time, so
    ``j − i`` is the difference of the flat indices and no division is needed to
    drop neighbours.
    """
    T, N = c.shape[0], c.shape[1]
    empty = np.empty(0, dtype=np.intp)
    if N < min_gap + 1 or T == 0:
        return empty, empty.copy()
    r_body = r.max(axis=0)
    r_typ = float(np.median(r_body))
    big = r_body > 1.25 * r_typ
    has_big = bool(big.any())
    r_small = float(r_body[~big].max())
    q = 2.0 * r_small + reach
    q_big = float(r_body.max()) + float(r_body.max()) + reach
    span = float(np.ptp(c[..., 0]))
    shift = span + 2.0 * q_big + 1.0
    pts = c.reshape(-1, 2).copy()
    if T > 1:
        pts[:, 0] += np.repeat(np.arange(T, dtype=float) * shift, N)
    tree = cKDTree(pts, balanced_tree=False, compact_nodes=False, leafsize=16)
    pairs = tree.query_pairs(q, output_type="ndarray")
    lo, hi = pairs[:, 0], pairs[:, 1]  # lo < hi (query_pairs' own order)
    keep = (hi - lo) >= min_gap
    if has_big:
        keep &= ~big[lo % N] & ~big[hi % N]
    lo, hi = lo[keep], hi[keep]
    if has_big:
        bidx = np.flatnonzero(big)
        flat_big = (np.arange(T)[:, None] * N + bidx[None, :]).ravel()
        sub = cKDTree(pts[flat_big], balanced_tree=False, compact_nodes=False)
        sdm = sub.sparse_distance_matrix(tree, q_big, output_type="ndarray")
        fa, fb = flat_big[sdm["i"]], sdm["j"].astype(np.intp)
        ok = (np.abs(fa - fb) >= min_gap) & (~big[fb % N] | (fa < fb))
        fa, fb = fa[ok], fb[ok]
        lo = np.concatenate((lo, np.minimum(fa, fb)))
        hi = np.concatenate((hi, np.maximum(fa, fb)))
    return lo.astype(np.intp, copy=False), hi.astype(np.intp, copy=False)


def candidate_pairs(
    centre: ArrayLike, radius: ArrayLike, reach: float = 0.0, *, min_gap: int = 2
) -> tuple[IntArray, IntArray, IntArray]:
    """Broad phase: body pairs whose circumscribed circles, grown by ``reach``, intersect.

    One k-d tree over the points ``(x + t·BIG, y)`` of all times, so no loop over
    time. Bodies much larger than the typical one (e.g. a long lead) are queried
    separately, so they do not inflate the search radius of all the others. The
    cost is about linear in bodies × times (a tree over ``T·N`` points, and a number
    of pairs proportional to it for a formation of bounded density); for large
    ``T·N`` call it on time batches, as :func:`clearance` does.

    Parameters
    ----------
    centre : array_like, shape (T, N, 2)
        Body centres (m).
    radius : array_like, shape (N,) or (T, N)
        Half-diagonals (m).
    reach : float, default 0
        Extra centre distance (m), >= 0.
    min_gap : int, default 2
        Only pairs with ``j - i >= min_gap`` (neighbours share a hinge).

    Returns
    -------
    t_index, i, j : ndarray of int, shape (M,)
        With ``i < j`` and ``|c_i − c_j| < r_i + r_j + reach`` at time ``t_index``,
        in no particular order.
    """
    c = check_array("centre", centre, ndim=3, last=2)
    T, N = c.shape[0], c.shape[1]
    r = check_array("radius", radius, ndim=(1, 2))
    if r.size and r.min() < 0:
        raise InputError("radius", ">= 0 m", float(r.min()))
    try:
        r = np.broadcast_to(r, (T, N))
    except ValueError:
        raise InputError("radius", f"shape ({N},) or ({T}, {N})", f"shape {r.shape}") from None
    reach = check_finite("reach", reach)
    if reach < 0:
        raise InputError("reach", ">= 0 m", reach)
    min_gap = check_int("min_gap", min_gap, 1)
    lo, hi = _candidates_flat(c, r, reach, min_gap)
    tt = lo // N if N else lo
    i = lo - tt * N
    return tt, i, hi - tt * N


def pair_separation(
    state: ChainState | ArrayLike,
    formation: Formation,
    i: ArrayLike,
    j: ArrayLike,
    t_index: ArrayLike | None = None,
) -> FloatArray:
    """Exact signed separation of bodies ``i`` and ``j``.

    Parameters
    ----------
    state : ChainState or array_like of shape (T, H, 2)
    formation : Formation
    i, j : array_like of int, shape (M,)
        Body indices.
    t_index : array_like of int, shape (M,), optional
        Time index of each pair; if omitted, every pair at every time (result (T, M)).

    Returns
    -------
    ndarray, shape (M,) or (T, M)
        Separation (m).
    """
    c, u, a, h = body_frames(state, formation)
    i = _indices("i", i, formation.n_bodies)
    j = _indices("j", j, formation.n_bodies)
    if i.shape != j.shape:
        raise InputError("j", f"one body per entry of i, shape {i.shape}", f"shape {j.shape}")
    if t_index is None:
        return _sep_kernel(c[:, i], u[:, i], a[:, i], h[i], c[:, j], u[:, j], a[:, j], h[j])
    tt = _indices("t_index", t_index, c.shape[0])
    if tt.shape != i.shape:
        raise InputError("t_index", f"one time index per pair, shape {i.shape}", f"shape {tt.shape}")
    return _sep_kernel(c[tt, i], u[tt, i], a[tt, i], h[i], c[tt, j], u[tt, j], a[tt, j], h[j])


def _indices(field: str, value: ArrayLike, n: int) -> IntArray:
    """Integer indices in ``[0, n)``, 1-D (bools and fractions refused)."""
    a = np.asarray(value)
    if a.dtype.kind not in "iu" and not (a.dtype.kind == "f" and a.size and np.all(np.mod(a, 1) == 0)):
        if a.size or a.dtype.kind not in "if":
            raise InputError(field, f"integer indices in [0, {n - 1}]", value)
    a = np.atleast_1d(a).astype(np.intp)
    if a.ndim != 1:
        raise InputError(field, "a 1-D array of indices", f"shape {a.shape}")
    if a.size and (a.min() < 0 or a.max() >= n):
        raise InputError(field, f"integer indices in [0, {n - 1}]", int(a.max() if a.max() >= n else a.min()))
    return a


def _flat_frames(xy: FloatArray, formation: Formation) -> tuple[tuple[FloatArray, ...], FloatArray, FloatArray]:
    """Body frames as contiguous flat arrays over ``t·N + i``: ``(cx, cy, ux, uy, a, h)``, plus ``c`` and ``a``."""
    c, u, a, h = body_frames(xy, formation)
    T = a.shape[0]
    cf, uf = c.reshape(-1, 2), u.reshape(-1, 2)
    flat = (cf[:, 0].copy(), cf[:, 1].copy(), uf[:, 0].copy(), uf[:, 1].copy(), a.reshape(-1), np.tile(h, T))
    return flat, c, a


def _flat_pairs(
    xy: FloatArray, formation: Formation, horizon: float
) -> tuple[tuple[FloatArray, ...], IntArray, IntArray]:
    """Flat frames and the flat index pairs to test: broad-phase candidates, or all pairs when ``horizon`` is inf."""
    flat, c, a = _flat_frames(xy, formation)
    T, N = a.shape
    if math.isfinite(horizon):
        h = 0.5 * formation.widths
        lo, hi = _candidates_flat(c, np.sqrt(a * a + h * h), _SQRT2 * horizon, 2)
    else:  # all pairs
        ii, jj = np.triu_indices(N, 2)
        base = np.repeat(np.arange(T, dtype=np.intp) * N, ii.size)
        lo, hi = base + np.tile(ii, T), base + np.tile(jj, T)
    return flat, lo, hi


def _sep_batched(flat: tuple[FloatArray, ...], lo: IntArray, hi: IntArray) -> FloatArray:
    """:func:`_sep_flat` on flat index pairs, in batches of ``_NARROW_BATCH`` so its temporaries stay in cache."""
    cx, cy, ux, uy, af, hf = flat
    if lo.size <= _NARROW_BATCH:
        return _sep_flat(cx, cy, ux, uy, af, hf, lo, hi, lo, hi)
    out = np.empty(lo.size)
    for k in range(0, lo.size, _NARROW_BATCH):
        lk, hk = lo[k : k + _NARROW_BATCH], hi[k : k + _NARROW_BATCH]
        out[k : k + _NARROW_BATCH] = _sep_flat(cx, cy, ux, uy, af, hf, lk, hk, lk, hk)
    return out


def _pair_separations(xy: FloatArray, formation: Formation, horizon: float) -> PairSeparations:
    """Exact separations of all broad-phase candidates (all pairs when ``horizon`` is inf)."""
    N = formation.n_bodies
    flat, lo, hi = _flat_pairs(xy, formation, horizon)
    sep = _sep_batched(flat, lo, hi)
    tt = lo // N
    return PairSeparations(tt, lo - tt * N, hi - tt * N, sep)


def _sep_flat(cx, cy, ux, uy, af, h, fi, fj, i, j):
    """:func:`_sep_kernel` on gathered 1-D arrays (flat time×body indices ``fi``, ``fj``)."""
    take = np.take
    dx = take(cx, fj) - take(cx, fi)
    dy = take(cy, fj) - take(cy, fi)
    uax, uay, ubx, uby = take(ux, fi), take(uy, fi), take(ux, fj), take(uy, fj)
    aA, aB, hA, hB = take(af, fi), take(af, fj), take(h, i), take(h, j)
    cs = np.abs(uax * ubx + uay * uby)
    sn = np.abs(uax * uby - uay * ubx)
    g = np.abs(dx * uax + dy * uay) - aA - aB * cs - hB * sn
    np.maximum(g, np.abs(dy * uax - dx * uay) - hA - aB * sn - hB * cs, out=g)
    np.maximum(g, np.abs(dx * ubx + dy * uby) - aB - aA * cs - hA * sn, out=g)
    np.maximum(g, np.abs(dy * ubx - dx * uby) - hB - aA * sn - hA * cs, out=g)
    return g


@dataclass(frozen=True)
class Clearance:
    """Minimum separation between non-neighbour bodies, per time.

    Attributes
    ----------
    value : ndarray, shape (T,)
        ``min(horizon, min over pairs |i − j| >= 2 of sep_ij)`` (m). Negative: overlap;
        zero: touching. A value equal to ``horizon`` means "no pair closer than the
        horizon" (``+inf`` when ``horizon = inf`` and there is no pair at all, e.g. a
        formation of two bodies).
    pair : ndarray of int, shape (T, 2)
        Bodies ``(i, j)``, ``i < j``, attaining the value; ``(-1, -1)`` when the value
        is saturated at the horizon. Ties go to the smallest ``(i, j)``.
    horizon : float
        Saturation level (m).
    """

    value: FloatArray
    pair: IntArray
    horizon: float

    @property
    def contact(self) -> NDArray[np.bool_]:
        """``value <= 0``: some non-neighbour bodies touch or overlap, shape (T,)."""
        return self.value <= 0.0

    def summary(self) -> dict:
        k = int(np.argmin(self.value))
        return {
            "min_value_m": float(self.value[k]),
            "min_time_index": k,
            "min_pair": [int(self.pair[k, 0]), int(self.pair[k, 1])],
            "horizon_m": float(self.horizon),
        }


def _reduce_min(T: int, ps: PairSeparations, horizon: float) -> Clearance:
    value = np.full(T, horizon)
    pair = np.full((T, 2), -1, dtype=np.intp)
    if ps.sep.size:
        np.minimum.at(value, ps.t_index, ps.sep)
        hit = np.flatnonzero((ps.sep == value[ps.t_index]) & (ps.sep < horizon))
        # Ties go to the smallest (i, j).
        order = np.lexsort((ps.j[hit], ps.i[hit], ps.t_index[hit]))
        hit = hit[order]
        tt, first = np.unique(ps.t_index[hit], return_index=True)
        pair[tt, 0] = ps.i[hit[first]]
        pair[tt, 1] = ps.j[hit[first]]
    return Clearance(value, pair, horizon)


def _check_horizon(horizon: float) -> float:
    if isinstance(horizon, float | int) and horizon == math.inf:
        return math.inf
    return check_positive("horizon", horizon, "m (or inf)")


def _near_below(xy: FloatArray, formation: Formation, horizon: float) -> PairSeparations:
    """The pairs with ``sep < horizon`` (all pairs when ``horizon`` is inf): all that :func:`_reduce_min` uses."""
    N = formation.n_bodies
    flat, lo, hi = _flat_pairs(xy, formation, horizon)
    sep = _sep_batched(flat, lo, hi)
    if math.isfinite(horizon):
        keep = sep < horizon
        lo, hi, sep = lo[keep], hi[keep], sep[keep]
    tt = lo // N
    return PairSeparations(tt, lo - tt * N, hi - tt * N, sep)


def _batch_times(formation: Formation, horizon: float, chunk: int | None) -> int:
    """Times per batch of :func:`clearance`: given, or about ``_BATCH_BODY_TIMES`` bodies (pairs for all-pairs)."""
    if chunk is not None:
        return check_int("chunk", chunk, 1)
    N = formation.n_bodies
    per_time = N if math.isfinite(horizon) else max(1, (N - 1) * (N - 2) // 2)
    return max(1, _BATCH_BODY_TIMES // max(1, per_time))


def _clearance_batched(xy: FloatArray, formation: Formation, horizon: float, chunk: int | None) -> Clearance:
    """Clearance of ``xy (T, H, 2)`` in time batches (bounded memory, cache-sized broad and narrow phase)."""
    T = xy.shape[0]
    step = _batch_times(formation, horizon, chunk)
    if T <= step:
        return _reduce_min(T, _near_below(xy, formation, horizon), horizon)
    value = np.empty(T)
    pair = np.empty((T, 2), dtype=np.intp)
    for k in range(0, T, step):
        part = _reduce_min(min(step, T - k), _near_below(xy[k : k + step], formation, horizon), horizon)
        value[k : k + step], pair[k : k + step] = part.value, part.pair
    return Clearance(value, pair, horizon)


def clearance_cost(n_times: float, n_bodies: float, horizon: float = DEFAULT_HORIZON, *, field: str = "") -> Cost:
    """Time and peak memory of :func:`clearance` on ``n_times × n_bodies`` (measured constants, no allocation).

    A finite horizon costs about ``2 + 1.5·horizon`` µs per body and time (the broad
    phase finds more candidates further out), never more than all pairs; ``inf``
    costs every pair at every time. Memory is one batch of about 2¹⁵ body-times.

    Parameters
    ----------
    n_times, n_bodies : float
    horizon : float
        m, > 0 or ``inf``.
    field : str, optional
        Default ``"formation"`` when bodies outnumber times, else ``"state"``.
    """
    T, N = _count_arg("n_times", n_times), _count_arg("n_bodies", n_bodies)
    horizon = _check_horizon(horizon)
    pairs = max(0.0, (N - 1.0) * (N - 2.0) / 2.0)
    all_pairs = _CLEARANCE_SECONDS_PER_PAIR_TIME * pairs * T
    if math.isfinite(horizon):
        per = _CLEARANCE_SECONDS_PER_BODY_TIME + _CLEARANCE_SECONDS_PER_BODY_TIME_M * horizon
        seconds = min(per * T * N, all_pairs + _CLEARANCE_SECONDS_PER_BODY_TIME * T * N)
        batch = max(1.0, float(_BATCH_BODY_TIMES // max(1, int(min(N, 2**62))))) * N
        per_b = _CLEARANCE_BYTES_PER_BODY_TIME + _CLEARANCE_BYTES_PER_BODY_TIME_M * min(horizon, 10.0)
        nbytes = min(batch, T * N) * per_b + 24.0 * T
    else:
        seconds = all_pairs
        nbytes = 64.0 * min(T * pairs, float(_BATCH_BODY_TIMES)) + 24.0 * T + 100.0 * N
    return Cost(
        bytes=nbytes,
        seconds=seconds,
        what=f"the clearance of {format_count(T)} times × {format_count(N)} bodies",
        field=field or ("formation" if N > T else "state"),
    )


def clearance(
    state: ChainState | ArrayLike,
    formation: Formation,
    *,
    horizon: float = DEFAULT_HORIZON,
    chunk: int | None = None,
) -> Clearance:
    """Minimum signed separation between non-neighbour bodies at every time.

    Broad phase (k-d tree over the times of a batch at once: centre distance against
    the sum of half-diagonals plus ``√2·horizon``), then the exact SAT separation on
    the candidates only. Because an excluded pair is at Euclidean distance
    ``>= √2·horizon`` and hence at separation ``>= horizon``, the result equals
    :func:`clearance_all_pairs` exactly.

    Times are processed in batches of about ``2¹⁵`` bodies × times (or ``chunk``
    times), so the tree, the candidate pairs and the SAT temporaries stay small: the
    cost is about linear in bodies × times and the working memory does not grow
    with the number of times. The result does not depend on the batching.

    Parameters
    ----------
    state : ChainState or array_like of shape (T, H, 2)
        Handle positions (m).
    formation : Formation
    horizon : float, default 0.5
        Saturation level (m), > 0, or ``inf`` for all pairs (O(N²) per time).
    chunk : int, optional
        Times per batch (default: about ``2¹⁵ / N``, at least 1).

    Returns
    -------
    Clearance
        ``value (T,)`` (m) and ``pair (T, 2)``.
    """
    horizon = _check_horizon(horizon)
    xy = _handles_xy(state)
    if xy.ndim == 2:
        xy = xy[None]
    _check_handles(xy, formation)
    if xy.ndim != 3:
        raise InputError("state", "handle positions of shape (T, H, 2) or (H, 2)", f"shape {xy.shape}")
    require(clearance_cost(xy.shape[0], formation.n_bodies, horizon))
    return _clearance_batched(xy, formation, horizon, chunk)


def clearance_all_pairs(state: ChainState | ArrayLike, formation: Formation, *, horizon: float = math.inf) -> Clearance:
    """Reference implementation of :func:`clearance`: SAT on every pair ``j − i >= 2``, no broad phase."""
    horizon = _check_horizon(horizon)
    xy = _handles_xy(state)
    if xy.ndim == 2:
        xy = xy[None]
    _check_handles(xy, formation)
    if xy.ndim != 3:
        raise InputError("state", "handle positions of shape (T, H, 2) or (H, 2)", f"shape {xy.shape}")
    require(clearance_cost(xy.shape[0], formation.n_bodies, math.inf))
    cl = _clearance_batched(xy, formation, math.inf, None)
    if math.isfinite(horizon):
        over = cl.value >= horizon
        value = np.where(over, horizon, cl.value)
        pair = np.where(over[:, None], -1, cl.pair)
        return Clearance(value, pair, horizon)
    return cl


def clearance_chunked(
    path: CompositePath,
    formation: Formation,
    t: ArrayLike,
    lead_speed: float = 1.0,
    s0: float = 0.0,
    *,
    horizon: float = DEFAULT_HORIZON,
    chunk: int | None = None,
) -> Clearance:
    """Simulate the formation and take its :func:`clearance`, a chunk of times at a time.

    Equivalent to ``clearance(simulate(path, formation, t, lead_speed, s0), formation,
    horizon=horizon)``, but only one chunk's :class:`~coilpath.kinematics.ChainState`
    exists at any moment, so the peak memory is bounded by the chunk, not by the run
    (the state of 10,000 bodies × 1,000 times alone is about 0.6 GB).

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
    horizon : float, default 0.5
        Saturation level (m), > 0, or ``inf``; see :func:`clearance`.
    chunk : int, optional
        Times simulated at once (default: about ``2²² / H``, at least 1; 419 for
        10,001 handles, a peak of about 0.7 GiB).

    Returns
    -------
    Clearance
        ``value (T,)`` (m) and ``pair (T, 2)``.

    Notes
    -----
    Every time's follower solve converges on its own (see ``kinematics._solve``), so
    the positions, and hence the clearance, do not depend on the chunking: the
    result equals the unchunked one bit for bit (tested), as long as numpy's
    vectorised ``sin``/``cos`` give an element the same value wherever it sits in
    an array.
    """
    horizon = _check_horizon(horizon)
    if not isinstance(formation, Formation):
        raise InputError("formation", "a Formation", type(formation).__name__)
    t = np.atleast_1d(check_array("t", t, ndim=(0, 1)))
    step = max(1, _KINEMATIC_HANDLE_TIMES // formation.n_handles) if chunk is None else check_int("chunk", chunk, 1)
    T = t.size
    # Only one chunk's state exists at a time; the time is all of them.
    place, cl = placement_cost(min(step, T), formation.n_handles), clearance_cost(T, formation.n_bodies, horizon)
    per_chunk = placement_cost(T, formation.n_handles)
    require(
        Cost(
            bytes=place.bytes + clearance_cost(min(step, T), formation.n_bodies, horizon).bytes,
            seconds=per_chunk.seconds + cl.seconds,
            what=f"simulating and clearing {T:,} times × {formation.n_handles:,} handles",
            field="t" if T >= formation.n_handles else "formation",
        )
    )
    value = np.empty(T)
    pair = np.empty((T, 2), dtype=np.intp)
    for k in range(0, T, step):
        st = simulate(path, formation, t[k : k + step], lead_speed, s0)
        part = _clearance_batched(st.xy, formation, horizon, None)
        del st
        value[k : k + step], pair[k : k + step] = part.value, part.pair
    return Clearance(value, pair, horizon)


# ----------------------------------------------------------------------------------------------
# The paper's discrete point-set model
# ----------------------------------------------------------------------------------------------


def quaternion_z_rotation(phi: ArrayLike) -> FloatArray:
    """Rotation matrices about z from the unit quaternion ``q = (cos φ/2, 0, 0, sin φ/2)``.

    The paper's eq. (10) is the usual quaternion rotation matrix; with ``q1 = q2 = 0``
    its upper-left 2×2 block is ``[[q0² − q3², −2 q0 q3], [2 q0 q3, q0² − q3²]]``.
    (The paper prints the (1,1) entry as ``q0² + q1² − q2² + q3²``; the sign of
    ``q3²`` is a typo — with it the matrix would not be a rotation.)

    Parameters
    ----------
    phi : array_like, shape (...)
        Rotation angle(s) (rad), counter-clockwise.

    Returns
    -------
    ndarray, shape (..., 2, 2)
    """
    half = 0.5 * check_array("phi", phi)
    q0, q3 = np.cos(half), np.sin(half)
    c, s = q0 * q0 - q3 * q3, 2.0 * q0 * q3
    return np.stack((np.stack((c, -s), axis=-1), np.stack((s, c), axis=-1)), axis=-2)


@dataclass(frozen=True)
class PointsetGrid:
    """A grid of points in each body's own frame.

    Attributes
    ----------
    points : ndarray, shape (N, P, 2)
        Body-frame coordinates (m): ``x`` along the axis from the centre, ``y`` across.
        Bodies with fewer points are padded by repeating their first point.
    counts : ndarray of int, shape (N,)
        Number of distinct points of each body.
    """

    points: FloatArray
    counts: IntArray


def _grid_counts(field: str, value: int | None) -> int | None:
    if value is None:
        return None
    return check_int(field, value, 2)


def pointset_grid(
    formation: Formation,
    density: float | None = 20.0,
    *,
    nx: int | None = None,
    ny: int | None = None,
    layout: str = "centres",
) -> PointsetGrid:
    """Regular grid of points covering each body rectangle.

    Parameters
    ----------
    formation : Formation
    density : float, default 20
        Points per metre (1/m), > 0. Ignored along a side whose count is given.
    nx, ny : int, optional
        Fixed numbers of points along the length and across the width (>= 2).
    layout : {"centres", "boundary"}, default "centres"
        ``"centres"``: the centres of an ``nx × ny`` raster of equal cells, ``ceil(l·density)``
        cells along a side of length ``l`` (at least 1), the discrete point set of the
        paper. ``"boundary"``: ``max(2, ceil(l·density) + 1)`` evenly spaced points per
        side including the edges and corners; then every vertex–face contact is caught
        exactly and only edge-crossing contacts are missed.

    Returns
    -------
    PointsetGrid
    """
    if not isinstance(formation, Formation):
        raise InputError("formation", "a Formation", type(formation).__name__)
    if layout not in ("centres", "boundary"):
        raise InputError("layout", "'centres' or 'boundary'", layout)
    nx = _grid_counts("nx", nx)
    ny = _grid_counts("ny", ny)
    if nx is None or ny is None:
        if density is None:
            raise InputError("density", "> 0 points per metre (or give both nx and ny)", density)
        density = check_positive("density", density, "points per metre")

    def size(length: float, count: int | None) -> float:
        if count is not None:
            return float(count)
        with np.errstate(over="ignore"):
            m = math.ceil(min(length * density, 1e300) - 1e-9)
        return float(max(2, m + 1) if layout == "boundary" else max(1, m))

    def axis(length: float, m: int) -> np.ndarray:
        if layout == "boundary":
            return np.linspace(-0.5 * length, 0.5 * length, m)
        return -0.5 * length + (np.arange(m) + 0.5) * (length / m)

    # Sizes first, from the runs of identical bodies: refuse a grid over the budget before building it.
    runs = formation.runs
    sizes = [(size(a, nx), size(b, ny)) for _, a, b, _ in runs]
    P = max(mx * my for mx, my in sizes)
    N = formation.n_bodies
    require(
        Cost(
            bytes=16.0 * P * N * 2, seconds=2e-9 * P * N, what=f"a point set of {format_count(P)} points × {N:,} bodies"
        ),
        "density" if nx is None or ny is None else "nx",
    )
    points = np.empty((N, int(P), 2))
    counts = np.empty(N, dtype=np.intp)
    k = 0
    for (c, a, b, _), (mx, my) in zip(runs, sizes, strict=True):
        X, Y = np.meshgrid(axis(a, int(mx)), axis(b, int(my)), indexing="ij")
        g = np.stack((X.ravel(), Y.ravel()), axis=-1)
        points[k : k + c, : g.shape[0]] = g
        points[k : k + c, g.shape[0] :] = g[0]
        counts[k : k + c] = g.shape[0]
        k += c
    return PointsetGrid(points, counts)


def pointset_overlap(
    cA: ArrayLike,
    uA: ArrayLike,
    ptsA: ArrayLike,
    aA: ArrayLike,
    hA: ArrayLike,
    cB: ArrayLike,
    uB: ArrayLike,
    ptsB: ArrayLike,
    aB: ArrayLike,
    hB: ArrayLike,
    *,
    precheck: float | ArrayLike | None = None,
) -> tuple[NDArray[np.bool_], NDArray[np.intp]]:
    """The paper's point-set test for batches of rectangle pairs.

    Each body's points are rotated into the other body's frame with the quaternion
    rotation about z by the relative heading (:func:`quaternion_z_rotation`), shifted,
    and tested against the other rectangle ``|x| <= a``, ``|y| <= h``. A pair collides
    when any point of either body lies in the other.

    Parameters
    ----------
    cA, cB : array_like, shape (M, 2)
        Centres (m).
    uA, uB : array_like, shape (M, 2)
        Unit axes.
    ptsA, ptsB : array_like, shape (M, P, 2)
        Body-frame points (m), e.g. ``PointsetGrid.points[i]``.
    aA, hA, aB, hB : array_like, shape (M,)
        Half-lengths and half-widths (m).
    precheck : float or array_like of shape (M,), optional
        The paper's pre-check: pairs whose centre distance is not below this (m)
        are declared clear without testing points.

    Returns
    -------
    hit : ndarray of bool, shape (M,)
    n_inside : ndarray of int, shape (M,)
        Number of points of either body inside the other.
    """
    cA = check_array("cA", cA, ndim=2, last=2)
    M = cA.shape[0]
    cB = _shaped("cB", cB, (M, 2))
    uA, uB = _shaped("uA", uA, (M, 2)), _shaped("uB", uB, (M, 2))
    ptsA = check_array("ptsA", ptsA, ndim=3, last=2)
    ptsB = check_array("ptsB", ptsB, ndim=3, last=2)
    for name, pts in (("ptsA", ptsA), ("ptsB", ptsB)):
        if pts.shape[0] != M:
            raise InputError(name, f"points of shape ({M}, P, 2)", f"shape {pts.shape}")
    aA, hA = _shaped("aA", aA, (M,)), _shaped("hA", hA, (M,))
    aB, hB = _shaped("aB", aB, (M,)), _shaped("hB", hB, (M,))
    n_inside = np.zeros(M, dtype=np.intp)
    test = np.ones(M, dtype=bool)
    if precheck is not None:
        d = cB - cA
        pc = check_array("precheck", precheck, ndim=(0, 1), finite=False)
        if np.isnan(pc).any() or (pc.ndim == 1 and pc.shape != (M,)):
            raise InputError("precheck", f"a distance (m) or one per pair, shape ({M},)", f"shape {pc.shape}")
        test = np.hypot(d[:, 0], d[:, 1]) < np.broadcast_to(pc, (M,))
    if not test.any():
        return n_inside > 0, n_inside
    idx = np.flatnonzero(test)
    # Relative heading of A seen from B, phi = angle(uA) − angle(uB).
    ua, ub = uA[idx], uB[idx]
    phi = np.arctan2(ub[:, 0] * ua[:, 1] - ub[:, 1] * ua[:, 0], ub[:, 0] * ua[:, 0] + ub[:, 1] * ua[:, 1])
    count = np.zeros(idx.size, dtype=np.intp)
    for pts, c_from, c_to, u_to, a_to, h_to, ang in (
        (ptsA[idx], cA[idx], cB[idx], ub, aB[idx], hB[idx], phi),
        (ptsB[idx], cB[idx], cA[idx], ua, aA[idx], hA[idx], -phi),
    ):
        Rrel = quaternion_z_rotation(ang)  # body frame of "from" -> body frame of "to"
        d = c_from - c_to
        off = np.stack((d[:, 0] * u_to[:, 0] + d[:, 1] * u_to[:, 1], d[:, 1] * u_to[:, 0] - d[:, 0] * u_to[:, 1]), -1)
        loc = np.einsum("mij,mpj->mpi", Rrel, pts) + off[:, None, :]
        inside = (np.abs(loc[..., 0]) <= a_to[:, None]) & (np.abs(loc[..., 1]) <= h_to[:, None])
        count += inside.sum(axis=1)
    n_inside[idx] = count
    return n_inside > 0, n_inside


def _shaped(field: str, value: ArrayLike, shape: tuple[int, ...]) -> FloatArray:
    a = check_array(field, value)
    if a.shape != shape:
        raise InputError(field, f"an array of shape {shape}", f"shape {a.shape}")
    return a


@dataclass(frozen=True)
class PointsetContact:
    """Point-set collision flag per time.

    Attributes
    ----------
    flag : ndarray of bool, shape (T,)
        Some non-neighbour pair has a point of one body inside the other.
    pair : ndarray of int, shape (T, 2)
        The colliding pair with the most points inside; ``(-1, -1)`` when none.
    n_inside : ndarray of int, shape (T,)
        Points inside, for that pair.
    """

    flag: NDArray[np.bool_]
    pair: IntArray
    n_inside: IntArray

    def summary(self) -> dict:
        return {
            "any_contact": bool(self.flag.any()),
            "first_index": int(np.argmax(self.flag)) if self.flag.any() else None,
        }


def pointset_contact(
    state: ChainState | ArrayLike,
    formation: Formation,
    density: float | None = 20.0,
    *,
    nx: int | None = None,
    ny: int | None = None,
    precheck: str = "paper",
    layout: str = "centres",
) -> PointsetContact:
    """The paper's point-set collision flag for every time of a state.

    Parameters
    ----------
    state : ChainState or array_like of shape (T, H, 2)
    formation : Formation
    density, nx, ny, layout
        Grid, see :func:`pointset_grid`.
    precheck : {"paper", "safe"}, default "paper"
        ``"paper"``: test a pair only when its centre distance is below the mean of the
        two body lengths (the paper's "distance less than the length of the UAV"; it
        can miss corner-to-corner contacts, whose centres may be up to the sum of the
        half-diagonals apart). ``"safe"``: below the sum of the half-diagonals.

    Returns
    -------
    PointsetContact
    """
    if precheck not in ("paper", "safe"):
        raise InputError("precheck", "'paper' or 'safe'", precheck)
    xy = _handles_xy(state)
    if xy.ndim == 2:
        xy = xy[None]
    _check_handles(xy, formation)
    grid = pointset_grid(formation, density, nx=nx, ny=ny, layout=layout)
    c, u, a, h = body_frames(xy, formation)
    T = xy.shape[0]
    radius = np.sqrt(a * a + h * h)
    tt, i, j = candidate_pairs(c, radius, 0.0)
    if precheck == "paper":
        limit = 0.5 * (formation.lengths[i] + formation.lengths[j])
    else:
        limit = radius[tt, i] + radius[tt, j]
    # The grid is laid out for the nominal body length; scale it to the actual one.
    # Pairs in batches, so the (pairs, points, 2) arrays stay below ~50 MB.
    hit = np.zeros(i.size, dtype=bool)
    n_in = np.zeros(i.size, dtype=np.intp)
    P = grid.points.shape[1]
    # Each candidate pair tests 2P points (~20 ns each); the pairs are batched to ~50 MB.
    require(Cost(bytes=50e6 + 64.0 * P, seconds=4e-8 * P * i.size, what=f"{i.size:,} pairs × {P:,} points"), "density")
    step = max(1, int(1_500_000 // P))
    for b0 in range(0, i.size, step):
        s_ = slice(b0, b0 + step)
        ti, ii, jj = tt[s_], i[s_], j[s_]
        ones = np.ones(ii.size)
        ptsA = grid.points[ii] * np.stack((a[ti, ii] / (0.5 * formation.lengths[ii]), ones), -1)[:, None, :]
        ptsB = grid.points[jj] * np.stack((a[ti, jj] / (0.5 * formation.lengths[jj]), ones), -1)[:, None, :]
        hit[s_], n_in[s_] = pointset_overlap(
            c[ti, ii],
            u[ti, ii],
            ptsA,
            a[ti, ii],
            h[ii],
            c[ti, jj],
            u[ti, jj],
            ptsB,
            a[ti, jj],
            h[jj],
            precheck=limit[s_],
        )
    flag = np.zeros(T, dtype=bool)
    pair = np.full((T, 2), -1, dtype=np.intp)
    n_inside = np.zeros(T, dtype=np.intp)
    if hit.any():
        tt, i, j, n_in = tt[hit], i[hit], j[hit], n_in[hit]
        order = np.lexsort((-n_in, tt))
        tt, i, j, n_in = tt[order], i[order], j[order], n_in[order]
        ut, first = np.unique(tt, return_index=True)
        flag[ut] = True
        pair[ut, 0], pair[ut, 1], n_inside[ut] = i[first], j[first], n_in[first]
    return PointsetContact(flag, pair, n_inside)


# ----------------------------------------------------------------------------------------------
# Collision probability
# ----------------------------------------------------------------------------------------------


def _check_sigma(sigma: float) -> float:
    s = check_finite("sigma", sigma)
    if s < 0:
        raise InputError("sigma", ">= 0 m (standard deviation of the handle position error)", sigma)
    return s


def _pair_sep_from_handles(hd: FloatArray, formation_e: FloatArray, formation_h: FloatArray) -> FloatArray:
    """Separation of pairs from their 4 handles ``hd (..., 4, 2)``; ``e, h`` of shape (..., 2)."""
    rects = []
    for k in (0, 1):
        F, R = hd[..., 2 * k, :], hd[..., 2 * k + 1, :]
        d = F - R
        dist = np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2)
        rects.append((0.5 * (F + R), d / dist[..., None], 0.5 * dist + formation_e[..., k], formation_h[..., k]))
    return _sep_kernel(*rects[0], *rects[1])


def _near_pairs(xy: FloatArray, formation: Formation, reach: float) -> PairSeparations:
    c, u, a, h = body_frames(xy, formation)
    radius = np.sqrt(a * a + h * h)
    tt, i, j = candidate_pairs(c, radius, _SQRT2 * reach)
    sep = _sep_kernel(c[tt, i], u[tt, i], a[tt, i], h[i], c[tt, j], u[tt, j], a[tt, j], h[j])
    keep = sep < reach
    return PairSeparations(tt[keep], i[keep], j[keep], sep[keep])


def _probability_pairs(state, formation, sigma, pairs, z_max):
    """Handles ``(T, H, 2)`` and the (time, i, j) pairs a collision probability looks at.

    Either the pairs within ``z_max·3σ`` of touching (with their separations), or the
    given body pairs at every time (separation ``None``: not computed here).
    """
    xy = _handles_xy(state)
    if xy.ndim == 2:
        xy = xy[None]
    _check_handles(xy, formation)
    if xy.ndim != 3:
        raise InputError("state", "handle positions of shape (T, H, 2) or (H, 2)", f"shape {xy.shape}")
    z_max = check_positive("z_max", z_max)
    T = xy.shape[0]
    if pairs is None:
        require(Cost(seconds=5e-6 * T * formation.n_bodies, what=f"the near pairs of {T:,} times"), "state")
        ps = _near_pairs(xy, formation, max(z_max * 3.0 * sigma, 1e-12))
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
) -> tuple[FloatArray, FloatArray]:
    """Monte Carlo probability that some non-neighbour bodies overlap.

    Every handle gets an independent ``N(0, σ² I₂)`` error; the perturbed bodies are
    rebuilt from their perturbed handles (axis through them, reaching ``e`` beyond
    each, so hinged neighbours stay hinged) and tested exactly (SAT ``sep <= 0``) or
    with the paper's point sets.

    Parameters
    ----------
    state : ChainState or array_like of shape (T, H, 2)
    formation : Formation
    sigma : float
        Standard deviation of each position coordinate (m), >= 0.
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

    Returns
    -------
    p : ndarray, shape (T,)
        Estimated probability.
    stderr : ndarray, shape (T,)
        Its binomial standard error ``√(p(1−p)/n)``.
    """
    sigma = _check_sigma(sigma)
    n_samples = check_int("n_samples", n_samples, 1)
    seed = check_int("seed", seed, 0)
    if method not in ("exact", "pointset"):
        raise InputError("method", "'exact' or 'pointset'", method)
    if method == "pointset":
        density = check_positive("density", density, "points per metre")
    xy, tt, i, j, _ = _probability_pairs(state, formation, sigma, pairs, z_max)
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
            over = _pair_sep_from_handles(hd, e, h) <= 0.0
        else:
            over = _pointset_from_handles(hd, formation, grid, i, j)
        any_t = np.zeros((nb, T), dtype=bool)
        for b in range(nb):
            any_t[b, tt[over[b]]] = True
        hits += any_t.sum(axis=0)
        done += nb
    p = hits / n_samples
    return p, np.sqrt(p * (1.0 - p) / n_samples)


def _pointset_from_handles(hd, formation, grid, i, j):
    nb, M = hd.shape[0], hd.shape[1]
    out = np.empty((nb, M), dtype=bool)
    for b in range(nb):
        fr = []
        for k, idx in ((0, i), (1, j)):
            F, R = hd[b, :, 2 * k, :], hd[b, :, 2 * k + 1, :]
            d = F - R
            dist = np.hypot(d[:, 0], d[:, 1])
            a = 0.5 * dist + formation.holes[idx]
            pts = grid.points[idx] * np.stack((a / (0.5 * formation.lengths[idx]), np.ones(M)), -1)[:, None, :]
            fr.append((0.5 * (F + R), d / dist[:, None], pts, a, 0.5 * formation.widths[idx]))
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
    if hd.shape[0] <= _PROBABILITY_BATCH:
        return _pair_probability_batch(hd, e, h, sigma, sep, step)
    out = np.empty(hd.shape[0])
    for k in range(0, hd.shape[0], _PROBABILITY_BATCH):
        sl = slice(k, k + _PROBABILITY_BATCH)
        out[sl] = _pair_probability_batch(hd[sl], e[sl], h[sl], sigma, sep[sl], step)
    return out


def _pair_probability_batch(hd, e, h, sigma, sep, step):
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
    """
    sigma = _check_sigma(sigma)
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
            bytes=hd.nbytes * 3 + 10_000.0 * min(i.size, _PROBABILITY_BATCH),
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
