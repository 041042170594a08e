"""Figures of the studies, from the numbers their results hold.

The turnaround S-curve, the clearance over time with the first contact, the handle
speeds, the speed ratio over the turn, the minimum-pitch search, the genetic
planner's history and curves, and a sweep's heat map. Every function takes arrays,
floats and small dicts (SI units: m, s, m/s) — or, for the heat map, the sweep's
table — that the caller reads from a study result; none computes any kinematics or
builds a path. The single-panel functions accept an optional ``ax`` to draw into an
existing :class:`~matplotlib.axes.Axes` (and return its figure).

Shapes: ``H`` handles, ``T`` times, ``M`` points of a polyline, ``P`` pitches, ``G``
generations.
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon
from matplotlib.ticker import MaxNLocator
from numpy.typing import ArrayLike

from ..errors import InputError
from .base import (
    CIRCLE_STYLE,
    ColourScale,
    as_array,
    bounds,
    fmt_number,
    new_figure,
    plan_axes,
    polyline,
    single_axes,
)

__all__ = [
    "axis_label",
    "clearance_figure",
    "ga_curves_figure",
    "ga_history_figure",
    "pitch_margin_figure",
    "speed_heatmap",
    "speed_ratio_figure",
    "sweep_heatmap_figure",
    "turnaround_figure",
]


#: The parameters every single-panel figure takes from :func:`_frame`, put into their docstrings
#: at ``%(frame)s`` (the way matplotlib's ``_docstring.interpd`` does): written once, not once a figure.
_FRAME_DOC = """ax : Axes, optional
        Draw into this axes (its figure is returned) instead of a new figure.
    title : str, optional
        The title; default the one said above."""


def _frame(figsize: tuple[float, float], margins: tuple[float, float, float, float] | None = None):
    """Decorator: the frame of a single-panel figure around ``draw(ax, ...) -> default title``.

    The figure function takes ``draw``'s arguments after ``ax`` plus the keywords ``ax`` (an
    axes to draw into, else a new figure of ``figsize`` inches) and ``title`` (else the one
    ``draw`` returns, or ``(title, pad)``), and returns the figure. ``margins``: the new
    figure's fixed ``(left, bottom, right, top)`` inches around its axes (:func:`single_axes`;
    default a constrained layout), for the figures of every run.
    """

    def decorate(draw: Callable[..., str | tuple[str, float]]) -> Callable[..., Figure]:
        sig = inspect.signature(draw)
        kw = inspect.Parameter.KEYWORD_ONLY
        params = [*list(sig.parameters.values())[1:]]
        params += [inspect.Parameter("ax", kw, default=None, annotation="Axes | None")]
        params += [inspect.Parameter("title", kw, default=None, annotation="str | None")]

        @functools.wraps(draw)
        def figure(*args: Any, ax: Axes | None = None, title: str | None = None, **kwargs: Any) -> Figure:
            fig, axes = single_axes(ax, figsize, margins)
            default = draw(axes, *args, **kwargs)
            text, pad = default if isinstance(default, tuple) else (default, None)
            axes.set_title(title or text, fontsize=10, pad=pad)
            return fig

        figure.__signature__ = sig.replace(parameters=params, return_annotation="Figure")  # type: ignore[attr-defined]
        figure.__doc__ = (draw.__doc__ or "") % {"frame": _FRAME_DOC}
        del figure.__wrapped__  # the signature above is the figure's, not draw's
        return figure

    return decorate


def _cap(ax: Axes, values: np.ndarray, horizon: ArrayLike | None, what: str) -> None:
    """Mark the level ``horizon`` (m; one, or one per value) at which ``values`` are capped, when any reaches it."""
    if horizon is None:
        return
    h = as_array("horizon", np.broadcast_to(np.asarray(horizon, dtype=float), values.shape), values.shape)
    at_cap = values >= h * (1.0 - 1e-12)
    if at_cap.any():
        level = float(h[at_cap].max())
        ax.axhline(
            level, color="tab:gray", lw=0.9, ls=":", zorder=1,
            label=f"{what} capped at {fmt_number(level)} m ({int(at_cap.sum())} samples): at least this",
        )  # fmt: skip


def _finish(ax: Axes, xlabel: str, ylabel: str, legend_loc: str = "best") -> None:
    """The finish of every curve figure: axis labels, a light grid, a small legend."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, lw=0.3, alpha=0.5)
    ax.legend(loc=legend_loc, fontsize=8)


