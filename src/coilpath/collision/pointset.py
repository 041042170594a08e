"""The paper's discrete point-set collision model (its Section III).

A grid of points in each body, rotated into the other body's frame by the unit
quaternion rotation about z (the paper's eq. (10) restricted to
``q = (cos φ/2, 0, 0, sin φ/2)``), then a point-in-rectangle test, after the
paper's centre-distance pre-check: :func:`pointset_grid`, :func:`pointset_overlap`
and :func:`pointset_contact`. The exact model (:mod:`coilpath.collision.exact`)
is the reference; this one can miss contacts between grid points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..budget import Cost, require
from ..checks import check_array, check_int, check_positive
from ..errors import InputError
from ..formation import Formation
from ..geometry import body_frames
from ..kinematics import ChainState, format_count
from .exact import FloatArray, IntArray, candidate_pairs, check_state

__all__ = [
    "PointsetContact",
    "PointsetGrid",
    "body_points",
    "pointset_contact",
    "pointset_grid",
    "pointset_overlap",
    "quaternion_z_rotation",
]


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

    Examples
    --------
    >>> quaternion_z_rotation(np.pi / 2).round(12).tolist()
    [[0.0, -1.0], [1.0, 0.0]]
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

    See Also
    --------
    pointset_grid : builds one for a formation.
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

    Examples
    --------
    >>> g = pointset_grid(Formation.uniform(1, 2.0, 0.5, 0.2), 2.0)
    >>> g.counts.tolist(), g.points[0].tolist()
    ([4], [[-0.75, 0.0], [-0.25, 0.0], [0.25, 0.0], [0.75, 0.0]])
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


def body_points(grid: PointsetGrid, formation: Formation, bodies: IntArray, half_length: FloatArray) -> FloatArray:
    """Grid points of ``bodies`` stretched along their axes to the rectangles' actual half-lengths.

    The grid is laid out for the nominal body length ``l``; a body whose handles are
    not exactly a link apart (a perturbed one) has half-length ``a != l/2``, and its
    points are scaled by ``a / (l/2)`` along the axis.

    Parameters
    ----------
    grid : PointsetGrid
    formation : Formation
    bodies : ndarray of int, shape (M,)
    half_length : ndarray, shape (M,)
        m.

    Returns
    -------
    ndarray, shape (M, P, 2)
        Body-frame points (m).

    Examples
    --------
    >>> f = Formation.uniform(1, 2.0, 0.5, 0.2)
    >>> body_points(pointset_grid(f, 1.0), f, np.array([0]), np.array([2.0])).tolist()
    [[[-1.0, 0.0], [1.0, 0.0]]]
    """
    scale = np.stack((half_length / (0.5 * formation.lengths[bodies]), np.ones(bodies.size)), -1)
    return grid.points[bodies] * scale[:, None, :]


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

    Examples
    --------
    Two 2 m × 1 m bodies crossing at right angles, centres 1 m apart: the centre of
    the second lies in the first, and two of its points (``x = 0``) in the second.

    >>> pts = [[[0.0, 0.0], [0.9, 0.0], [-0.9, 0.0]]]
    >>> x, y = [[1.0, 0.0]], [[0.0, 1.0]]
    >>> pointset_overlap([[0.0, 0.0]], x, pts, [1.0], [0.5], [[0.0, 1.0]], y, pts, [1.0], [0.5])
    (array([ True]), array([2]))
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
        """Whether any time is in contact, and the first such time index (``None`` if none)."""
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

    Examples
    --------
    Four bodies folded on themselves (body 3 crosses body 0):

    >>> f = Formation.uniform(4, 2.0, 0.3, 0.2)
    >>> pc = pointset_contact([[0.0, 0.0], [1.6, 0.0], [1.6, 0.6], [0.0, 0.6], [0.0, -1.0]], f)
    >>> pc.flag.tolist(), pc.pair.tolist()
    ([True], [[0, 3]])
    """
    if precheck not in ("paper", "safe"):
        raise InputError("precheck", "'paper' or 'safe'", precheck)
    xy = check_state(state, formation)
    grid = pointset_grid(formation, density, nx=nx, ny=ny, layout=layout)
    c, u, a, h = body_frames(xy, formation)
    T = xy.shape[0]
    radius = np.sqrt(a * a + h * h)
    tt, i, j = candidate_pairs(c, radius, 0.0)
    if precheck == "paper":
        limit = 0.5 * (formation.lengths[i] + formation.lengths[j])
    else:
        limit = radius[tt, i] + radius[tt, j]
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
        ptsA, ptsB = body_points(grid, formation, ii, a[ti, ii]), body_points(grid, formation, jj, a[ti, jj])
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
