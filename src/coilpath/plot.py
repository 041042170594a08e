"""Figures and animation of an echelon, from plain numpy arrays.

Every function here takes arrays, floats and small dicts (SI units: m, s, m/s), never
a study result object, so the plots stay decoupled from the studies. Figures are
built with :class:`matplotlib.figure.Figure` on an Agg canvas — no pyplot, no global
backend switch, no global style — so importing this module never changes a user's
matplotlib state. The single-panel functions accept an optional ``ax`` to draw into
an existing :class:`~matplotlib.axes.Axes` (and return its figure).

Nothing touches the file system except :func:`save_figure` and
:func:`write_animation`.

Shapes: ``H`` handles, ``N = H - 1`` bodies, ``T`` times, ``M`` points of a polyline,
``F`` animation frames.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter, writers
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.collections import PolyCollection
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon
from numpy.typing import ArrayLike, NDArray

from .errors import InputError
from .formation import Formation

__all__ = [
    "FIGURE_DPI",
    "body_polygons",
    "body_speeds",
    "clearance_figure",
    "formation_figure",
    "ga_curves_figure",
    "ga_history_figure",
    "pitch_margin_figure",
    "save_figure",
    "speed_heatmap",
    "speed_ratio_figure",
    "turnaround_figure",
    "write_animation",
]

FloatArray = NDArray[np.float64]

#: Resolution of saved raster figures (dots per inch).
FIGURE_DPI = 150
#: Colour map for speeds.
SPEED_CMAP = "viridis"
_FIGURE_FORMATS = ("png", "svg", "pdf")
_ANIMATION_FORMATS = ("gif", "mp4")
_PATH_STYLE = {"color": "0.55", "lw": 0.6, "zorder": 1}
_CIRCLE_STYLE = {"fill": False, "ec": "tab:red", "lw": 1.0, "ls": "--", "zorder": 1}


# --------------------------------------------------------------------------- helpers


def _new_figure(figsize: tuple[float, float]) -> Figure:
    """A figure on its own Agg canvas (no pyplot state)."""
    fig = Figure(figsize=figsize, dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


class _FrameCanvas(FigureCanvasAgg):
    """Agg canvas for animations whose ``draw_idle`` does nothing.

    ``FuncAnimation`` calls ``draw_idle`` after updating each frame and the movie
    writer then renders the frame again with ``savefig``; on a non-GUI canvas the
    base ``draw_idle`` draws immediately, so every frame would be drawn twice.
    """

    def draw_idle(self, *args: object, **kwargs: object) -> None:
        pass


def _single_axes(ax: Axes | None, figsize: tuple[float, float]) -> tuple[Figure, Axes]:
    if ax is not None:
        try:
            return ax.get_figure(root=True), ax
        except TypeError:  # matplotlib < 3.10: ax.figure is the root figure
            return ax.figure, ax
    fig = _new_figure(figsize)
    return fig, fig.add_subplot()


def _as_array(field: str, value: ArrayLike, shape: tuple[int | None, ...]) -> FloatArray:
    """``value`` as float64 with the given shape (``None`` = any length)."""
    a = np.asarray(value, dtype=float)
    if a.ndim != len(shape) or any(n is not None and n != m for n, m in zip(shape, a.shape, strict=True)):
        want = "(" + ", ".join("*" if n is None else str(n) for n in shape) + ")"
        raise InputError(field, f"an array of shape {want}", f"shape {a.shape}")
    return a


def _polyline(field: str, value: ArrayLike | None) -> FloatArray | None:
    return None if value is None else _as_array(field, value, (None, 2))


def _plan_axes(ax: Axes) -> None:
    """Equal-aspect plan view with metre axes."""
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, lw=0.3, alpha=0.5)


def _fmt(x: float, digits: int = 4) -> str:
    return f"{x:.{digits}f}".rstrip("0").rstrip(".") if math.isfinite(x) else str(x)


def body_polygons(xy: ArrayLike, formation: Formation) -> FloatArray:
    """Corner coordinates of every body's rectangle.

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
        Corners (m) in the order front-left, front-right, rear-right, rear-left,
        "left" meaning left of the axis from the rear handle to the front one.

    Raises
    ------
    InputError
        If ``xy`` does not have ``formation.n_handles`` handles.
    """
    p = np.asarray(xy, dtype=float)
    if p.ndim not in (2, 3) or p.shape[-2:] != (formation.n_handles, 2):
        raise InputError("xy", f"an array of shape (H, 2) or (T, H, 2) with H = {formation.n_handles}", p.shape)
    front, rear = p[..., :-1, :], p[..., 1:, :]
    d = front - rear
    u = d / np.linalg.norm(d, axis=-1, keepdims=True)
    n = np.stack([-u[..., 1], u[..., 0]], axis=-1)  # left normal
    e = formation.holes[:, None]
    hw = 0.5 * formation.widths[:, None]
    f, r = front + e * u, rear - e * u
    return np.stack([f + hw * n, f - hw * n, r - hw * n, r + hw * n], axis=-2)


def body_speeds(speed: ArrayLike, n_bodies: int) -> FloatArray:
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
    """
    v = np.asarray(speed, dtype=float)
    if v.shape[-1] == n_bodies + 1:
        return 0.5 * (v[..., :-1] + v[..., 1:])
    if v.shape[-1] == n_bodies:
        return v
    raise InputError("speed", f"a last axis of {n_bodies + 1} handle or {n_bodies} body speeds", v.shape)


