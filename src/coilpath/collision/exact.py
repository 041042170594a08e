"""The exact collision model: signed SAT separations, the broad phase and the clearance.

Bodies are the rectangles of :mod:`coilpath.geometry`. Only bodies whose indices
differ by at least 2 can collide (hinged neighbours share a handle).

Exact test
    The separating-axis test (SAT) on the four edge normals of two rectangles gives
    the *signed separation* (:func:`coilpath.geometry.sat_separation`)

    ``sep = max over the 4 axes n of  max(min_B n·y − max_A n·x,  min_A n·x − max_B n·y)``.

    ``sep > 0``: the rectangles are disjoint; ``sep`` is the gap along the best axis,
    a lower bound on the Euclidean distance ``δ`` and exact when the closest features
    are a vertex and a face (always ``δ/√2 <= sep <= δ``, see
    :func:`coilpath.geometry.separation`). ``sep < 0``: they overlap and ``−sep`` is
    the penetration depth (the minimum translation distance). ``sep = 0``: they
    touch. ``sep`` is a continuous (piecewise smooth) function of the corners.

Broad phase
    Two rectangles whose centres are further apart than the sum of their
    half-diagonals plus ``√2·horizon`` are at Euclidean distance ``>= √2·horizon``
    and hence at separation ``>= horizon``. :func:`clearance` and
    :func:`pair_separations` find the candidate pairs on a uniform grid per time and
    evaluate the exact separation only on them, compiled on all cores
    (:mod:`coilpath.collision._grid`); their reference (tests) is one k-d tree over
    the points ``(t_index·BIG, x, y)`` of a batch of times (about 2¹⁵ bodies × times,
    so the tree and its pairs stay cache-sized). Either way the clearance *saturated at
    the horizon* is exact: ``value = min(horizon, min over all non-neighbour pairs of
    sep)``. :func:`clearance_chunked` also simulates in time chunks, so memory stays
    bounded for large formations, and can send the chunks to a Dask cluster.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..budget import Cost, require
from ..checks import check_array, check_finite, check_int, check_positive
from ..errors import InputError
from ..formation import Formation
from ..geometry import body_frames, sat_separation
from ..kinematics import ChainState, check_count, format_count, placement_cost, simulate, vectorised_placement
from ..lazy import lazy_module
from ..paths import CompositePath
from .broad import sweep_candidates

__all__ = [
    "DEFAULT_HORIZON",
    "Clearance",
    "PairSeparations",
    "candidate_pairs",
    "check_horizon",
    "check_state",
    "clearance",
    "clearance_all_pairs",
    "clearance_chunked",
    "clearance_cost",
    "pair_separation",
    "pair_separations",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: Default saturation level of :func:`clearance` (m): separations at or above it are reported as it.
DEFAULT_HORIZON = 0.5
_SQRT2 = math.sqrt(2.0)
#: Bodies × times per batch of :func:`clearance`: the k-d tree (and its ~10 candidate
#: pairs per body on a dense coil) then stays cache-sized; bigger batches are slower.
_BATCH_BODY_TIMES = 1 << 15
#: Candidate pairs per batch of the exact separation: its temporaries (64 KiB each) stay
#: in L2 cache and below glibc's 128 KiB mmap threshold (at 2¹⁴ every temporary was a
#: fresh mapping, and the narrow phase 1.5 times slower).
_NARROW_BATCH = 1 << 13
#: Handles × times simulated at once by :func:`clearance_chunked` (0.7 GiB peak RSS at 10,000 bodies).
_KINEMATIC_HANDLE_TIMES = 1 << 22
#: Bodies × times whose frames the compiled clearance (:mod:`coilpath.collision._grid`) holds at once (48 MiB).
_FRAME_BODY_TIMES = 1 << 20
# Tests set this to compare the compiled clearance with the k-d tree one.
_FORCE_NUMPY = False
# The compiled broad and narrow phase, imported (with numba, ~0.8 s of a command's start-up) when it runs.
_grid = lazy_module(f"{__package__}._grid")
# All pairs (horizon inf) measured on the 2-core Xeon of docs/performance.md: 86 ns per pair-time, rounded up.
_CLEARANCE_SECONDS_PER_PAIR_TIME = 1e-7  # exact separation of one pair at one time
# The compiled clearance (one thread, CPU time, same machine and sizes): 170–540 ns per body-time at
# horizon 0.05–0.5 m, 270–1,300 ns at 2 m; 88 B per body-time of its frame batch (tracemalloc).
_COMPILED_SECONDS_PER_BODY_TIME = 2.5e-7  # plus the next, per metre of horizon
_COMPILED_SECONDS_PER_BODY_TIME_M = 4.5e-7
_COMPILED_BYTES_PER_BODY_TIME = 96.0


def check_state(state: ChainState | ArrayLike, formation: Formation) -> FloatArray:
    """The handle positions of ``state`` as an array of shape (T, H, 2) for ``formation``.

    Parameters
    ----------
    state : ChainState or array_like of shape (T, H, 2) or (H, 2)
        Handle positions (m); one time may be given without its axis.
    formation : Formation
        ``H`` must be ``formation.n_handles``.

    Returns
    -------
    ndarray, shape (T, H, 2)

    Raises
    ------
    InputError
        Naming ``state`` (or ``state.xy`` for a :class:`~coilpath.kinematics.ChainState`)
        for positions that are not finite or not of that shape, ``formation`` for
        anything but a :class:`~coilpath.formation.Formation`.

    Examples
    --------
    >>> f = Formation.uniform(2, 2.0, 0.3, 0.2)
    >>> check_state([[3.2, 0.0], [1.6, 0.0], [0.0, 0.0]], f).shape
    (1, 3, 2)
    """
    if isinstance(state, ChainState):
        xy = state.xy
        if xy.ndim < 2 or xy.shape[-1] != 2:
            raise InputError("state.xy", "an array of handle positions of shape (..., H, 2)", xy.shape)
        if xy.size and not np.isfinite(xy).all():
            raise InputError("state.xy", "finite handle positions (m)", float(xy[~np.isfinite(xy)].flat[0]))
    else:
        xy = check_array("state", state, last=2)
        if xy.ndim < 2:
            raise InputError("state", "an array of handle positions of shape (..., H, 2)", f"shape {xy.shape}")
    if xy.ndim == 2:
        xy = xy[None]
    if not isinstance(formation, Formation):
        raise InputError("formation", "a Formation", type(formation).__name__)
    if xy.shape[-2] != formation.n_handles:
        raise InputError(
            "state.xy",
            f"{formation.n_handles} handles (the formation's N + 1), got shape {xy.shape}",
            xy.shape[-2],
        )
    if xy.ndim != 3:
        raise InputError("state", "handle positions of shape (T, H, 2) or (H, 2)", f"shape {xy.shape}")
    return xy


def check_horizon(horizon: float) -> float:
    """A clearance horizon (m): a number > 0, or ``inf`` for all pairs; else an InputError naming ``horizon``.

    Examples
    --------
    >>> check_horizon(0.5), check_horizon(float("inf"))
    (0.5, inf)
    """
    if isinstance(horizon, float | int) and horizon == math.inf:
        return math.inf
    return check_positive("horizon", horizon, "m (or inf)")


# ----------------------------------------------------------------------------------------------
# Broad phase and exact separations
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

    See Also
    --------
    pair_separations : computes them for a state.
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
    from scipy.spatial import cKDTree  # here: scipy.spatial is ~0.1 s of every command's start-up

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

    Examples
    --------
    Three unit circles in a row, 1.5 m apart: bodies 0 and 2 are 3 m apart and
    meet only with a reach of more than 1 m.

    >>> centre = [[[0.0, 0.0], [1.5, 0.0], [3.0, 0.0]]]
    >>> candidate_pairs(centre, [1.0, 1.0, 1.0])[0].size, candidate_pairs(centre, [1.0, 1.0, 1.0], 1.5)
    (0, (array([0]), array([0]), array([2])))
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

    Examples
    --------
    Four bodies folded on themselves: body 2 lies 0.3 m beside body 0, body 3 is
    1.3 m from body 1 (and crosses body 0).

    >>> f = Formation.uniform(4, 2.0, 0.3, 0.2)
    >>> xy = [[0.0, 0.0], [1.6, 0.0], [1.6, 0.6], [0.0, 0.6], [0.0, -1.0]]
    >>> pair_separation(xy, f, [0, 1], [2, 3]).round(12).tolist()
    [[0.3, 1.3]]
    """
    c, u, a, h = body_frames(check_state(state, formation), formation)
    i = _indices("i", i, formation.n_bodies)
    j = _indices("j", j, formation.n_bodies)
    if i.shape != j.shape:
        raise InputError("j", f"one body per entry of i, shape {i.shape}", f"shape {j.shape}")
    if t_index is None:
        return sat_separation(c[:, i], u[:, i], a[:, i], h[i], c[:, j], u[:, j], a[:, j], h[j])
    tt = _indices("t_index", t_index, c.shape[0])
    if tt.shape != i.shape:
        raise InputError("t_index", f"one time index per pair, shape {i.shape}", f"shape {tt.shape}")
    return sat_separation(c[tt, i], u[tt, i], a[tt, i], h[i], c[tt, j], u[tt, j], a[tt, j], h[j])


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