# --------------------------------------------------------------------------- turnaround


_TURN_KEYS = ("turn_radius", "entry", "exit", "centres", "radii", "join", "arc1_xy", "arc2_xy")


@_frame((6.4, 6.0), margins=(0.75, 0.55, 0.2, 0.6))
def turnaround_figure(ax: Axes, geometry: Mapping[str, object]) -> str:
    """The turnaround S-curve inside the turning circle; titled with its length and radii.

    Parameters
    ----------
    geometry : mapping
        ``turn_radius`` (float, m); ``entry``, ``exit``, ``join`` (2,) points (m);
        ``centres`` (2, 2) arc centres C1, C2 (m); ``radii`` (2,) r1, r2 (m);
        ``arc1_xy``, ``arc2_xy`` (M, 2) arc polylines (m). Optional:
        ``in_spiral_xy``, ``out_spiral_xy`` (M, 2) polylines (m), ``length`` (float,
        m) of the S-curve, shown in the title.
    %(frame)s

    Returns
    -------
    Figure
    """
    missing = [k for k in _TURN_KEYS if k not in geometry]
    if missing:
        raise InputError("geometry", f"a mapping with keys {', '.join(_TURN_KEYS)}", f"missing {', '.join(missing)}")
    R = float(geometry["turn_radius"])
    entry = as_array("geometry.entry", geometry["entry"], (2,))
    exit_ = as_array("geometry.exit", geometry["exit"], (2,))
    join = as_array("geometry.join", geometry["join"], (2,))
    centres = as_array("geometry.centres", geometry["centres"], (2, 2))
    radii = as_array("geometry.radii", geometry["radii"], (2,))
    arcs = [polyline(f"geometry.arc{i}_xy", geometry[f"arc{i}_xy"]) for i in (1, 2)]
    spirals = [polyline(f"geometry.{k}", geometry.get(k)) for k in ("in_spiral_xy", "out_spiral_xy")]

    for xy_, lab, style in zip(spirals, ("in-spiral", "out-spiral"), ("-", "--"), strict=True):
        if xy_ is not None:
            ax.plot(xy_[:, 0], xy_[:, 1], style, color="0.6", lw=0.8, label=lab, zorder=1)
    ax.add_patch(Circle((0.0, 0.0), R, **{**CIRCLE_STYLE, "label": f"turning circle R = {fmt_number(R)} m"}))
    colours = ("tab:blue", "tab:orange")
    ends = ((entry, join), (join, exit_))
    for i in range(2):
        c, r, arc = centres[i], radii[i], arcs[i]
        ax.plot(
            arc[:, 0], arc[:, 1], color=colours[i], lw=2.2, label=f"arc {i + 1}, r{i + 1} = {fmt_number(r)} m", zorder=3
        )
        ax.plot(*c, "+", color=colours[i], ms=10, mew=1.8, zorder=4)
        ax.annotate(f"C{i + 1}", c, xytext=(5, 5), textcoords="offset points", color=colours[i], fontsize=9)
        for q in ends[i]:  # radius lines from the centre to the arc's ends
            ax.plot([c[0], q[0]], [c[1], q[1]], ":", color=colours[i], lw=0.8, zorder=2)
    ax.plot(*join, "D", color="k", ms=5, zorder=5, label="join point")
    for q, lab, mk in ((entry, "entry", "o"), (exit_, "exit", "s")):
        ax.plot(*q, mk, color="tab:green" if lab == "entry" else "tab:purple", ms=7, zorder=5)
        ax.annotate(
            f"{lab}\n({q[0]:.3f}, {q[1]:.3f})",
            q,
            xytext=(18 * np.sign(q[0] or 1.0), 18 * np.sign(q[1] or 1.0)),
            textcoords="offset points",
            fontsize=8,
            ha="left" if q[0] >= 0 else "right",
            va="bottom" if q[1] >= 0 else "top",
            bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "0.7", "alpha": 0.9},
            arrowprops={"arrowstyle": "-", "color": "0.4", "lw": 0.6},
            zorder=6,
        )
    ax.annotate(f"join\n({join[0]:.3f}, {join[1]:.3f})", join, xytext=(8, -14), textcoords="offset points", fontsize=8)
    plan_axes(ax)
    lim = 1.15 * R
    x0, x1, y0, y1 = bounds(*arcs, centres, np.array([[-lim, -lim], [lim, lim]]), pad=0.02)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.legend(loc="upper left", fontsize=7.5, framealpha=0.9)
    title = "Turnaround S-curve"
    if "length" in geometry:
        title += f", length {fmt_number(float(geometry['length']))} m"
    return title + f"\nr1 = {fmt_number(radii[0])} m, r2 = {fmt_number(radii[1])} m, R = {fmt_number(R)} m"


