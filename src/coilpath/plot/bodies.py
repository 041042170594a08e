"""What a figure draws of each body, without matplotlib: its rectangle's corners and its speed.

The body rectangles are :func:`coilpath.geometry.body_corners` — the one body-rectangle
function and corner order of the package. Importing this module loads no matplotlib (the
viewer colours its bodies as the figures do and draws them in the browser).

Shapes: ``H`` handles, ``N = H - 1`` bodies, ``T`` instants.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..formation import Formation
from ..geometry import body_corners

__all__ = ["body_polygons", "body_speeds"]


def body_polygons(xy: ArrayLike, formation: Formation) -> NDArray[np.float64]:
    """Corner coordinates of every body's rectangle (:func:`coilpath.geometry.body_corners`).

    Body ``k`` joins handle ``k`` (front) and handle ``k + 1`` (rear). Its rectangle
    reaches ``hole`` beyond each handle along the body axis and ``width / 2`` to
    each side of it.

    Parameters
    ----------
    xy : array_like, shape (H, 2) or (T, H, 2)
        Handle positions (m), ``H = formation.n_handles``.
    formation : Formation

    Returns
    -------
    ndarray, shape (N, 4, 2) or (T, N, 4, 2)
        Corners (m) counter-clockwise from front-left: front-left, rear-left,
        rear-right, front-right, "left" meaning left of the axis from the rear
        handle to the front one.

    Raises
    ------
    InputError
        If ``xy`` does not have ``formation.n_handles`` handles.

    Examples
    --------
    >>> f = Formation.uniform(1, 2.0, 0.5, 0.25)
    >>> body_polygons([[1.5, 0.0], [0.0, 0.0]], f).tolist()
    [[[1.75, 0.25], [-0.25, 0.25], [-0.25, -0.25], [1.75, -0.25]]]
    """
    p = np.asarray(xy, dtype=float)
    if p.ndim not in (2, 3) or p.shape[-2:] != (formation.n_handles, 2):
        raise InputError("xy", f"an array of shape (H, 2) or (T, H, 2) with H = {formation.n_handles}", p.shape)
    return body_corners(p, formation)


def body_speeds(speed: ArrayLike, n_bodies: int) -> NDArray[np.float64]:
    """Speed used to colour each body (m/s).

    Parameters
    ----------
    speed : array_like, shape (..., H) or (..., N)
        Handle speeds (``H = N + 1``; each body gets the mean of its two handles'
        speeds) or body speeds (used as they are).
    n_bodies : int

    Returns
    -------
    ndarray, shape (..., N)

    Examples
    --------
    >>> body_speeds([1.0, 2.0, 4.0], 2).tolist()
    [1.5, 3.0]
    """
    v = np.asarray(speed, dtype=float)
    if v.shape[-1] == n_bodies + 1:
        return 0.5 * (v[..., :-1] + v[..., 1:])
    if v.shape[-1] == n_bodies:
        return v
    raise InputError("speed", f"a last axis of {n_bodies + 1} handle or {n_bodies} body speeds", v.shape)
