"""The one geometry kernel: body rectangles and their separating-axis separation.

A body is a rectangle given by its *frame*: centre ``c`` (m), unit axis ``u`` (from
the rear handle to the front one), half-length ``a`` and half-width ``h`` (m). Body
``k`` of a formation joins handle ``k`` (front) and ``k + 1`` (rear) and reaches the
hole distance ``e`` beyond each handle along its axis, so ``a = |F − R|/2 + e`` and
``h = w/2``.

The signed separation of two rectangles (separating-axis theorem, SAT) is the
largest gap between their projections over the four edge normals: positive when
they are disjoint (a lower bound on their distance, exact along the separating
axis), negative when they overlap (the penetration depth along the best axis),
zero when they touch. :func:`sat_separation` is the vectorised routine every caller
uses (collision, the turn traversal, the designer); :func:`sat_separation_scalar`
is the same formula for compiled loops (numba), and the tests check both against
each other and against shapely.

Corners are always in one order, counter-clockwise: front-left, rear-left,
rear-right, front-right, where "left" is to the left of the axis.

Examples
--------
>>> import numpy as np
>>> c, u, a = rectangle_frames(np.array([[1.0, 0.0]]), np.array([[0.0, 0.0]]), 0.25)
>>> c.tolist(), u.tolist(), a.tolist()
([[0.5, 0.0]], [[1.0, 0.0]], [0.75])
>>> float(sat_separation(c[0], u[0], a[0], 0.1, c[0] + [0.0, 1.0], u[0], a[0], 0.1))
0.8
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .checks import check_array
from .errors import CoilpathError, InputError

__all__ = [
    "body_corners",
    "body_frames",
    "corners_from_frames",
    "rectangle_frames",
    "rectangle_params",
    "sat_separation",
    "sat_separation_scalar",  # noqa: F822 - compiled on first use (module __getattr__)
    "separation",
]

FloatArray = NDArray[np.float64]


def rectangle_frames(front: FloatArray, rear: FloatArray, hole: float | FloatArray):
    """Centre, unit axis and half-length of bodies between handle positions ``front`` and ``rear``.

    No argument checks (a hot path of the traversal and the designer): the handles
    must be distinct points; :func:`body_frames` is the checked form.

    Parameters
    ----------
    front, rear : ndarray, shape (..., 2)
        Front and rear handle positions (m).
    hole : float or ndarray broadcasting to (...)
        Distance from each handle to its end of the body (m).

    Returns
    -------
    centre : ndarray, shape (..., 2)
    axis : ndarray, shape (..., 2)
        Unit vector from rear to front.
    half_length : ndarray, shape (...)
        ``|front − rear|/2 + hole`` (m).

    Examples
    --------
    >>> import numpy as np
    >>> c, u, a = rectangle_frames(np.array([0.0, 2.0]), np.array([0.0, 0.0]), 0.5)
    >>> c.tolist(), u.tolist(), float(a)
    ([0.0, 1.0], [0.0, 1.0], 1.5)
    """
    d = front - rear
    n = np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2)
    # The floor only keeps a degenerate (coincident) pair from dividing by zero.
    u = d / np.maximum(n, 1e-300)[..., None]
    return 0.5 * (front + rear), u, 0.5 * n + hole


def body_frames(xy: ArrayLike, formation) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Centre, axis, half-length and half-width of every body rectangle of a formation.

    Parameters
    ----------
    xy : ChainState or array_like, shape (..., H, 2)
        Handle positions (m), ``H = formation.n_handles``; a
        :class:`~coilpath.kinematics.ChainState` gives its ``xy``.
    formation : Formation

    Returns
    -------
    centre : ndarray, shape (..., N, 2)
        Midpoints of the two handles (m).
    axis : ndarray, shape (..., N, 2)
        Unit body axes, rear handle to front handle.
    half_length : ndarray, shape (..., N)
        ``|F − R|/2 + e`` (m); equals ``l/2`` when the handles are a link apart.
    half_width : ndarray, shape (N,)
        ``w/2`` (m).

    Raises
    ------
    InputError
        If ``xy`` is not finite or does not have ``H`` handles.
    CoilpathError
        If a body's two handles coincide (its axis is undefined).

    Examples
    --------
    >>> from coilpath.formation import Formation
    >>> f = Formation.uniform(1, 2.0, 0.5, 0.25)
    >>> c, u, a, h = body_frames([[1.5, 0.0], [0.0, 0.0]], f)
    >>> c.tolist(), u.tolist(), a.tolist(), h.tolist()
    ([[0.75, 0.0]], [[1.0, 0.0]], [1.0], [0.25])
    """
    if not isinstance(getattr(formation, "n_handles", None), int):  # a Formation (not imported: same layer)
        raise InputError("formation", "a Formation", type(formation).__name__)
    p = check_array("xy", getattr(xy, "xy", xy), last=2)
    if p.ndim < 2 or p.shape[-2] != formation.n_handles:
        raise InputError("xy", f"handle positions of shape (..., {formation.n_handles}, 2)", p.shape)
    front, rear = p[..., :-1, :], p[..., 1:, :]
    d = front - rear
    if np.any(d[..., 0] ** 2 + d[..., 1] ** 2 <= 0):
        raise CoilpathError("a body has coincident handles: its axis is undefined")
    c, u, a = rectangle_frames(front, rear, formation.holes)
    return c, u, a, 0.5 * formation.widths