# --------------------------------------------------------------------------- clearance


@_frame((7.5, 4.5), margins=(0.95, 0.55, 0.15, 0.35))
def clearance_figure(
    ax: Axes,
    t: ArrayLike,
    clearance: ArrayLike,
    contact_time: float | None = None,
    inset: Mapping[str, object] | None = None,
    *,
    horizon: float | None = None,
    inset_bounds: tuple[float, float, float, float] = (0.56, 0.5, 0.42, 0.46),
) -> str:
    """Minimum clearance between non-adjacent bodies over time, with the first contact ("Clearance between …").

    Parameters
    ----------
    t : array_like, shape (T,)
        Times (s).
    clearance : array_like, shape (T,)
        Signed clearance (m): > 0 apart, < 0 overlapping.
    contact_time : float or None
        Time of first contact (s), marked with a vertical line and a label.
    inset : mapping or None
        ``{"rect_a": (4, 2), "rect_b": (4, 2), "labels": (str, str)}``: the two
        touching bodies' rectangles (m), drawn in an inset plan view.
    horizon : float, optional
        The level (m) at which ``clearance`` is capped (a search's horizon): drawn and said
        in the legend, so a flat stretch there reads "at least this", not "this".
    inset_bounds : (x0, y0, width, height), default upper right
        Inset position in axes fractions.
    %(frame)s

    Returns
    -------
    Figure
    """
    t = as_array("t", t, (None,))
    c = as_array("clearance", clearance, (t.size,))
    ax.plot(t, c, color="tab:blue", lw=1.2, label="minimum clearance")
    _cap(ax, c, horizon, "clearance")
    ax.axhline(0.0, color="k", lw=0.8)
    neg = c < 0
    if neg.any():
        ax.fill_between(t, c, 0.0, where=neg, color="tab:red", alpha=0.25, lw=0, label="overlap")
    if contact_time is not None:
        tc = float(contact_time)
        ax.axvline(tc, color="tab:red", lw=1.0, ls="--")
        ax.plot([tc], [0.0], "o", color="tab:red", ms=6, zorder=5, label=f"first contact t = {tc:.3f} s")
    ax.set_xlim(float(t[0]), float(t[-1]))
    _finish(ax, "time (s)", "clearance (m)", "lower left")
    if inset is not None:
        ra = as_array("inset.rect_a", inset["rect_a"], (4, 2))
        rb = as_array("inset.rect_b", inset["rect_b"], (4, 2))
        labels = tuple(inset.get("labels", ("body a", "body b")))
        ia = ax.inset_axes(inset_bounds)
        for r, lab, col in zip((ra, rb), labels, ("tab:orange", "tab:green"), strict=True):
            ia.add_patch(Polygon(r, closed=True, fc=col, ec="k", lw=0.8, alpha=0.6, label=lab))
        x0, x1, y0, y1 = bounds(ra, rb, pad=0.12)
        ia.set_xlim(x0, x1)
        ia.set_ylim(y0, y1)
        ia.set_aspect("equal", adjustable="box")
        ia.tick_params(labelsize=6)
        ia.set_xlabel("x (m)", fontsize=7, labelpad=1)
        ia.set_ylabel("y (m)", fontsize=7, labelpad=1)
        ia.legend(fontsize=6, loc="best", framealpha=0.8)
        ia.set_title("at first contact" if contact_time is not None else "closest pair", fontsize=7)
    return "Clearance between non-adjacent bodies"


# --------------------------------------------------------------------------- speeds