def _speed_norm(values: FloatArray, vmin: float | None, vmax: float | None) -> Normalize:
    """Colour scale over the finite ``values`` (m/s), widened a little if they are all equal."""
    finite = values[np.isfinite(values)]
    lo = float(vmin) if vmin is not None else (float(finite.min()) if finite.size else 0.0)
    hi = float(vmax) if vmax is not None else (float(finite.max()) if finite.size else 1.0)
    if hi <= lo:
        lo, hi = lo - 0.005 * max(abs(lo), 1.0), hi + 0.005 * max(abs(hi), 1.0)
    return Normalize(lo, hi)


def _bounds(*arrays: FloatArray | None, pad: float = 0.04) -> tuple[float, float, float, float]:
    pts = np.concatenate([a.reshape(-1, 2) for a in arrays if a is not None and a.size])
    pts = pts[np.isfinite(pts).all(axis=1)]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    m = pad * float(max(hi - lo)) + 1e-9
    return lo[0] - m, hi[0] + m, lo[1] - m, hi[1] + m


def _circle_pts(radius: float | None) -> FloatArray | None:
    if radius is None:
        return None
    return np.array([[-radius, -radius], [radius, radius]], dtype=float)


# --------------------------------------------------------------------------- save


def save_figure(
    fig: Figure, stem: Path | str, formats: Sequence[str] = ("png", "svg"), dpi: int = FIGURE_DPI
) -> list[Path]:
    """Write ``fig`` as ``stem.<format>`` for every format.

    Parameters
    ----------
    fig : Figure
    stem : Path or str
        Output path without the extension; its folder is created if missing.
        ``stem.name`` is kept whole (``"fig.v2"`` gives ``fig.v2.png``).
    formats : sequence of str, default ("png", "svg")
        Any of ``"png"``, ``"svg"``, ``"pdf"``.
    dpi : int, default 150
        Resolution of raster output.

    Returns
    -------
    list of Path
        The files written, in the order of ``formats``.
    """
    stem = Path(stem)
    for fmt in formats:
        if fmt not in _FIGURE_FORMATS:
            raise InputError("formats", f"any of {', '.join(_FIGURE_FORMATS)}", fmt)
    stem.parent.mkdir(parents=True, exist_ok=True)
    written = []
    # Deterministic SVG ids and no timestamps, so reruns give identical files.
    with matplotlib.rc_context({"svg.hashsalt": "coilpath", "svg.fonttype": "path"}):
        for fmt in formats:
            out = stem.parent / f"{stem.name}.{fmt}"
            metadata = {"Date": None} if fmt == "svg" else ({"CreationDate": None} if fmt == "pdf" else None)
            fig.savefig(out, format=fmt, dpi=dpi, metadata=metadata)
            written.append(out)
    return written


# --------------------------------------------------------------------------- formation