def _separations(xy: FloatArray, formation: Formation, horizon: float, vectorised: bool | None) -> PairSeparations:
    """:func:`pair_separations` of validated positions ``xy (T, H, 2)``."""
    c, u, a, h = body_frames(xy, formation)
    T, N = a.shape
    if math.isfinite(horizon) and not vectorised and not _FORCE_NUMPY:  # the same candidates, compiled
        return PairSeparations(*_grid.candidate_separations(c, u, a, h, _SQRT2 * horizon))
    if math.isfinite(horizon) and vectorised:  # the grid's candidates by sort and sweep (numpy)
        tt, ii, jj = sweep_candidates(c, a, h, _SQRT2 * horizon)
        lo, hi = tt * N + ii, tt * N + jj
    elif math.isfinite(horizon):
        lo, hi = _candidates_flat(c, np.sqrt(a * a + h * h), _SQRT2 * horizon, 2)
    else:  # all pairs
        ii, jj = np.triu_indices(N, 2)
        base = np.repeat(np.arange(T, dtype=np.intp) * N, ii.size)
        lo, hi = base + np.tile(ii, T), base + np.tile(jj, T)
    # Frames as contiguous columns over the flat index t·N + i, gathered per pair below.
    cf, uf = c.reshape(-1, 2), u.reshape(-1, 2)
    flat = (cf[:, 0].copy(), cf[:, 1].copy(), uf[:, 0].copy(), uf[:, 1].copy(), a.reshape(-1), np.tile(h, T))
    if lo.size <= _NARROW_BATCH:
        sep = _sep_gathered(flat, lo, hi)
    else:  # in batches, so the temporaries of the SAT stay small
        sep = np.empty(lo.size)
        for k in range(0, lo.size, _NARROW_BATCH):
            sep[k : k + _NARROW_BATCH] = _sep_gathered(flat, lo[k : k + _NARROW_BATCH], hi[k : k + _NARROW_BATCH])
    tt = lo // N
    return PairSeparations(tt, lo - tt * N, hi - tt * N, sep)