@_frame((7.5, 4.8), margins=(0.75, 0.55, 0.85, 0.35))
def speed_heatmap(
    ax: Axes,
    t: ArrayLike,
    speed: ArrayLike,
    *,
    scale: ColourScale | None = None,
) -> str:
    """Speed of every handle over time as a heat map (time on x, handle on y), "Handle speeds (H handles)".

    Parameters
    ----------
    t : array_like, shape (T,)
        Times (s); a uniform grid is drawn with ``imshow`` (cells centred on the
        times), a non-uniform one with a rasterised ``pcolormesh``.
    speed : array_like, shape (T, H)
        Handle speeds (m/s).
    scale : ColourScale, optional
        Colour limits (m/s) and map; default the range of ``speed``.
    %(frame)s

    Returns
    -------
    Figure
    """
    t = as_array("t", t, (None,))
    v = as_array("speed", speed, (t.size, None))
    T, H = v.shape
    fig = ax.get_figure()
    dt = np.diff(t)
    uniform = T < 2 or (dt.min() > 0 and np.allclose(dt, dt.mean(), rtol=1e-6, atol=0))
    half = 0.5 * (float(dt.mean()) if T > 1 else 1.0)
    scale = scale or ColourScale()
    norm = scale.norm(v)
    if uniform:
        im = ax.imshow(
            v.T,
            origin="lower",
            aspect="auto",
            interpolation="nearest",
            extent=(float(t[0]) - half, float(t[-1]) + half, -0.5, H - 0.5),
            cmap=scale.cmap,
            norm=norm,
        )
    else:
        edges = np.concatenate([[t[0] - 0.5 * dt[0]], 0.5 * (t[1:] + t[:-1]), [t[-1] + 0.5 * dt[-1]]])
        im = ax.pcolormesh(edges, np.arange(H + 1) - 0.5, v.T, cmap=scale.cmap, norm=norm, rasterized=True)
    cb = fig.colorbar(im, ax=ax, pad=0.02)
    cb.set_label("speed (m/s)")
    cb.formatter.set_useOffset(False)
    cb.update_ticks()
    ax.set_xlabel("time (s)")
    ax.set_ylabel("handle index (0 = lead)")
    return f"Handle speeds ({H} handles)"


@_frame((9.6, 4.5), margins=(0.8, 0.55, 2.8, 0.5))  # the legend beside the axes
def speed_ratio_figure(
    ax: Axes,
    t: ArrayLike,
    ratio: ArrayLike,
    peak_time: float,
    peak_ratio: float,
    peak_handle: int,
    *,
    phases: Mapping[str, float] | None = None,
) -> tuple[str, float]:
    """Speed ratio ``v_k / v_0`` over the turn, with the peak marked ("Speed ratio over the turn").

    Parameters
    ----------
    t : array_like, shape (T,)
        Times (s).
    ratio : array_like, shape (T, H) or (T,)
        Speed ratio of every handle (dimensionless), or already its maximum over
        handles. With (T, H) the maximum over handles is drawn bold and the
        ``peak_handle`` curve thin.
    peak_time : float
        Time of the peak (s).
    peak_ratio : float
        Peak ratio (dimensionless).
    peak_handle : int
        Handle at which the peak occurs.
    phases : mapping of str to float, optional
        Phase start times (s), e.g. ``{"arc 1": 0.0, "arc 2": 9.1, "out-spiral": 13.6}``,
        drawn as labelled vertical lines.
    %(frame)s

    Returns
    -------
    Figure
    """
    t = as_array("t", t, (None,))
    r = np.asarray(ratio, dtype=float)
    if r.ndim == 2:
        r = as_array("ratio", r, (t.size, None))
        rmax = np.nanmax(r, axis=1)
    else:
        r = as_array("ratio", r, (t.size,))
        rmax = r
    ax.plot(t, rmax, color="tab:blue", lw=1.6, label="maximum over handles")
    k = int(peak_handle)
    drawn = [rmax]
    if r.ndim == 2 and 0 <= k < r.shape[1]:
        ax.plot(t, r[:, k], color="tab:orange", lw=0.9, ls="--", label=f"handle {k}")
        drawn.append(r[:, k])
    ax.axhline(1.0, color="0.5", lw=0.7, ls=":")
    label = f"peak {peak_ratio:.6f} at t = {peak_time:.2f} s, handle {k}"
    ax.plot([peak_time], [peak_ratio], "v", color="tab:red", ms=8, zorder=5, label=label)
    if phases:  # named above the axes, off the curves
        for name, ts in phases.items():
            ax.axvline(float(ts), color="0.35", lw=0.7, ls="--")
            ax.text(float(ts), 1.01, name, transform=ax.get_xaxis_transform(), fontsize=7, ha="center", va="bottom")
    ax.set_xlim(float(t[0]), float(t[-1]))
    # Every drawn curve inside the axes: the range of all of them (and the peak), not of the maximum only.
    vals = np.concatenate([d[np.isfinite(d)] for d in drawn] + [np.array([1.0, float(peak_ratio)])])
    lo, hi = float(vals.min()), float(vals.max())
    pad = 0.05 * (hi - lo + 1e-9)
    ax.set_ylim(lo - pad, hi + pad)
    _finish(ax, "time (s)", "speed ratio v / v₀ (–)", "upper left")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0.0)  # beside the data
    return "Speed ratio over the turn", 14.0  # room for the phase names under the title