def _draw_bodies(
    ax: Axes, polys: FloatArray, values: FloatArray, norm: Normalize, cmap: str, lw: float = 0.3
) -> PolyCollection:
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
    vmin: float | None = None,
    vmax: float | None = None,
    cmap: str = SPEED_CMAP,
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
    vmin, vmax : float, optional
        Colour scale limits (m/s); default the range over all instants.
    cmap : str, default "viridis"
    title : str, optional
        Figure title.

    Returns
    -------
    Figure
        All subplots share the same limits and one colour bar "speed (m/s)". The lead
        handle is marked with a red dot.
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
    path = _polyline("path_xy", path_xy)

    polys = body_polygons(p, formation)
    norm = _speed_norm(vb, vmin, vmax)
    x0, x1, y0, y1 = _bounds(polys, path, _circle_pts(turn_radius))

    ncols = min(K, 3) if ncols is None else max(1, min(int(ncols), K))
    nrows = math.ceil(K / ncols)
    panel = 4.2 if K > 1 else 6.0
    fig = _new_figure((panel * ncols + 1.0, panel * nrows + (0.4 if title else 0.0)))
    axes = fig.subplots(nrows, ncols, squeeze=False, sharex=True, sharey=True)
    used = []
    for i, ax in enumerate(axes.flat):
        if i >= K:
            ax.set_visible(False)
            continue
        used.append(ax)
        if path is not None:
            ax.plot(path[:, 0], path[:, 1], **_PATH_STYLE)
        if turn_radius is not None:
            ax.add_patch(Circle((0.0, 0.0), turn_radius, **_CIRCLE_STYLE))
        pc = _draw_bodies(ax, polys[i], vb[i], norm, cmap, lw=0.25 if formation.n_bodies > 50 else 0.5)
        ax.plot(p[i, 0, 0], p[i, 0, 1], "o", ms=3.5, color="tab:red", zorder=4)
        if times is not None:
            lab = times[i]
            ax.set_title(lab if isinstance(lab, str) else f"t = {_fmt(float(lab), 3)} s", fontsize=10)
        _plan_axes(ax)
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.label_outer()
    cb = fig.colorbar(pc, ax=used, shrink=0.85 if nrows == 1 else 0.6, pad=0.02)
    cb.set_label("speed (m/s)")
    cb.formatter.set_useOffset(False)
    cb.update_ticks()
    fig.suptitle(title or f"Formation of {formation.n_bodies} bodies, coloured by speed")
    return fig


# --------------------------------------------------------------------------- turnaround


_TURN_KEYS = ("turn_radius", "entry", "exit", "centres", "radii", "join", "arc1_xy", "arc2_xy")


def turnaround_figure(geometry: Mapping[str, object], *, ax: Axes | None = None, title: str | None = None) -> Figure:
    """The turnaround S-curve inside the turning circle.

    Parameters
    ----------
    geometry : mapping
        ``turn_radius`` (float, m); ``entry``, ``exit``, ``join`` (2,) points (m);
        ``centres`` (2, 2) arc centres C1, C2 (m); ``radii`` (2,) r1, r2 (m);
        ``arc1_xy``, ``arc2_xy`` (M, 2) arc polylines (m). Optional:
        ``in_spiral_xy``, ``out_spiral_xy`` (M, 2) polylines (m), ``length`` (float,
        m) of the S-curve, shown in the title.
    ax : Axes, optional
        Draw here instead of a new figure.
    title : str, optional

    Returns
    -------
    Figure
    """
    missing = [k for k in _TURN_KEYS if k not in geometry]
    if missing:
        raise InputError("geometry", f"a mapping with keys {', '.join(_TURN_KEYS)}", f"missing {', '.join(missing)}")
    R = float(geometry["turn_radius"])
    entry = _as_array("geometry.entry", geometry["entry"], (2,))
    exit_ = _as_array("geometry.exit", geometry["exit"], (2,))
    join = _as_array("geometry.join", geometry["join"], (2,))
    centres = _as_array("geometry.centres", geometry["centres"], (2, 2))
    radii = _as_array("geometry.radii", geometry["radii"], (2,))
    arcs = [_polyline(f"geometry.arc{i}_xy", geometry[f"arc{i}_xy"]) for i in (1, 2)]
    spirals = [_polyline(f"geometry.{k}", geometry.get(k)) for k in ("in_spiral_xy", "out_spiral_xy")]

    fig, ax = _single_axes(ax, (6.4, 6.0))
    for xy_, lab, style in zip(spirals, ("in-spiral", "out-spiral"), ("-", "--"), strict=True):
        if xy_ is not None:
            ax.plot(xy_[:, 0], xy_[:, 1], style, color="0.6", lw=0.8, label=lab, zorder=1)
    ax.add_patch(Circle((0.0, 0.0), R, **{**_CIRCLE_STYLE, "label": f"turning circle R = {_fmt(R)} m"}))
    colours = ("tab:blue", "tab:orange")
    ends = ((entry, join), (join, exit_))
    for i in range(2):
        c, r, arc = centres[i], radii[i], arcs[i]
        ax.plot(arc[:, 0], arc[:, 1], color=colours[i], lw=2.2, label=f"arc {i + 1}, r{i + 1} = {_fmt(r)} m", zorder=3)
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
    _plan_axes(ax)
    lim = 1.15 * R
    x0, x1, y0, y1 = _bounds(*arcs, centres, np.array([[-lim, -lim], [lim, lim]]), pad=0.02)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.legend(loc="upper left", fontsize=7.5, framealpha=0.9)
    if title is None:
        title = "Turnaround S-curve"
        if "length" in geometry:
            title += f", length {_fmt(float(geometry['length']))} m"
        title += f"\nr1 = {_fmt(radii[0])} m, r2 = {_fmt(radii[1])} m, R = {_fmt(R)} m"
    ax.set_title(title, fontsize=10)
    return fig