def _columns(x: FloatArray, y: FloatArray, idx: IntArray) -> FloatArray:
    """Points ``(x[idx], y[idx])`` as an (M, 2) view whose two columns are contiguous (what the SAT reads)."""
    out = np.empty((2, idx.size))
    # The indices are in range; mode="raise" would buffer every take into ``out`` (measured 3-5 % of the scan).
    np.take(x, idx, out=out[0], mode="clip")
    np.take(y, idx, out=out[1], mode="clip")
    return out.T


def _sep_gathered(flat: tuple[FloatArray, ...], lo: IntArray, hi: IntArray) -> FloatArray:
    """The SAT separation of the flat frames ``lo`` and ``hi`` (flat time×body indices)."""
    cx, cy, ux, uy, af, hf = flat
    take = np.take
    A = (_columns(cx, cy, lo), _columns(ux, uy, lo), take(af, lo), take(hf, lo))
    return sat_separation(*A, _columns(cx, cy, hi), _columns(ux, uy, hi), take(af, hi), take(hf, hi))


def pair_separations(
    state: ChainState | ArrayLike,
    formation: Formation,
    horizon: float = DEFAULT_HORIZON,
    *,
    vectorised: bool | None = None,
) -> PairSeparations:
    """Exact separations of the broad-phase candidate pairs at every time.

    The candidates of :func:`candidate_pairs` with a reach of ``√2·horizon``: they
    include every pair ``j − i >= 2`` whose separation is below ``horizon`` (and
    some further apart); ``horizon = inf`` gives every pair.

    Parameters
    ----------
    state, formation, horizon
        As in :func:`clearance`.
    vectorised : bool, optional
        True: the broad phase by sort and sweep in numpy (:mod:`coilpath.collision.broad`, the same
        pairs and separations; no numba), a small formation's; default the compiled grid.

    Returns
    -------
    PairSeparations

    Examples
    --------
    >>> f = Formation.uniform(4, 2.0, 0.3, 0.2)
    >>> ps = pair_separations([[0.0, 0.0], [1.6, 0.0], [1.6, 0.6], [0.0, 0.6], [0.0, -1.0]], f)
    >>> ps.t_index.tolist(), ps.i.tolist(), ps.j.tolist(), ps.sep.round(12).tolist()
    ([0, 0, 0], [0, 0, 1], [2, 3, 3], [0.3, -0.35, 1.3])
    """
    horizon = check_horizon(horizon)
    return _separations(check_state(state, formation), formation, horizon, vectorised)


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

    Examples
    --------
    >>> f = Formation.uniform(4, 2.0, 0.3, 0.2)
    >>> cl = clearance([[0.0, 0.0], [1.6, 0.0], [1.6, 0.6], [0.0, 0.6], [0.0, -1.0]], f)
    >>> cl.value.round(12).tolist(), cl.pair.tolist(), cl.contact.tolist()
    ([-0.35], [[0, 3]], [True])
    """

    value: FloatArray
    pair: IntArray
    horizon: float

    @classmethod
    def from_pairs(cls, n_times: int, pairs: PairSeparations, horizon: float) -> Clearance:
        """The clearance of ``n_times`` times from the separations of their candidate pairs.

        Parameters
        ----------
        n_times : int
            ``T``; every ``pairs.t_index`` lies in ``[0, T)``.
        pairs : PairSeparations
            At least every pair with ``sep < horizon`` (e.g. :func:`pair_separations`
            at the same horizon); pairs at or above it change nothing.
        horizon : float
            Saturation level (m).

        Returns
        -------
        Clearance

        Examples
        --------
        >>> t, i, j = np.array([0, 0, 1]), np.array([0, 1, 0]), np.array([2, 3, 2])
        >>> ps = PairSeparations(t, i, j, np.array([0.3, 0.1, 0.7]))
        >>> cl = Clearance.from_pairs(2, ps, 0.5)
        >>> cl.value.tolist(), cl.pair.tolist()
        ([0.1, 0.5], [[1, 3], [-1, -1]])
        """
        value = np.full(n_times, horizon)
        pair = np.full((n_times, 2), -1, dtype=np.intp)
        if pairs.sep.size:
            tt = pairs.t_index
            if np.all(tt[1:] >= tt[:-1]):  # in time order (the compiled broad phase's): a reduction per time
                first = np.flatnonzero(np.concatenate(([True], tt[1:] != tt[:-1])))
                value[tt[first]] = np.minimum(horizon, np.minimum.reduceat(pairs.sep, first))
            else:
                np.minimum.at(value, tt, pairs.sep)
            hit = np.flatnonzero((pairs.sep == value[pairs.t_index]) & (pairs.sep < horizon))
            # Ties go to the smallest (i, j).
            order = np.lexsort((pairs.j[hit], pairs.i[hit], pairs.t_index[hit]))
            hit = hit[order]
            tt, first = np.unique(pairs.t_index[hit], return_index=True)
            pair[tt, 0] = pairs.i[hit[first]]
            pair[tt, 1] = pairs.j[hit[first]]
        return cls(value, pair, horizon)

    @property
    def contact(self) -> NDArray[np.bool_]:
        """``value <= 0``: some non-neighbour bodies touch or overlap, shape (T,)."""
        return self.value <= 0.0

    def summary(self) -> dict:
        """The minimum over the times: its value (m), time index and pair, and the horizon (m)."""
        k = int(np.argmin(self.value))
        return {
            "min_value_m": float(self.value[k]),
            "min_time_index": k,
            "min_pair": [int(self.pair[k, 0]), int(self.pair[k, 1])],
            "horizon_m": float(self.horizon),
        }


def _near_below(xy: FloatArray, formation: Formation, horizon: float) -> PairSeparations:
    """The pairs with ``sep < horizon`` (all pairs when ``horizon`` is inf): all that a clearance uses."""
    ps = _separations(xy, formation, horizon, None)
    if not math.isfinite(horizon):
        return ps
    keep = ps.sep < horizon
    return PairSeparations(ps.t_index[keep], ps.i[keep], ps.j[keep], ps.sep[keep])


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
    if math.isfinite(horizon) and not _FORCE_NUMPY:
        # Compiled grid and SAT per time: no pair arrays, only the frames of a batch of times.
        step = max(1, _FRAME_BODY_TIMES // formation.n_bodies) if chunk is None else check_int("chunk", chunk, 1)
        value = np.empty(T)
        pair = np.empty((T, 2), dtype=np.intp)
        for k in range(0, T, step):
            value[k : k + step], pair[k : k + step] = _grid.clearance_min(
                *body_frames(xy[k : k + step], formation), horizon
            )
        return Clearance(value, pair, horizon)
    step = _batch_times(formation, horizon, chunk)
    if T <= step:
        return Clearance.from_pairs(T, _near_below(xy, formation, horizon), horizon)
    value = np.empty(T)
    pair = np.empty((T, 2), dtype=np.intp)
    for k in range(0, T, step):
        part = Clearance.from_pairs(min(step, T - k), _near_below(xy[k : k + step], formation, horizon), horizon)
        value[k : k + step], pair[k : k + step] = part.value, part.pair
    return Clearance(value, pair, horizon)


def clearance_cost(n_times: float, n_bodies: float, horizon: float = DEFAULT_HORIZON, *, field: str = "") -> Cost:
    """Time and peak memory of :func:`clearance` on ``n_times × n_bodies`` (measured constants, no allocation).

    A finite horizon costs about ``0.25 + 0.45·horizon`` µs per body and time on the
    compiled grid (the broad phase finds more candidates further out; the k-d tree
    reference path took ``2 + 1.5·horizon``), never more than all pairs; ``inf`` costs
    every pair at every time. Memory is one batch of about 2²⁰ body-times.

    Parameters
    ----------
    n_times, n_bodies : float
    horizon : float
        m, > 0 or ``inf``.
    field : str, optional
        Default ``"formation"`` when bodies outnumber times, else ``"state"``.

    Returns
    -------
    Cost

    Examples
    --------
    The default trajectory (301 times × 223 bodies), then all pairs, then a long formation:

    >>> c = clearance_cost(301, 223)
    >>> round(c.seconds, 3), c.field
    (0.032, 'state')
    >>> round(clearance_cost(301, 223, float("inf")).seconds, 3), clearance_cost(10, 10_000).field
    (0.738, 'formation')
    """
    T, N = check_count("n_times", n_times), check_count("n_bodies", n_bodies)
    horizon = check_horizon(horizon)
    pairs = max(0.0, (N - 1.0) * (N - 2.0) / 2.0)
    all_pairs = _CLEARANCE_SECONDS_PER_PAIR_TIME * pairs * T
    if math.isfinite(horizon):  # the compiled grid
        per = _COMPILED_SECONDS_PER_BODY_TIME + _COMPILED_SECONDS_PER_BODY_TIME_M * horizon
        seconds = min(per * T * N, all_pairs + _COMPILED_SECONDS_PER_BODY_TIME * T * N)
        nbytes = min(float(_FRAME_BODY_TIMES), T * N) * _COMPILED_BYTES_PER_BODY_TIME + 24.0 * T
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

    Examples
    --------
    The 223-agent echelon coiling in at 1 m/s on a 0.55 m pitch, at the start and
    around its first contact (412.47 s, the lead against body 8):

    >>> from coilpath.formation import bench_dragon
    >>> from coilpath.kinematics import simulate
    >>> from coilpath.studies.trajectory import default_spiral_path
    >>> f = bench_dragon()
    >>> cl = clearance(simulate(default_spiral_path(f, 0.55), f, [0.0, 400.0, 420.0]), f)
    >>> cl.value.round(4).tolist(), cl.pair.tolist()
    ([0.1693, 0.0255, -0.04], [[0, 33], [0, 10], [0, 7]])
    """
    horizon = check_horizon(horizon)
    xy = check_state(state, formation)
    require(clearance_cost(xy.shape[0], formation.n_bodies, horizon))
    return _clearance_batched(xy, formation, horizon, chunk)


