"""The collision-probability figure: the upper bound over time (log scale), the limit, the Monte Carlo check.

Drawn from what :class:`coilpath.studies.probability.ProbabilityPeakResult` carries:
times, the bound at each, the peak and the Monte Carlo estimate at the peak with
its 95 % interval. Nothing is recomputed here.

Examples
--------
>>> fig = probability_figure([0.0, 1.0, 2.0], [1e-9, 2e-4, 1e-6], 1.0, 0.0, (0.0, 3.7e-4), p_max=1e-3)
>>> fig.axes[0].get_yscale()
'log'
"""

from __future__ import annotations

from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from ..errors import InputError
from .base import as_array, fmt_number, single_axes

__all__ = ["PROBABILITY_FLOOR", "probability_figure"]

#: Bounds below this are drawn at it (a log axis has no zero); said in the legend.
PROBABILITY_FLOOR = 1e-16


def probability_figure(
    t: ArrayLike,
    bound: ArrayLike,
    at_time_s: float,
    mc: float,
    mc_ci95: tuple[float, float],
    *,
    p_max: float | None = None,
    sigma_m: float | None = None,
    title: str | None = None,
) -> Figure:
    """Upper bound on the collision probability over time, with the limit and the Monte Carlo check at the peak.

    Parameters
    ----------
    t : array_like, shape (T,)
        Times (s).
    bound : array_like, shape (T,)
        The bound at each time, in [0, 1].
    at_time_s : float
        Time of the peak (s), where the Monte Carlo was run.
    mc : float
        Monte Carlo estimate at the peak.
    mc_ci95 : (float, float)
        Its 95 % interval.
    p_max : float, optional
        The limit, drawn as a horizontal line.
    sigma_m : float, optional
        The handle error (m), in the title.
    title : str, optional

    Returns
    -------
    Figure
    """
    tt = as_array("t", t, (None,))
    b = as_array("bound", bound, (tt.size,))
    if tt.size == 0:
        raise InputError("t", "at least one time", "none")
    fig, ax = single_axes(None, (7.5, 4.0))
    ax.set_yscale("log")
    floor = b < PROBABILITY_FLOOR
    ax.plot(tt, b.clip(PROBABILITY_FLOOR, 1.0), color="tab:blue", lw=1.0, label="upper bound (any pair)")
    if floor.any():
        ax.plot([], [], " ", label=f"bounds below {PROBABILITY_FLOOR:g} drawn at it ({int(floor.sum())} times)")
    lo, hi = float(mc_ci95[0]), float(mc_ci95[1])
    ax.errorbar(
        [at_time_s], [max(mc, PROBABILITY_FLOOR)],
        yerr=[[max(mc, PROBABILITY_FLOOR) - max(lo, PROBABILITY_FLOOR)], [max(hi - mc, 0.0)]],
        fmt="o", color="tab:orange", ms=4, capsize=3,
        label=f"Monte Carlo at the peak: {mc:.3g} (95 % ≤ {hi:.3g})",
    )  # fmt: skip
    if p_max is not None:
        ax.axhline(p_max, color="tab:red", lw=1.0, ls="--", label=f"limit p_max = {p_max:.3g}")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("P(two bodies in contact)")
    ax.grid(True, which="both", lw=0.3, alpha=0.5)
    ax.legend(loc="best", fontsize=8)
    sig = "" if sigma_m is None else f" (σ = {fmt_number(sigma_m)} m)"
    ax.set_title(title or f"Collision probability through the window{sig}", fontsize=10)
    return fig