# --------------------------------------------------------------------------- clearance


def clearance_figure(
    t: ArrayLike,
    clearance: ArrayLike,
    contact_time: float | None = None,
    inset: Mapping[str, object] | None = None,
    *,
    ax: Axes | None = None,
    inset_bounds: tuple[float, float, float, float] = (0.56, 0.5, 0.42, 0.46),
    title: str | None = None,
) -> Figure:
    """Minimum clearance between non-adjacent bodies over time, with the first contact.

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
    ax : Axes, optional
    inset_bounds : (x0, y0, width, height), default upper right
        Inset position in axes fractions.
    title : str, optional

    Returns
    -------
    Figure
    """
    t = _as_array("t", t, (None,))
    c = _as_array("clearance", clearance, (t.size,))
    fig, ax = _single_axes(ax, (7.5, 4.5))
    ax.plot(t, c, color="tab:blue", lw=1.2, label="minimum clearance")
    ax.axhline(0.0, color="k", lw=0.8)
    neg = c < 0
    if neg.any():
        ax.fill_between(t, c, 0.0, where=neg, color="tab:red", alpha=0.25, lw=0, label="overlap")
    if contact_time is not None:
        tc = float(contact_time)
        ax.axvline(tc, color="tab:red", lw=1.0, ls="--")
        ax.plot([tc], [0.0], "o", color="tab:red", ms=6, zorder=5, label=f"first contact t = {tc:.3f} s")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("clearance (m)")
    ax.set_xlim(float(t[0]), float(t[-1]))
    ax.grid(True, lw=0.3, alpha=0.5)
    ax.legend(loc="lower left", fontsize=8)
    ax.set_title(title or "Clearance between non-adjacent bodies", fontsize=10)
    if inset is not None:
        ra = _as_array("inset.rect_a", inset["rect_a"], (4, 2))
        rb = _as_array("inset.rect_b", inset["rect_b"], (4, 2))
        labels = tuple(inset.get("labels", ("body a", "body b")))
        ia = ax.inset_axes(inset_bounds)
        for r, lab, col in zip((ra, rb), labels, ("tab:orange", "tab:green"), strict=True):
            ia.add_patch(Polygon(r, closed=True, fc=col, ec="k", lw=0.8, alpha=0.6, label=lab))
        x0, x1, y0, y1 = _bounds(ra, rb, pad=0.12)
        ia.set_xlim(x0, x1)
        ia.set_ylim(y0, y1)
        ia.set_aspect("equal", adjustable="box")
        ia.tick_params(labelsize=6)
        ia.set_xlabel("x (m)", fontsize=7, labelpad=1)
        ia.set_ylabel("y (m)", fontsize=7, labelpad=1)
        ia.legend(fontsize=6, loc="best", framealpha=0.8)
        ia.set_title("at first contact" if contact_time is not None else "closest pair", fontsize=7)
    return fig


# --------------------------------------------------------------------------- speeds


