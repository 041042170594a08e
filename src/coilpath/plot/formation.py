"""The formation drawn as rectangles coloured by speed: the formation figure.

Every function takes arrays and the :class:`~coilpath.formation.Formation` (SI units:
m, m/s), never a study result: the caller passes what a result holds. The body
rectangles and their colours are :mod:`coilpath.plot.bodies`'.

Shapes: ``H`` handles, ``N = H - 1`` bodies, ``K`` instants, ``M`` points of a polyline.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import PolyCollection
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon
from numpy.typing import ArrayLike

from ..errors import InputError
from ..formation import Formation
from .base import (
    CIRCLE_STYLE,
    PATH_STYLE,
    ColourScale,
    FloatArray,
    as_array,
    bounds,
    circle_points,
    fmt_number,
    new_figure,
    plan_axes,
    polyline,
)
from .bodies import body_polygons, body_speeds

__all__ = ["draw_bodies", "formation_figure"]


def draw_bodies(
    ax: Axes, polys: FloatArray, values: FloatArray, norm: Normalize, cmap: str, lw: float = 0.3
) -> PolyCollection:
    """Add the body rectangles ``polys`` (N, 4, 2) to ``ax``, coloured by ``values`` (N,) on ``norm``."""
    pc = PolyCollection(polys, array=values, cmap=cmap, norm=norm, edgecolors="k", linewidths=lw, zorder=3)
    ax.add_collection(pc, autolim=False)
    return pc


def formation_figure(
    xy: ArrayLike | Sequence[ArrayLike],
    speed: ArrayLike | Sequence[ArrayLike],
    formation: Formation,
    path_xy: ArrayLike | None = None,
    times: Sequence[float | str] | None = None,
    *,
    turn_radius: float | None = None,
    ncols: int | None = None,
    velocity: ArrayLike | None = None,
    focus: int | None = None,
    window: tuple[float, float, float, float] | None = None,
    highlight: Sequence[int] = (),
    scale: ColourScale | None = None,
    title: str | None = None,
) -> Figure:
    """The formation drawn as rectangles coloured by speed, at one or several times.

    Parameters
    ----------
    xy : array_like, shape (H, 2) or (K, H, 2), or a list of K arrays (H, 2)
        Handle positions (m) at each of ``K`` instants; one subplot per instant.
    speed : array_like, shape (H,) or (K, H) (or body speeds, (N,) / (K, N))
        Speeds (m/s); a body is coloured by the mean of its two handles.
    formation : Formation
    path_xy : array_like, shape (M, 2), optional
        Path polyline (m), drawn thin behind the bodies.
    times : sequence of float or str, length K, optional
        Subplot labels: numbers are times in s (``"t = 60 s"``), strings are used as is.
    turn_radius : float, optional
        Radius (m) of a turning circle about the origin to draw, dashed.
    ncols : int, optional
        Subplot columns (default: up to 3).
    velocity : array_like, shape (H, 2) or (K, H, 2), optional
        Velocity of every handle (m/s), drawn as arrows from the handles (the paper's Fig. 2),
        one arrow length per m/s in all panels.
    focus : int, optional
        Frame each panel on the first ``focus`` bodies (from the lead) instead of the whole
        formation; arrows are drawn at their handles only.
    window : (x0, x1, y0, y1), optional
        The view (m) of every panel, e.g. the turning space; default the whole formation.
    highlight : sequence of int, optional
        Bodies outlined in red (e.g. the two that touch).
    scale : ColourScale, optional
        The speed colours; default the range over all instants.
    title : str, optional
        Figure title.

    Returns
    -------
    Figure
        All subplots share the same limits (each its own with ``focus``) and one colour bar
        "speed (m/s)". The lead handle is marked with a red dot.

    Examples
    --------
    >>> f = Formation.uniform(2, 2.0, 0.3, 0.2)
    >>> fig = formation_figure([[3.2, 0.0], [1.6, 0.0], [0.0, 0.0]], [1.0, 1.0, 1.0], f,
    ...                        velocity=[[1.0, 0.0]] * 3, highlight=(1,), title="two bodies")
    >>> fig.axes[0].collections[0].get_paths().__len__(), fig.get_suptitle()
    (2, 'two bodies')
    """
    p = np.asarray(xy, dtype=float)
    if p.ndim == 2:
        p = p[None]
    v = np.asarray(speed, dtype=float)
    if v.ndim == 1:
        v = v[None]
    H = formation.n_handles
    if p.ndim != 3 or p.shape[1:] != (H, 2):
        raise InputError("xy", f"arrays of shape (H, 2) with H = {H}", p.shape)
    K = p.shape[0]
    if v.shape[0] != K:
        raise InputError("speed", f"{K} speed rows, one per instant", v.shape)
    vb = body_speeds(v, formation.n_bodies)
    if times is not None and len(times) != K:
        raise InputError("times", f"{K} labels, one per instant", len(times))
    path = polyline("path_xy", path_xy)

    polys = body_polygons(p, formation)
    scale = scale or ColourScale()
    norm = scale.norm(vb)
    vel = None
    if velocity is not None:
        vel = as_array("velocity", np.asarray(velocity, dtype=float).reshape(-1, H, 2), (K, H, 2))
    n_arrows = H if focus is None else max(1, min(int(focus), formation.n_bodies)) + 1
    if window is not None:
        limits = [tuple(float(v) for v in window)] * K
    elif focus is None:
        limits = [bounds(polys, path, circle_points(turn_radius))] * K
    else:
        limits = [bounds(polys[i, : n_arrows - 1], pad=0.12) for i in range(K)]
    x0, x1, y0, y1 = limits[0]
    arrow_scale = 12.0 / max(x1 - x0, y1 - y0)  # 1 m/s is a twelfth of the panel (quiver: data units per arrow unit)

    ncols = min(K, 3) if ncols is None else max(1, min(int(ncols), K))
    nrows = math.ceil(K / ncols)
    panel = 4.2 if K > 1 else 6.0
    size = (panel * ncols + 1.0, panel * nrows + (0.4 if title else 0.0))
    share = focus is None
    title = title or f"Formation of {formation.n_bodies} bodies, coloured by speed"
    grid = _Grid(size, nrows, ncols, share, title.count("\n") + 1, times is not None)
    fig = new_figure(size, layout=None)  # placed by _Grid: a constrained layout was a third of this figure's time
    axes = fig.subplots(nrows, ncols, squeeze=False, sharex=share, sharey=share, gridspec_kw=grid.gridspec)
    used = []
    for i, ax in enumerate(axes.flat):
        if i >= K:
            ax.set_visible(False)
            continue
        used.append(ax)
        if path is not None:
            ax.plot(path[:, 0], path[:, 1], **PATH_STYLE)
        if turn_radius is not None:
            ax.add_patch(Circle((0.0, 0.0), turn_radius, **CIRCLE_STYLE))
        # Only the bodies in view (a window or focus shows part of the formation; the rest would still be written).
        lo, hi = polys[i].min(axis=1), polys[i].max(axis=1)
        x0, x1, y0, y1 = limits[i]
        seen = (hi[:, 0] >= x0) & (lo[:, 0] <= x1) & (hi[:, 1] >= y0) & (lo[:, 1] <= y1)
        lw = 0.25 if formation.n_bodies > 50 and share else 0.5
        pc = draw_bodies(ax, polys[i][seen], vb[i][seen], norm, scale.cmap, lw=lw)
        for k in highlight:
            ax.add_patch(Polygon(polys[i, int(k)], closed=True, fill=False, ec="tab:red", lw=1.6, zorder=4))
        ax.plot(p[i, 0, 0], p[i, 0, 1], "o", ms=3.5, color="tab:red", zorder=4)
        if vel is not None:
            a, w = p[i, :n_arrows], vel[i, :n_arrows]
            q = ax.quiver(*a.T, *w.T, angles="xy", scale_units="xy", scale=arrow_scale, width=0.004, zorder=5)
            if i == 0:
                ax.quiverkey(q, 0.86, 1.02, 1.0, "1 m/s", labelpos="E", fontproperties={"size": 8})
        if times is not None:
            lab = times[i]
            ax.set_title(lab if isinstance(lab, str) else f"t = {fmt_number(float(lab), 3)} s", fontsize=10)
        plan_axes(ax)
        ax.set_xlim(*limits[i][:2])
        ax.set_ylim(*limits[i][2:])
        if share:
            ax.label_outer()
    cb = fig.colorbar(pc, cax=fig.add_axes(grid.colorbar(0.85 if nrows == 1 else 0.6)))
    cb.set_label("speed (m/s)")
    cb.formatter.set_useOffset(False)
    cb.update_ticks()
    fig.suptitle(title, y=1.0 - grid.pad / size[1], va="top")
    return fig


class _Grid:
    """Where the panels, the colour bar and the title of a formation figure go (inches, as figure fractions).

    Fixed margins for what the figure holds: metre tick labels and axis labels on the outer
    panels (every panel's with ``share=False``), a title of ``title_lines`` lines, a label
    above each panel, the colour bar and its labels on the right. Equal-aspect panels then
    shrink into their cells, centred, as a constrained layout leaves them.
    """

    pad = 0.12  # in: the figure's edge
    left, bottom = 0.75, 0.5  # in: y / x tick labels and axis label ("−7.5", "y (m)")
    bar, bar_pad, bar_labels = 0.2, 0.2, 0.8  # in: the colour bar, the gap to it, its tick labels and label

    def __init__(self, size, nrows: int, ncols: int, share: bool, title_lines: int, panel_titles: bool):
        W, H = size
        self.W, self.H = W, H
        label = 0.28 if panel_titles else 0.0  # in: a panel's title line
        gap_x = 0.15 if share else self.left - 0.05  # in: between panels (each with its own tick labels unless shared)
        gap_y = (0.12 if share else self.bottom) + label
        top = self.pad + 0.24 * title_lines + 0.12 + label
        right = self.pad + self.bar_labels + self.bar + self.bar_pad
        cell_w = (W - self.left - self.pad - right - (ncols - 1) * gap_x) / ncols
        cell_h = (H - self.bottom - self.pad - top - (nrows - 1) * gap_y) / nrows
        self.gridspec = {
            "left": (self.left + self.pad) / W,
            "right": 1.0 - right / W,
            "bottom": (self.bottom + self.pad) / H,
            "top": 1.0 - top / H,
            "wspace": gap_x / cell_w,
            "hspace": gap_y / cell_h,
        }

    def colorbar(self, shrink: float) -> list[float]:
        """``[x0, y0, width, height]`` of the colour bar: ``shrink`` of the panels' height, centred on them."""
        g = self.gridspec
        h = shrink * (g["top"] - g["bottom"])
        x0 = g["right"] + self.bar_pad / self.W
        return [x0, 0.5 * (g["top"] + g["bottom"] - h), self.bar / self.W, h]
