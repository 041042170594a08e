"""The time-optimal lead speed along the path, with what limits it.

Drawn from the arrays a :class:`~coilpath.studies.speed_profile.SpeedProfileResult` holds:
the schedule's knots and speeds, the lead speed each binding agent allows at each knot
(``limit_speed``) and the constant-speed answer.

Examples
--------
>>> import numpy as np
>>> s = np.linspace(0.0, 10.0, 11)
>>> fig = speed_profile_figure(s, np.minimum(2.0, 1.0 + 0.2 * s), 1.0, limit_speed=np.full((11, 1), 2.0),
...                            limit_agents=[3])
>>> [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
['time-optimal lead speed', 'constant speed 1 m/s', 'allowed by handle 3']
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from ..errors import InputError
from .base import as_array, fmt_number, single_axes

__all__ = ["speed_profile_figure"]


def speed_profile_figure(
    s: ArrayLike,
    lead_speed: ArrayLike,
    constant_speed: float,
    *,
    limit_speed: ArrayLike | None = None,
    limit_agents: Sequence[int] = (),
    title: str = "time-optimal lead speed through the turn",
    ax: Axes | None = None,
    origin: str = "the entry",
) -> Figure:
    """Lead speed along the path (m/s against the lead's arc position, m), the limit curves and the constant speed.

    Parameters
    ----------
    s, lead_speed : array_like, shape (N,)
        Knots of lead arc position (m) and the schedule's lead speed there (m/s).
    constant_speed : float
        The largest constant lead speed meeting the same limits (m/s), drawn as a line.
    limit_speed : array_like, shape (N, K), optional
        The lead speed each binding agent allows at each knot (m/s): its speed and lateral limits.
    limit_agents : sequence of K ints
        Those agents' handles (for the legend).
    title : str
    ax : Axes, optional
        Draw into this axes instead of a new figure.
    origin : str, default "the entry"
        Where ``s = 0`` is, for the axis label ("the route's start" on a route).

    Returns
    -------
    Figure
    """
    s = as_array("s", s, (None,))
    v = as_array("lead_speed", lead_speed, (s.size,))
    agents = [int(k) for k in limit_agents]
    lim = None if limit_speed is None else as_array("limit_speed", limit_speed, (s.size, len(agents)))
    if not np.isfinite(constant_speed) or constant_speed <= 0:
        raise InputError("constant_speed", "> 0 m/s", constant_speed)
    fig, ax = single_axes(ax, (8.0, 4.2))
    ax.plot(s, v, color="tab:blue", lw=1.6, label="time-optimal lead speed", zorder=3)
    ax.axhline(
        constant_speed, color="tab:red", lw=1.0, ls="--", label=f"constant speed {fmt_number(constant_speed)} m/s"
    )
    top = 1.25 * max(float(v.max()), constant_speed)
    if lim is not None:
        for j, k in enumerate(agents):
            # The limit of an agent far from binding is off the chart: clip it to the axes.
            ax.plot(s, np.minimum(lim[:, j], 2.0 * top), lw=0.8, alpha=0.8, label=f"allowed by handle {k}")
    ax.set_ylim(0.0, top)
    ax.set_xlim(float(s[0]), float(s[-1]))
    ax.set_xlabel(f"lead arc position s (m), 0 at {origin}")
    ax.set_ylabel("lead speed (m/s)")
    ax.set_title(title)
    ax.grid(True, lw=0.3, alpha=0.5)
    ax.legend(fontsize=8, loc="lower left")
    return fig