def speed_heatmap(
    t: ArrayLike,
    speed: ArrayLike,
    *,
    ax: Axes | None = None,
    vmin: float | None = None,
    vmax: float | None = None,
    cmap: str = SPEED_CMAP,
    title: str | None = None,
) -> Figure:
    """Speed of every handle over time as a heat map (time on x, handle on y).

    Parameters
    ----------
    t : array_like, shape (T,)
        Times (s); a uniform grid is drawn with ``imshow`` (cells centred on the
        times), a non-uniform one with a rasterised ``pcolormesh``.
    speed : array_like, shape (T, H)
        Handle speeds (m/s).
    ax : Axes, optional
    vmin, vmax : float, optional
        Colour limits (m/s).
    cmap : str, default "viridis"
    title : str, optional

    Returns
    -------
    Figure
    """
    t = _as_array("t", t, (None,))
    v = _as_array("speed", speed, (t.size, None))
    T, H = v.shape
    fig, ax = _single_axes(ax, (7.5, 4.8))
    dt = np.diff(t)
    uniform = T < 2 or (dt.min() > 0 and np.allclose(dt, dt.mean(), rtol=1e-6, atol=0))
    half = 0.5 * (float(dt.mean()) if T > 1 else 1.0)
    if uniform:
        im = ax.imshow(
            v.T,
            origin="lower",
            aspect="auto",
            interpolation="nearest",
            extent=(float(t[0]) - half, float(t[-1]) + half, -0.5, H - 0.5),
            cmap=cmap,
            vmin=vmin,
            vmax=vmax,
        )
    else:
        edges = np.concatenate([[t[0] - 0.5 * dt[0]], 0.5 * (t[1:] + t[:-1]), [t[-1] + 0.5 * dt[-1]]])
        im = ax.pcolormesh(edges, np.arange(H + 1) - 0.5, v.T, cmap=cmap, vmin=vmin, vmax=vmax, rasterized=True)
    cb = fig.colorbar(im, ax=ax, pad=0.02)
    cb.set_label("speed (m/s)")
    cb.formatter.set_useOffset(False)
    cb.update_ticks()
    ax.set_xlabel("time (s)")
    ax.set_ylabel("handle index (0 = lead)")
    ax.set_title(title or f"Handle speeds ({H} handles)", fontsize=10)
    return fig


def speed_ratio_figure(
    t: ArrayLike,
    ratio: ArrayLike,
    peak_time: float,
    peak_ratio: float,
    peak_handle: int,
    *,
    phases: Mapping[str, float] | None = None,
    ax: Axes | None = None,
    title: str | None = None,
) -> Figure:
    """Speed ratio ``v_k / v_0`` over the turn, with the peak marked.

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
    ax : Axes, optional
    title : str, optional

    Returns
    -------
    Figure
    """
    t = _as_array("t", t, (None,))
    r = np.asarray(ratio, dtype=float)
    if r.ndim == 2:
        r = _as_array("ratio", r, (t.size, None))
        rmax = np.nanmax(r, axis=1)
    else:
        r = _as_array("ratio", r, (t.size,))
        rmax = r
    fig, ax = _single_axes(ax, (7.5, 4.5))
    ax.plot(t, rmax, color="tab:blue", lw=1.6, label="maximum over handles")
    k = int(peak_handle)
    if r.ndim == 2 and 0 <= k < r.shape[1]:
        ax.plot(t, r[:, k], color="tab:orange", lw=0.9, ls="--", label=f"handle {k}")
    ax.axhline(1.0, color="0.5", lw=0.7, ls=":")
    ax.plot([peak_time], [peak_ratio], "v", color="tab:red", ms=8, zorder=5)
    ax.annotate(
        f"peak {peak_ratio:.6f}\nt = {peak_time:.2f} s, handle {k}",
        (peak_time, peak_ratio),
        xytext=(10, -4),
        textcoords="offset points",
        fontsize=8,
        va="top",
        bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "0.7"},
    )
    if phases:
        for name, ts in phases.items():
            ax.axvline(float(ts), color="0.35", lw=0.7, ls="--")
            ax.text(
                float(ts),
                0.02,
                f" {name} ",
                transform=ax.get_xaxis_transform(),
                fontsize=7,
                va="bottom",
                rotation=90,
                bbox={"boxstyle": "square,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.8},
            )
    ax.set_xlabel("time (s)")
    ax.set_ylabel("speed ratio v / v₀ (–)")
    ax.set_xlim(float(t[0]), float(t[-1]))
    lo = min(1.0, float(np.nanmin(rmax)))
    ax.set_ylim(lo - 0.05 * (peak_ratio - lo + 1e-9), peak_ratio + 0.12 * (peak_ratio - lo + 1e-9))
    ax.grid(True, lw=0.3, alpha=0.5)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title or "Speed ratio over the turn", fontsize=10)
    return fig