# --------------------------------------------------------------------------- pitch


@_frame((7.0, 4.5), margins=(0.95, 0.55, 0.15, 0.35))
def pitch_margin_figure(
    ax: Axes,
    pitch: ArrayLike,
    margin: ArrayLike,
    min_pitch: float,
    *,
    horizon: ArrayLike | None = None,
    probes: tuple[ArrayLike, ArrayLike] | None = None,
) -> str:
    """Clearance margin against pitch from the minimum-pitch search ("Minimum-pitch search: P scan pitches").

    Parameters
    ----------
    pitch : array_like, shape (P,)
        Pitches evaluated (m), any order.
    margin : array_like, shape (P,)
        Margin at each pitch (m): >= 0 where the formation reaches the turning
        circle without contact.
    min_pitch : float
        The minimum admissible pitch (m), marked.
    horizon : float or array_like of shape (P,), optional
        The level (m) at which the margins are capped (the scan's horizon, one or one per
        pitch), drawn and said.
    probes : (array_like, array_like), optional
        Every pitch (m) the search tested after the scan and its margin (m), drawn as small
        markers (the bisection closing in on the minimum).
    %(frame)s

    Returns
    -------
    Figure
    """
    p = as_array("pitch", pitch, (None,))
    m = as_array("margin", margin, (p.size,))
    order = np.argsort(p)
    p, m = p[order], m[order]
    if horizon is not None and np.ndim(horizon) == 1:
        horizon = as_array("horizon", horizon, (p.size,))[order]
    ok = m >= 0
    ax.plot(p, m, color="tab:blue", lw=1.0, zorder=2)
    ax.plot(p[ok], m[ok], "o", color="tab:green", ms=3.5, label="admissible", zorder=3)
    ax.plot(p[~ok], m[~ok], "x", color="tab:red", ms=4.5, label="contact before the circle", zorder=3)
    if probes is not None:
        pp = as_array("probes[0]", probes[0], (None,))
        pm = as_array("probes[1]", probes[1], (pp.size,))
        ax.plot(pp, pm, ".", color="0.3", ms=3, zorder=3, label=f"search steps ({pp.size})")
    _cap(ax, m, horizon, "margin")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.axvline(float(min_pitch), color="tab:purple", lw=1.0, ls="--")
    ax.plot([min_pitch], [0.0], "D", color="tab:purple", ms=6, zorder=4, label=f"minimum pitch {min_pitch:.6f} m")
    _finish(ax, "pitch (m)", "clearance margin (m)")
    return f"Minimum-pitch search: {p.size} scan pitches"


# --------------------------------------------------------------------------- GA


@_frame((7.0, 4.5))
def ga_history_figure(
    ax: Axes,
    best: ArrayLike,
    mean: ArrayLike,
    *,
    ylabel: str = "fitness: turnaround length (m)",
) -> str:
    """Best and mean fitness per generation of the genetic planner ("Genetic planner: fitness per generation").

    Parameters
    ----------
    best, mean : array_like, shape (G,)
        Best and population-mean fitness of generations 1 .. G (in the unit named by
        ``ylabel``; NaN/inf, e.g. infeasible, are left as gaps).
    ylabel : str, default "fitness: turnaround length (m)"
    %(frame)s

    Returns
    -------
    Figure
    """
    b = as_array("best", best, (None,))
    m = as_array("mean", mean, (b.size,))
    g = np.arange(1, b.size + 1)
    ax.plot(g, np.where(np.isfinite(m), m, np.nan), color="tab:orange", lw=1.0, label="population mean")
    ax.plot(g, np.where(np.isfinite(b), b, np.nan), color="tab:blue", lw=1.6, label="best")
    ax.set_xlim(1, max(int(b.size), 2))
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # generations are whole numbers
    _finish(ax, "generation", ylabel)
    return "Genetic planner: fitness per generation"


