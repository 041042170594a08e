"""The agility figure: each agent's peak speed, accelerations and yaw rate along the chain, with the limits.

Drawn from what :class:`coilpath.studies.agility.AgilityResult` carries: for each quantity
the peak of every agent (handles, or bodies for the yaw rate), the overall peak (refined
between instants when it was) and the limit. Nothing is recomputed here.

Examples
--------
>>> fig = agility_figure(
...     {"speed": [1.0, 1.5, 1.4], "yaw_rate": [0.2, 0.9]},
...     units={"speed": "m/s", "yaw_rate": "rad/s"},
...     limits={"speed": 2.0, "yaw_rate": None},
...     overall={"speed": (1.6, 1)},
... )
>>> len(fig.axes), fig.axes[1].get_xlabel()
(2, 'body (front first)')
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from ..errors import InputError
from .base import as_array, fmt_number, new_figure

__all__ = ["agility_figure"]

_TITLES = {
    "speed": "speed",
    "accel": "|tangential acceleration|",
    "lateral_accel": "|lateral acceleration|",
    "yaw_rate": "|yaw rate|",
}


def agility_figure(
    values: Mapping[str, ArrayLike],
    *,
    units: Mapping[str, str],
    limits: Mapping[str, float | None],
    overall: Mapping[str, tuple[float, int]] | None = None,
    title: str = "peak of every agent over the motion",
) -> Figure:
    """One panel per quantity: the peak of every agent against its index, the limit as a line.

    Parameters
    ----------
    values : mapping of str to array_like, shape (N,)
        Each quantity's peak per agent (``"yaw_rate"`` per body, the others per handle).
    units : mapping of str to str
        Each quantity's unit.
    limits : mapping of str to float or None
        Each quantity's limit (no line for None).
    overall : mapping of str to (float, int), optional
        Each quantity's overall peak and its agent, drawn as a star when it is above the
        agent's own peak (refined between the instants).
    title : str

    Returns
    -------
    Figure

    Raises
    ------
    InputError
        No quantity, or a quantity without a unit.
    """
    if not values:
        raise InputError("values", "at least one quantity", "none")
    overall = overall or {}
    fig = new_figure((8.0, 2.1 * len(values) + 0.6))
    axes = fig.subplots(len(values), 1, squeeze=False)[:, 0]
    for ax, (name, v) in zip(axes, values.items(), strict=True):
        if name not in units:
            raise InputError("units", f"a unit for every quantity ({', '.join(values)})", name)
        v = as_array(name, v, (None,))
        unit = units[name]
        k = np.arange(v.size)
        ax.plot(k, v, marker=".", ms=3, lw=0.8, color="tab:blue", label="peak at the instants")
        if name in overall:
            peak, agent = overall[name]
            if agent < v.size and peak > v[agent]:
                ax.plot([agent], [peak], marker="*", ms=9, ls="", color="tab:orange", label="refined peak")
        limit = limits.get(name)
        if limit is not None:
            ax.axhline(limit, color="tab:red", ls="--", lw=1.0, label=f"limit {fmt_number(limit)} {unit}")
        ax.set_ylabel(f"{_TITLES.get(name, name)}\n({unit})", fontsize=8)
        ax.set_xlabel("body (front first)" if name == "yaw_rate" else "handle (front first)")
        ax.set_ylim(bottom=0.0)
        ax.grid(True, lw=0.3, alpha=0.5)
        ax.legend(fontsize=7, loc="upper right")
    axes[0].set_title(title)
    return fig