# --------------------------------------------------------------------------- pitch


def pitch_margin_figure(
    pitch: ArrayLike,
    margin: ArrayLike,
    min_pitch: float,
    *,
    ax: Axes | None = None,
    ylabel: str = "clearance margin (m)",
    title: str | None = None,
) -> Figure:
    """Clearance margin against pitch from the minimum-pitch search.

    Parameters
    ----------
    pitch : array_like, shape (P,)
        Pitches evaluated (m), any order.
    margin : array_like, shape (P,)
        Margin at each pitch (m): >= 0 where the formation reaches the turning
        circle without contact.
    min_pitch : float
        The minimum admissible pitch (m), marked.
    ax : Axes, optional
    ylabel : str, default "clearance margin (m)"
    title : str, optional

    Returns
    -------
    Figure
    """
    p = _as_array("pitch", pitch, (None,))
    m = _as_array("margin", margin, (p.size,))
    order = np.argsort(p)
    p, m = p[order], m[order]
    fig, ax = _single_axes(ax, (7.0, 4.5))
    ok = m >= 0
    ax.plot(p, m, color="tab:blue", lw=1.0, zorder=2)
    ax.plot(p[ok], m[ok], "o", color="tab:green", ms=3.5, label="admissible", zorder=3)
    ax.plot(p[~ok], m[~ok], "x", color="tab:red", ms=4.5, label="contact before the circle", zorder=3)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.axvline(float(min_pitch), color="tab:purple", lw=1.0, ls="--")
    ax.plot([min_pitch], [0.0], "D", color="tab:purple", ms=6, zorder=4, label=f"minimum pitch {min_pitch:.6f} m")
    ax.set_xlabel("pitch (m)")
    ax.set_ylabel(ylabel)
    ax.grid(True, lw=0.3, alpha=0.5)
    ax.legend(fontsize=8, loc="best")
    ax.set_title(title or "Minimum-pitch search", fontsize=10)
    return fig


# --------------------------------------------------------------------------- GA


def ga_history_figure(
    best: ArrayLike,
    mean: ArrayLike,
    *,
    ax: Axes | None = None,
    ylabel: str = "fitness: turnaround length (m)",
    title: str | None = None,
) -> Figure:
    """Best and mean fitness per generation of the genetic planner.

    Parameters
    ----------
    best, mean : array_like, shape (G,)
        Best and population-mean fitness of generations 1 .. G (in the unit named by
        ``ylabel``; NaN/inf, e.g. infeasible, are left as gaps).
    ax : Axes, optional
    ylabel : str, default "fitness: turnaround length (m)"
    title : str, optional

    Returns
    -------
    Figure
    """
    b = _as_array("best", best, (None,))
    m = _as_array("mean", mean, (b.size,))
    g = np.arange(1, b.size + 1)
    fig, ax = _single_axes(ax, (7.0, 4.5))
    ax.plot(g, np.where(np.isfinite(m), m, np.nan), color="tab:orange", lw=1.0, label="population mean")
    ax.plot(g, np.where(np.isfinite(b), b, np.nan), color="tab:blue", lw=1.6, label="best")
    ax.set_xlabel("generation")
    ax.set_ylabel(ylabel)
    ax.set_xlim(1, max(int(b.size), 2))
    ax.grid(True, lw=0.3, alpha=0.5)
    ax.legend(fontsize=8)
    ax.set_title(title or "Genetic planner: fitness per generation", fontsize=10)
    return fig