@_frame((6.4, 6.0))
def ga_curves_figure(
    ax: Axes,
    curves: Sequence[ArrayLike],
    generations: Sequence[int],
    turn_radius: float,
    *,
    in_spiral_xy: ArrayLike | None = None,
    out_spiral_xy: ArrayLike | None = None,
) -> str:
    """Best turnaround curve of several generations, overlaid in the turning circle ("… by generation").

    The paper's Fig. 8: later generations are drawn darker.

    Parameters
    ----------
    curves : sequence of array_like, each (M, 2)
        Curve polylines (m), one per entry of ``generations``.
    generations : sequence of int
        Generation number of each curve (legend labels).
    turn_radius : float
        Turning circle radius (m), centred at the origin.
    in_spiral_xy, out_spiral_xy : array_like, shape (M, 2), optional
        Spiral polylines (m) for context.
    %(frame)s

    Returns
    -------
    Figure
    """
    if len(curves) != len(generations):
        raise InputError("generations", f"{len(curves)} generation numbers, one per curve", len(generations))
    cs = [polyline(f"curves[{i}]", c) for i, c in enumerate(curves)]
    R = float(turn_radius)
    for xy_, style in (
        (polyline("in_spiral_xy", in_spiral_xy), "-"),
        (polyline("out_spiral_xy", out_spiral_xy), "--"),
    ):
        if xy_ is not None:
            ax.plot(xy_[:, 0], xy_[:, 1], style, color="0.7", lw=0.7, zorder=1)
    ax.add_patch(Circle((0.0, 0.0), R, **{**CIRCLE_STYLE, "label": f"turning circle R = {fmt_number(R)} m"}))
    cmap = matplotlib.colormaps["plasma_r"]
    n = len(cs)
    for i, (c, g) in enumerate(zip(cs, generations, strict=True)):
        col = cmap(0.15 + 0.8 * (i / max(n - 1, 1)))
        ax.plot(c[:, 0], c[:, 1], color=col, lw=1.0 + 1.2 * (i == n - 1), label=f"generation {int(g)}", zorder=2 + i)
    plan_axes(ax)
    lim = 1.1 * R
    x0, x1, y0, y1 = bounds(*cs, np.array([[-lim, -lim], [lim, lim]]), pad=0.02)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.legend(fontsize=7.5, loc="upper left", framealpha=0.9)
    return "Best turnaround curve by generation"


# --------------------------------------------------------------------------- sweep


_FIELD_UNITS = {
    "path.pitch": "m",
    "path.start_turns": "turns",
    "motion.lead_speed": "m/s",
    "turn.pitch": "m",
    "turn.radius": "m",
    "turn.arc_ratio": "–",
    "turn.entry_radius": "m",
    "limits.speed_limit": "m/s",
    "uncertainty.sigma": "m",
    "max_speed.peak_ratio": "–",
}
#: The names of the scenario fields a sweep varies and of its main results, for axis labels.
_FIELD_NAMES = {
    "path.pitch": "spiral pitch",
    "path.start_turns": "start of the lead",
    "motion.lead_speed": "lead speed",
    "turn.pitch": "pitch of the turnaround spirals",
    "turn.radius": "turning radius R",
    "turn.arc_ratio": "arc ratio r1/r2",
    "turn.entry_radius": "entry radius R'",
    "limits.speed_limit": "speed limit",
    "uncertainty.sigma": "position error σ",
    "first_contact.time_s": "first-contact time",
    "min_pitch.pitch_m": "minimum pitch",
    "turnaround.length_m": "turnaround length",
    "turnaround.radii_m.0": "turnaround: arc radius r1",
    "turnaround.radii_m.1": "turnaround: arc radius r2",
    "max_speed.speed_mps": "maximum lead speed",
    "max_speed.peak_ratio": "peak speed ratio",
}
_SUFFIX_UNITS = (("_mps", "m/s"), ("_rad", "rad"), ("_m", "m"), ("_s", "s"))