def corners_from_frames(centre: ArrayLike, axis: ArrayLike, half_length: ArrayLike, half_width: ArrayLike):
    """Corners of rectangles from their frames, counter-clockwise from front-left.

    Parameters
    ----------
    centre, axis : array_like, shape (..., 2)
    half_length, half_width : array_like, broadcasting to (...)

    Returns
    -------
    ndarray, shape (..., 4, 2)
        Front-left, rear-left, rear-right, front-right (m).

    Examples
    --------
    >>> corners_from_frames([0.0, 0.0], [1.0, 0.0], 2.0, 1.0).tolist()
    [[2.0, 1.0], [-2.0, 1.0], [-2.0, -1.0], [2.0, -1.0]]
    """
    c, u = np.asarray(centre, dtype=float), np.asarray(axis, dtype=float)
    n = np.stack((-u[..., 1], u[..., 0]), axis=-1)  # left normal
    au = np.asarray(half_length, dtype=float)[..., None] * u
    hn = np.asarray(half_width, dtype=float)[..., None] * n
    return np.stack((c + au + hn, c - au + hn, c - au - hn, c + au - hn), axis=-2)


def body_corners(xy: ArrayLike, formation) -> FloatArray:
    """World corners of every body, counter-clockwise from front-left.

    Parameters
    ----------
    xy : ChainState or array_like, shape (..., H, 2)
        Handle positions (m).
    formation : Formation

    Returns
    -------
    ndarray, shape (..., N, 4, 2)
        Front-left, rear-left, rear-right, front-right (m), "left" being left of the
        axis from the rear handle to the front one.

    Examples
    --------
    >>> from coilpath.formation import Formation
    >>> f = Formation.uniform(1, 2.0, 0.5, 0.25)
    >>> body_corners([[1.5, 0.0], [0.0, 0.0]], f)[0].tolist()
    [[1.75, 0.25], [-0.25, 0.25], [-0.25, -0.25], [1.75, -0.25]]
    """
    c, u, a, h = body_frames(xy, formation)
    return corners_from_frames(c, u, a, h)