def clearance_all_pairs(state: ChainState | ArrayLike, formation: Formation, *, horizon: float = math.inf) -> Clearance:
    """Reference implementation of :func:`clearance`: SAT on every pair ``j − i >= 2``, no broad phase.

    Parameters
    ----------
    state, formation
        As in :func:`clearance`.
    horizon : float, default inf
        Saturation level (m), > 0, or ``inf``.

    Returns
    -------
    Clearance

    Examples
    --------
    Three bodies in a row: only bodies 0 and 2 are not hinged together, 1.2 m apart.

    >>> line = [[3.2, 0.0], [1.6, 0.0], [0.0, 0.0], [-1.6, 0.0]]
    >>> cl = clearance_all_pairs(line, Formation.uniform(3, 2.0, 0.3, 0.2))
    >>> cl.value.round(12).tolist(), cl.pair.tolist()
    ([1.2], [[0, 2]])
    >>> clearance_all_pairs(line, Formation.uniform(3, 2.0, 0.3, 0.2), horizon=1.0).pair.tolist()
    [[-1, -1]]
    """
    horizon = check_horizon(horizon)
    xy = check_state(state, formation)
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
    *,
    horizon: float = DEFAULT_HORIZON,
    chunk: int | None = None,
    map_fn: Callable[[Callable[[Any], Any], Sequence[Any]], Sequence[Any]] | None = None,
    **motion: Any,
) -> Clearance:
    """Simulate the formation and take its :func:`clearance`, a chunk of times at a time.

    Equivalent to ``clearance(simulate(path, formation, t, **motion), formation,
    horizon=horizon)``, but only one chunk's :class:`~coilpath.kinematics.ChainState`
    exists at any moment, so the peak memory is bounded by the chunk, not by the run
    (the state of 10,000 bodies × 1,000 times alone is about 0.6 GB).

    Parameters
    ----------
    path, formation, t
        The run, as in :func:`coilpath.kinematics.simulate`.
    **motion
        The lead's motion, keywords of :func:`coilpath.kinematics.simulate`
        (``lead_speed``, ``s0``, ``schedule``); passed on to it for every chunk.
    horizon : float, default 0.5
        Saturation level (m), > 0, or ``inf``; see :func:`clearance`.
    chunk : int, optional
        Times simulated at once (default: about ``2²² / H``, at least 1; 419 for
        10,001 handles, a peak of about 0.7 GiB).
    map_fn : callable, optional
        ``map_fn(fn, chunks)`` returning ``[fn(c) for c in chunks]`` in order, e.g. a
        :class:`coilpath.parallel.DaskPool` (each chunk a task on a Dask cluster);
        default a loop in this process. The chunks are the same either way, so the
        result is too, bit for bit.

    Returns
    -------
    Clearance
        The same as :func:`clearance` of the simulated states: bit for bit at a
        constant lead speed (tested); with a ``schedule``, to rounding (its positions
        on a chunk may differ from the whole run's in the last bit).

    Examples
    --------
    >>> from coilpath.paths import inward_spiral
    >>> f = Formation.uniform(40, 2.0, 0.3, 0.2)
    >>> path = inward_spiral(0.55, 20.0 * np.pi, f.total_link_length)
    >>> cl = clearance_chunked(path, f, np.arange(10.0), chunk=4)
    >>> bool(np.array_equal(cl.value, clearance(simulate(path, f, np.arange(10.0)), f).value))
    True

    Notes
    -----
    Every time's follower solve converges on its own (see :mod:`coilpath.kinematics`), so
    the positions, and hence the clearance, do not depend on the chunking: the
    result equals the unchunked one bit for bit (tested), as long as numpy's
    vectorised ``sin``/``cos`` give an element the same value wherever it sits in
    an array.
    """
    horizon = check_horizon(horizon)
    if not isinstance(formation, Formation):
        raise InputError("formation", "a Formation", type(formation).__name__)
    t = np.atleast_1d(check_array("t", t, ndim=(0, 1)))
    inspect.signature(simulate).bind(path, formation, t, **motion)  # an unknown keyword fails now, not in a chunk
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
    # Every chunk placed by the solver the whole run would use: the chunking changes no bit.
    motion = {"vectorised": vectorised_placement(T, formation.n_handles), **motion}
    chunks = [(path, formation, t[k : k + step], horizon, motion) for k in range(0, T, step)]
    parts = [_chunk_clearance(c) for c in chunks] if map_fn is None else map_fn(_chunk_clearance, chunks)
    value = np.concatenate([p[0] for p in parts]) if parts else np.empty(0)
    pair = np.concatenate([p[1] for p in parts]).astype(np.intp, copy=False) if parts else np.empty((0, 2), np.intp)
    return Clearance(value, pair, horizon)


def _chunk_clearance(chunk: tuple) -> tuple[FloatArray, IntArray]:
    """One chunk of :func:`clearance_chunked`: ``(path, formation, t, horizon, motion)`` → ``(value, pair)``."""
    path, formation, t, horizon, motion = chunk
    state = simulate(path, formation, t, **motion)
    cl = _clearance_batched(state.xy, formation, horizon, None)
    return cl.value, cl.pair