def ga_curves_figure(
    curves: Sequence[ArrayLike],
    generations: Sequence[int],
    turn_radius: float,
    *,
    in_spiral_xy: ArrayLike | None = None,
    out_spiral_xy: ArrayLike | None = None,
    ax: Axes | None = None,
    title: str | None = None,
) -> Figure:
    """Best turnaround curve of several generations, overlaid in the turning circle.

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
    ax : Axes, optional
    title : str, optional

    Returns
    -------
    Figure
    """
    if len(curves) != len(generations):
        raise InputError("generations", f"{len(curves)} generation numbers, one per curve", len(generations))
    cs = [_polyline(f"curves[{i}]", c) for i, c in enumerate(curves)]
    R = float(turn_radius)
    fig, ax = _single_axes(ax, (6.4, 6.0))
    for xy_, style in (
        (_polyline("in_spiral_xy", in_spiral_xy), "-"),
        (_polyline("out_spiral_xy", out_spiral_xy), "--"),
    ):
        if xy_ is not None:
            ax.plot(xy_[:, 0], xy_[:, 1], style, color="0.7", lw=0.7, zorder=1)
    ax.add_patch(Circle((0.0, 0.0), R, **{**_CIRCLE_STYLE, "label": f"turning circle R = {_fmt(R)} m"}))
    cmap = matplotlib.colormaps["plasma_r"]
    n = len(cs)
    for i, (c, g) in enumerate(zip(cs, generations, strict=True)):
        col = cmap(0.15 + 0.8 * (i / max(n - 1, 1)))
        ax.plot(c[:, 0], c[:, 1], color=col, lw=1.0 + 1.2 * (i == n - 1), label=f"generation {int(g)}", zorder=2 + i)
    _plan_axes(ax)
    lim = 1.1 * R
    x0, x1, y0, y1 = _bounds(*cs, np.array([[-lim, -lim], [lim, lim]]), pad=0.02)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.legend(fontsize=7.5, loc="upper left", framealpha=0.9)
    ax.set_title(title or "Best turnaround curve by generation", fontsize=10)
    return fig


# --------------------------------------------------------------------------- animation


def _frame_indices(n: int, max_frames: int) -> NDArray[np.intp]:
    if n <= max_frames:
        return np.arange(n)
    return np.unique(np.round(np.linspace(0, n - 1, max_frames)).astype(np.intp))


