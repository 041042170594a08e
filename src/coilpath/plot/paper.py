"""The paper's figures that are not a formation view: the point sets of the two bodies at first contact (Fig. 4).

The other figures of the paper are formation views of :func:`coilpath.plot.formation_figure`
(velocity arrows for Fig. 2, the turning space for Figs. 5 and 7, the full formation for
Fig. 9); :mod:`coilpath.figures` says which is drawn from which result. As everywhere in
:mod:`coilpath.plot`, the arrays come from a result object: the first-contact study places
the point sets (:func:`coilpath.studies.first_contact.first_contact`).

Shapes: ``P`` points of a body's point set.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Polygon
from numpy.typing import ArrayLike

from ..errors import InputError
from .base import as_array, bounds, fmt_number, plan_axes, single_axes

__all__ = ["pointset_contact_figure"]

_COLOURS = ("tab:orange", "tab:green")


def pointset_contact_figure(
    corners: ArrayLike,
    points: ArrayLike,
    inside: ArrayLike,
    labels: Sequence[str],
    time_s: float,
    density: float,
    *,
    ax: Axes | None = None,
    title: str | None = None,
) -> Figure:
    """The two touching bodies at first contact: the paper's point sets beside the exact rectangles (Fig. 4).

    Parameters
    ----------
    corners : array_like, shape (2, 4, 2)
        The exact rectangles (m).
    points : array_like, shape (2, P, 2)
        Each body's point set, placed on it (m).
    inside : array_like of bool, shape (2, P)
        Which points of each body lie in the other rectangle (drawn red).
    labels : sequence of 2 str
        The bodies' names.
    time_s : float
        The contact time (s).
    density : float
        Points per metre of the point sets, said in the legend.
    ax : Axes, optional
        Draw into this axes (its figure is returned) instead of a new figure.
    title : str, optional
        The title; default says the time and how many points the point-set model finds inside.

    Returns
    -------
    Figure

    Examples
    --------
    >>> sq = [[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]]
    >>> rects = [sq, [[x + 2.0, y] for x, y in sq]]
    >>> pts = [[[0.5, 0.0], [0.9, 0.0]], [[1.5, 0.0], [2.5, 0.0]]]
    >>> fig = pointset_contact_figure(rects, pts, [[False, False], [False, False]], ("a", "b"), 1.0, 2.0)
    >>> fig.axes[0].get_title().splitlines()
    ['At first contact, t = 1 s: the exact rectangles touch,', 'the point sets have 0 points inside the other']
    """
    rect = as_array("corners", corners, (2, 4, 2))
    pts = as_array("points", points, (2, None, 2))
    ins = np.asarray(inside, dtype=bool)
    if ins.shape != pts.shape[:2]:
        raise InputError("inside", f"a mask of shape {pts.shape[:2]}, one per point", ins.shape)
    fig, ax = single_axes(ax, (7.0, 5.6))
    for k in range(2):
        ax.add_patch(Polygon(rect[k], closed=True, fc=_COLOURS[k], ec="k", lw=1.0, alpha=0.25, zorder=1))
        ax.add_patch(Polygon(rect[k], closed=True, fill=False, ec=_COLOURS[k], lw=1.6, zorder=3, label=labels[k]))
        out = pts[k][~ins[k]]
        ax.plot(*out.T, ".", color=_COLOURS[k], ms=2.5, zorder=2)
    hit = np.concatenate([pts[0][ins[0]], pts[1][ins[1]]])
    ax.plot(*hit.reshape(-1, 2).T, "o", mfc="none", mec="tab:red", ms=5, zorder=4, label="point inside the other body")
    ax.plot([], [], ".", color="0.3", label=f"point sets, {fmt_number(density)} points per m")
    x0, x1, y0, y1 = bounds(rect, pad=0.06)
    plan_axes(ax)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.legend(loc="best", fontsize=8, framealpha=0.9)
    n = int(ins.sum())
    ax.set_title(
        title
        or f"At first contact, t = {fmt_number(time_s, 3)} s: the exact rectangles touch,\nthe point sets have "
        f"{n} point{'s' * (n != 1)} inside the other",
        fontsize=9,
    )
    return fig
