"""The site drawn under the formation: boundary, obstacles, path, and the clearance to them over time.

Arrays only (SI units, m and s), as a space-clearance result holds them
(:class:`coilpath.studies.space.SpaceClearanceResult`): the boundary as a closed
polyline, the obstacles as polygons, the handles at one moment.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Polygon
from numpy.typing import ArrayLike

from ..formation import Formation
from .base import PATH_STYLE, ColourScale, as_array, bounds, fmt_number, new_figure, plan_axes, polyline
from .formation import body_polygons, body_speeds, draw_bodies

__all__ = ["draw_space", "space_clearance_figure", "space_figure"]

#: The boundary: a dark outline; obstacles: hatched grey.
BOUNDARY_STYLE = {"fill": False, "ec": "0.15", "lw": 1.4, "zorder": 2}
OBSTACLE_STYLE = {"fc": "0.8", "ec": "0.3", "lw": 0.8, "hatch": "///", "zorder": 2}


def draw_space(ax: Axes, outline: ArrayLike | None, obstacles: Sequence[ArrayLike] = ()) -> list:
    """Add the site to ``ax``: the boundary ``outline`` (M, 2) and each obstacle polygon (Q_k, 2) (m).

    Returns the patches drawn.

    Examples
    --------
    >>> fig = new_figure((3, 3))
    >>> ax = fig.add_subplot()
    >>> len(draw_space(ax, [[0, 0], [4, 0], [4, 4], [0, 4], [0, 0]], [[[1, 1], [2, 1], [2, 2]]]))
    2
    """
    out = []
    ring = polyline("outline", outline)
    if ring is not None:
        out.append(ax.add_patch(Polygon(ring, closed=True, **BOUNDARY_STYLE)))
    for k, o in enumerate(obstacles):
        out.append(ax.add_patch(Polygon(as_array(f"obstacles[{k}]", o, (None, 2)), closed=True, **OBSTACLE_STYLE)))
    return out


def space_figure(
    formation: Formation,
    moment: tuple[ArrayLike, ArrayLike, float | None],
    t: ArrayLike,
    clearance: dict[str, ArrayLike],
    *,
    site: tuple[ArrayLike | None, Sequence[ArrayLike]] = (None, ()),
    path_xy: ArrayLike | None = None,
    events: dict[str, float] | None = None,
    title: str | None = None,
) -> Figure:
    """The formation at one moment over the site (left) and each element's clearance over time (right).

    Parameters
    ----------
    formation : Formation
    moment : (xy, speed, time)
        The moment shown: every handle's position (m), shape (H, 2), and speed (m/s),
        shape (H,), for the bodies' colours; its time (s) or None.
    t : array_like, shape (T,)
        Times (s).
    clearance : dict of str to array_like, shape (T,)
        Each curve's label and its clearance (m): the boundary's, each obstacle's.
    site : (outline, obstacles)
        The site (m), as :func:`draw_space` takes them.
    path_xy : array_like, shape (M, 2), optional
        The path (m).
    events : dict of str to float, optional
        Labelled times (s) to mark, e.g. the first exit.
    title : str, optional

    Examples
    --------
    >>> f = Formation.uniform(2, 1.0, 0.4, 0.1)
    >>> xy = [[2.0, 0.0], [1.2, 0.0], [0.4, 0.0]]
    >>> ring = [[-1, -2], [4, -2], [4, 2], [-1, 2], [-1, -2]]
    >>> fig = space_figure(f, (xy, [1.0, 1.0, 1.0], 0.0), [0.0, 1.0], {"boundary": [1.0, 0.5]}, site=(ring, []))
    >>> len(fig.axes)
    3
    """
    xy, speed, at_time = moment
    outline, obstacles = site
    p = as_array("xy", xy, (formation.n_handles, 2))
    tt = as_array("t", t, (None,))
    polys = body_polygons(p, formation)
    v = body_speeds(as_array("speed", speed, (formation.n_handles,)), formation.n_bodies)
    fig = new_figure((11.0, 5.0))
    ax, axc = fig.subplots(1, 2, width_ratios=(1.1, 1.0))
    scale = ColourScale()
    ring, path = polyline("outline", outline), polyline("path_xy", path_xy)
    if path is not None:
        ax.plot(path[:, 0], path[:, 1], **PATH_STYLE)
    draw_space(ax, ring, obstacles)
    pc = draw_bodies(ax, polys, v, scale.norm(v), scale.cmap)
    fig.colorbar(pc, ax=ax, shrink=0.7, label="speed (m/s)")
    x0, x1, y0, y1 = bounds(polys.reshape(-1, 2), ring, *[np.asarray(o, dtype=float) for o in obstacles])
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    plan_axes(ax)
    ax.set_title("the site and the formation" + ("" if at_time is None else f" at t = {fmt_number(at_time)} s"))
    for label, values in clearance.items():
        axc.plot(tt, as_array(label, values, (tt.size,)), lw=1.0, label=label)
    axc.axhline(0.0, color="k", lw=0.6)
    for label, when in (events or {}).items():
        axc.axvline(when, color="tab:red", lw=0.8, ls="--")
        axc.annotate(f"{label}\n{when:.6f} s", (when, 0.0), textcoords="offset points", xytext=(4, 8), fontsize=8)
    if at_time is not None and not events:
        axc.axvline(at_time, color="0.4", lw=0.6, ls=":")
    axc.set_xlabel("t (s)")
    axc.set_ylabel("smallest clearance of any body (m)")
    axc.grid(True, lw=0.3, alpha=0.5)
    if clearance:
        axc.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return fig


def space_clearance_figure(result, formation: Formation, path_xy: ArrayLike | None = None) -> Figure:
    """:func:`space_figure` of a space-clearance result (its fields read, nothing computed).

    ``result`` is a :class:`coilpath.studies.space.SpaceClearanceResult`; the moment
    shown is its ``at_time_s`` (the first exit or contact, else the tightest time).
    """
    curves = {} if result.boundary is None else {"boundary": result.boundary}
    curves |= {f"obstacle {k}": result.obstacles[:, k] for k in range(result.obstacles.shape[1])}
    events = {"first exit": result.exit_time_s, "first contact": result.contact_time_s}
    verdict = "feasible" if result.feasible else "infeasible"
    return space_figure(
        formation,
        (result.at_xy, result.at_speed, result.at_time_s),
        result.t,
        curves,
        site=(result.space.outline(), result.space.obstacles),
        path_xy=path_xy,
        events={k: v for k, v in events.items() if v is not None},
        title=f"the {result.motion} in its space: {verdict}",
    )