def write_animation(
    path_stem: Path | str,
    frames_xy: ArrayLike,
    frames_speed: ArrayLike,
    times: ArrayLike,
    formation: Formation,
    path_xy: ArrayLike | None = None,
    turn_radius: float | None = None,
    fps: float = 15,
    formats: Sequence[str] = ("gif", "mp4"),
    *,
    max_frames: int = 150,
    size: float = 5.0,
    dpi: int = 80,
    vmin: float | None = None,
    vmax: float | None = None,
    cmap: str = SPEED_CMAP,
    title: str | None = None,
    progress: Callable[[int, int], object] | None = None,
) -> list[Path]:
    """Animate the formation (bodies coloured by speed) and write GIF / MP4 files.

    Parameters
    ----------
    path_stem : Path or str
        Output path without extension; its folder is created if missing.
    frames_xy : array_like, shape (F, H, 2)
        Handle positions (m) per frame.
    frames_speed : array_like, shape (F, H)
        Handle speeds (m/s) per frame; bodies get the mean of their handles.
    times : array_like, shape (F,)
        Time of each frame (s), shown as a time stamp.
    formation : Formation
    path_xy : array_like, shape (M, 2), optional
        Path polyline (m), drawn thin.
    turn_radius : float, optional
        Turning circle (m) about the origin, drawn dashed.
    fps : float, default 15
        Frames per second.
    formats : sequence of str, default ("gif", "mp4")
        ``"gif"`` is written with Pillow; ``"mp4"`` only when an ffmpeg writer is
        available (silently skipped otherwise).
    max_frames : int, default 150
        More frames than this are subsampled evenly (first and last kept).
    size : float, default 5
        Figure size (inches, square).
    dpi : int, default 80
        So a frame is ``size * dpi`` pixels wide (400 px by default).
    vmin, vmax : float, optional
        Colour limits (m/s); default the range over all frames.
    cmap : str, default "viridis"
    title : str, optional
        Fixed first line of the title.
    progress : callable, optional
        Called as ``progress(frame_index, n_frames)`` after each frame is drawn
        (for a progress bar); once per frame and output format.

    Returns
    -------
    list of Path
        The files actually written, in the order of ``formats``.
    """
    for fmt in formats:
        if fmt not in _ANIMATION_FORMATS:
            raise InputError("formats", f"any of {', '.join(_ANIMATION_FORMATS)}", fmt)
    H = formation.n_handles
    xy = _as_array("frames_xy", frames_xy, (None, H, 2))
    F = xy.shape[0]
    if F < 1:
        raise InputError("frames_xy", "at least 1 frame", F)
    sp = _as_array("frames_speed", frames_speed, (F, H))
    ts = _as_array("times", times, (F,))
    if fps <= 0 or not math.isfinite(fps):
        raise InputError("fps", "> 0", fps)
    if int(max_frames) < 1:
        raise InputError("max_frames", ">= 1", max_frames)
    todo = [f for f in formats if f == "gif" or writers.is_available("ffmpeg")]
    if not todo:
        return []
    keep = _frame_indices(F, int(max_frames))
    xy, sp, ts = xy[keep], sp[keep], ts[keep]
    path = _polyline("path_xy", path_xy)

    polys = body_polygons(xy, formation)  # (F, N, 4, 2)
    vb = body_speeds(sp, formation.n_bodies)
    vmax_frame = np.nanmax(sp, axis=1)
    norm = _speed_norm(vb, vmin, vmax)

    # Static layer (axes, ticks, path, circle, colour bar), rendered once. Redrawing
    # the axis decorations dominated the cost of every frame.
    px = 2 * max(1, round(size * dpi / 2))  # even pixel size (h264 needs it)
    figsize = (px / dpi, px / dpi)
    static = Figure(figsize=figsize, dpi=dpi, layout="constrained")  # laid out once
    FigureCanvasAgg(static)
    ax = static.add_subplot()
    if path is not None:
        ax.plot(path[:, 0], path[:, 1], **{**_PATH_STYLE, "lw": 0.4})
    if turn_radius is not None:
        ax.add_patch(Circle((0.0, 0.0), float(turn_radius), **_CIRCLE_STYLE))
    x0, x1, y0, y1 = _bounds(polys, path, _circle_pts(turn_radius))
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_xlabel("x (m)", fontsize=8)
    ax.set_ylabel("y (m)", fontsize=8)
    ax.tick_params(labelsize=7)
    cb = static.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=ax, shrink=0.9, pad=0.02)
    cb.set_label("speed (m/s)", fontsize=8)
    cb.ax.tick_params(labelsize=7)
    cb.formatter.set_useOffset(False)
    cb.update_ticks()
    head_title = title or f"{formation.n_bodies} bodies"
    # Reserve room for the two-line time stamp; the moving layer draws the text itself.
    ax.set_title(f"{head_title}\nt = 0 s", fontsize=9, alpha=0.0)
    static.canvas.draw()
    background = np.array(static.canvas.buffer_rgba())
    box = ax.get_position()  # after layout and the equal aspect

    # Moving layer: the background image, then an invisible axes at the same place
    # holding the bodies, the lead marker and the time stamp; only these change.
    fig = Figure(figsize=figsize, dpi=dpi)
    _FrameCanvas(fig)
    fig.figimage(background, origin="upper", zorder=-1)
    mov = fig.add_axes(box)
    mov.set_axis_off()
    mov.set_xlim(x0, x1)
    mov.set_ylim(y0, y1)
    pc = _draw_bodies(mov, polys[0], vb[0], norm, cmap, lw=0.2 if formation.n_bodies > 50 else 0.5)
    (head,) = mov.plot(xy[0, 0, 0], xy[0, 0, 1], "o", ms=3, color="tab:red", zorder=4)
    label = mov.set_title("", fontsize=9)  # same place as the placeholder: same box, same pad

    def stamp(i: int) -> str:
        return f"{head_title}\nt = {ts[i]:7.2f} s    max speed {vmax_frame[i]:.4f} m/s"

    def update(i: int) -> tuple:
        pc.set_verts(polys[i])
        pc.set_array(vb[i])
        head.set_data([xy[i, 0, 0]], [xy[i, 0, 1]])
        label.set_text(stamp(i))
        return pc, head, label

    update(0)
    anim = FuncAnimation(fig, update, frames=len(ts), blit=False, cache_frame_data=False, repeat=False)
    stem = Path(path_stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    written = []
    for fmt in todo:
        out = stem.parent / f"{stem.name}.{fmt}"
        if fmt == "gif":
            writer = PillowWriter(fps=fps)
        else:
            writer = FFMpegWriter(fps=fps, codec="h264", extra_args=["-pix_fmt", "yuv420p"])
        anim.save(out, writer=writer, dpi=dpi, progress_callback=progress)
        written.append(out)
    return written