def rectangle_params(corners: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Centre, unit axis (along edge 0→1), half-length and half-width of rectangles from corners.

    Parameters
    ----------
    corners : array_like, shape (..., 4, 2)
        Corners in order around each rectangle (either sense).

    Returns
    -------
    centre (..., 2), axis (..., 2), half_length (...), half_width (...)

    Examples
    --------
    >>> c, u, a, h = rectangle_params([[2.0, 1.0], [-2.0, 1.0], [-2.0, -1.0], [2.0, -1.0]])
    >>> c.tolist(), u.tolist(), float(a), float(h)
    ([0.0, 0.0], [-1.0, 0.0], 2.0, 1.0)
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


def sat_separation(cA, uA, aA, hA, cB, uB, aB, hB) -> FloatArray:
    """Signed SAT separation of rectangles given by frames; every argument broadcasts.

    With ``cos = uA·uB`` and ``sin = uA×uB`` the projection half-extent of B on A's
    axis is ``aB|cos| + hB|sin|`` and on A's normal ``aB|sin| + hB|cos|`` (and
    symmetrically), so each of the four axis gaps is ``|Δc·n| − extents``; the
    separation is the largest. No argument checks (the hot path of every collision
    test); :func:`separation` is the checked form on corners.

    Parameters
    ----------
    cA, cB : ndarray, shape (..., 2)
        Centres (m).
    uA, uB : ndarray, shape (..., 2)
        Unit axes.
    aA, hA, aB, hB : float or ndarray, shape (...)
        Half-lengths and half-widths (m).

    Returns
    -------
    ndarray, shape (...)
        Signed separation (m).

    Examples
    --------
    >>> import numpy as np
    >>> x = np.array([1.0, 0.0])
    >>> float(sat_separation(np.zeros(2), x, 1.0, 0.5, np.array([3.0, 0.0]), x, 1.0, 0.5))
    1.0
    """
    dx = cB[..., 0] - cA[..., 0]
    dy = cB[..., 1] - cA[..., 1]
    uax, uay = uA[..., 0], uA[..., 1]
    ubx, uby = uB[..., 0], uB[..., 1]
    cs = np.abs(uax * ubx + uay * uby)
    sn = np.abs(uax * uby - uay * ubx)
    g = np.abs(dx * uax + dy * uay) - aA - aB * cs - hB * sn
    g = np.maximum(g, np.abs(dy * uax - dx * uay) - hA - aB * sn - hB * cs)
    g = np.maximum(g, np.abs(dx * ubx + dy * uby) - aB - aA * cs - hA * sn)
    return np.maximum(g, np.abs(dy * ubx - dx * uby) - hB - aA * sn - hA * cs)


def _sat_scalar(cax, cay, uax, uay, aA, hA, cbx, cby, ubx, uby, aB, hB):
    dx = cbx - cax
    dy = cby - cay
    cs = abs(uax * ubx + uay * uby)
    sn = abs(uax * uby - uay * ubx)
    g = abs(dx * uax + dy * uay) - aA - aB * cs - hB * sn
    g = max(g, abs(dy * uax - dx * uay) - hA - aB * sn - hB * cs)
    g = max(g, abs(dx * ubx + dy * uby) - aB - aA * cs - hA * sn)
    return max(g, abs(dy * ubx - dx * uby) - hB - aA * sn - hA * cs)


#: :func:`sat_separation` for one pair in scalar code (compiled with numba where it is installed),
#: for compiled loops: ``sat_separation_scalar(cax, cay, uax, uay, aA, hA, cbx, cby, ubx, uby, aB, hB)``.
def __getattr__(name: str):
    """``sat_separation_scalar``, compiled (numba) on first use: importing this module does not import numba."""
    if name != "sat_separation_scalar":
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    try:
        from numba import njit
    except ImportError:  # pragma: no cover - without numba the scalar routine runs as plain Python
        compiled = _sat_scalar
    else:
        compiled = njit(cache=True)(_sat_scalar)
    globals()[name] = compiled  # later reads skip this function
    return compiled


def separation(A: ArrayLike, B: ArrayLike) -> FloatArray:
    """Signed separating-axis separation of two batches of rectangles given by their corners.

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

    Examples
    --------
    >>> square = [[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]]
    >>> shifted = [[x + 3.0, y] for x, y in square]
    >>> float(separation(square, shifted))
    1.0
    """
    ra, rb = rectangle_params(A), rectangle_params(B)
    try:
        np.broadcast_shapes(ra[2].shape, rb[2].shape)
    except ValueError:
        raise InputError("B", f"rectangles whose batch shape broadcasts with A's {ra[2].shape}", rb[2].shape) from None
    return sat_separation(*ra, *rb)