def sweep_heatmap_figure(
    table: Any,
    x: str | None = None,
    y: str | None = None,
    value: str | None = None,
    *,
    at: Mapping[str, float] | None = None,
    cmap: str = "viridis",
    title: str | None = None,
) -> Figure:
    """Heat map of one result of a sweep over two of its parameters.

    Parameters
    ----------
    table : SweepResult
        The sweep's table (:class:`coilpath.sweep.SweepResult`); the values come
        from its :meth:`~coilpath.sweep.SweepResult.value_grid`.
    x, y, value : str, optional
        Column names; default the scenario's ``[sweep.heatmap]``.
    at : mapping, optional
        Values of the other parameters (default: the first value of each).
    cmap : str, default "viridis"
    title : str, optional
        The title; default "<scenario name>: <value>".

    Returns
    -------
    Figure
        Cells centred on the grid values; points without a value (errors) are
        left grey.

    Raises
    ------
    CoilpathError
        No heat-map axes given or set, or a name that is not a column.
    """
    g = table.value_grid(x, y, value, at=at)
    xs, ys, z = g.xs, g.ys, g.z
    fig = new_figure((6.4, 4.8))
    ax = fig.add_subplot()
    ax.set_facecolor("0.85")
    finite = np.isfinite(z)
    vmin, vmax = (float(z[finite].min()), float(z[finite].max())) if finite.any() else (0.0, 1.0)
    if vmin == vmax:
        vmin, vmax = vmin - 0.5, vmax + 0.5
    mesh = ax.pcolormesh(
        _edges(xs), _edges(ys), np.ma.masked_invalid(z), cmap=cmap, vmin=vmin, vmax=vmax, shading="flat"
    )
    cb = fig.colorbar(mesh, ax=ax, pad=0.02)
    cb.set_label(axis_label(g.value))
    ax.set_xlabel(axis_label(g.x))
    ax.set_ylabel(axis_label(g.y))
    if len(xs) <= 12:
        ax.set_xticks(xs)
    if len(ys) <= 12:
        ax.set_yticks(ys)
    n_bad = int((~finite).sum())
    parts = [title or f"{g.name}: {_FIELD_NAMES.get(g.value) or _spelled_out(g.value)}"]
    if g.fixed:
        parts.append(", ".join(f"{axis_label(p)} = {v:g}" for p, v in g.fixed.items()))
    if n_bad:
        parts.append(f"grey: no value ({n_bad} point{'s' * (n_bad != 1)})")
    ax.set_title("\n".join(parts), fontsize=10)
    return fig


def _edges(v: Sequence[float]) -> np.ndarray:
    """Cell edges around sorted centres ``v`` (midpoints; half a step beyond the ends)."""
    a = np.asarray(v, dtype=float)
    if a.size == 1:
        return np.array([a[0] - 0.5, a[0] + 0.5])
    mid = 0.5 * (a[1:] + a[:-1])
    return np.concatenate(([a[0] - (mid[0] - a[0])], mid, [a[-1] + (a[-1] - mid[-1])]))


def axis_label(name: str) -> str:
    """A sweep column as a person would name it, with its unit: ``"turning radius R (m)"`` for ``turn.radius``.

    Known fields and results have their names; any other column is spelled out from its
    parts (underscores as spaces, the unit read from its suffix, list items numbered from 1).

    Examples
    --------
    >>> axis_label("turn.radius"), axis_label("max_speed.speed_mps"), axis_label("path.start_turns")
    ('turning radius R (m)', 'maximum lead speed (m/s)', 'start of the lead (turns)')
    >>> axis_label("turnaround.radii_m.0"), axis_label("turn.arc_ratio"), axis_label("max_speed.handle")
    ('turnaround: arc radius r1 (m)', 'arc ratio r1/r2 (–)', 'max speed: handle')
    """
    unit = _unit(name)
    human = _FIELD_NAMES.get(name) or _spelled_out(name)
    return f"{human} ({unit})" if unit else human


def _spelled_out(name: str) -> str:
    """``"max_speed.at_time_s"`` → ``"max speed: at time"``; list items ``.0``, ``.1`` → ``1``, ``2``."""
    parts = name.split(".")
    items = []
    while len(parts) > 1 and parts[-1].isdigit():
        items.insert(0, str(int(parts.pop()) + 1))
    leaf = parts[-1]
    for suffix, _ in _SUFFIX_UNITS:
        if leaf.endswith(suffix):
            leaf = leaf[: -len(suffix)]
            break
    text = " ".join([leaf.replace("_", " "), *items])
    return f"{parts[0].replace('_', ' ')}: {text}" if len(parts) > 1 else text


def _unit(name: str) -> str:
    if name in _FIELD_UNITS:
        return _FIELD_UNITS[name]
    leaf = name.split(".")
    while leaf and leaf[-1].isdigit():
        leaf.pop()
    tail = leaf[-1] if leaf else ""
    for suffix, unit in _SUFFIX_UNITS:
        if tail.endswith(suffix):
            return unit
    return ""
