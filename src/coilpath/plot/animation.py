"""The animation of a formation: GIF (Pillow) and MP4 (ffmpeg), from handle positions and speeds per frame.

:func:`write_animation` takes the frames a study computed (the runner's ``"animation"``
stage runs the turn motion; this module only draws). The static layer (axes, path,
circle, colour bar) is rendered once; each frame redraws only the bodies, the lead
marker and the time stamp.

Shapes: ``H`` handles, ``N = H - 1`` bodies, ``F`` frames, ``M`` points of a polyline.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter, writers
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.figure import Figure
from matplotlib.patches import Circle
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..formation import Formation
from .base import CIRCLE_STYLE, PATH_STYLE, SPEED_CMAP, as_array, bounds, circle_points, polyline, speed_norm
from .formation import body_polygons, body_speeds, draw_bodies

__all__ = ["write_animation"]

_ANIMATION_FORMATS = ("gif", "mp4")


class _FrameCanvas(FigureCanvasAgg):
    """Agg canvas for animations whose ``draw_idle`` does nothing.

    ``FuncAnimation`` calls ``draw_idle`` after updating each frame and the movie
    writer then renders the frame again with ``savefig``; on a non-GUI canvas the
    base ``draw_idle`` draws immediately, so every frame would be drawn twice.
    """

    def draw_idle(self, *args: object, **kwargs: object) -> None:
        pass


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
    xy = as_array("frames_xy", frames_xy, (None, H, 2))
    F = xy.shape[0]
    if F < 1:
        raise InputError("frames_xy", "at least 1 frame", F)
    sp = as_array("frames_speed", frames_speed, (F, H))
    ts = as_array("times", times, (F,))
    if fps <= 0 or not math.isfinite(fps):
        raise InputError("fps", "> 0", fps)
    if int(max_frames) < 1:
        raise InputError("max_frames", ">= 1", max_frames)
    todo = [f for f in formats if f == "gif" or writers.is_available("ffmpeg")]
    if not todo:
        return []
    keep = _frame_indices(F, int(max_frames))
    xy, sp, ts = xy[keep], sp[keep], ts[keep]
    path = polyline("path_xy", path_xy)

    polys = body_polygons(xy, formation)  # (F, N, 4, 2)
    vb = body_speeds(sp, formation.n_bodies)
    vmax_frame = np.nanmax(sp, axis=1)
    norm = speed_norm(vb, vmin, vmax)

    # Static layer (axes, ticks, path, circle, colour bar), rendered once. Redrawing
    # the axis decorations dominated the cost of every frame.
    px = 2 * max(1, round(size * dpi / 2))  # even pixel size (h264 needs it)
    figsize = (px / dpi, px / dpi)
    static = Figure(figsize=figsize, dpi=dpi, layout="constrained")  # laid out once
    FigureCanvasAgg(static)
    ax = static.add_subplot()
    if path is not None:
        ax.plot(path[:, 0], path[:, 1], **{**PATH_STYLE, "lw": 0.4})
    if turn_radius is not None:
        ax.add_patch(Circle((0.0, 0.0), float(turn_radius), **CIRCLE_STYLE))
    x0, x1, y0, y1 = bounds(polys, path, circle_points(turn_radius))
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
    pc = draw_bodies(mov, polys[0], vb[0], norm, cmap, lw=0.2 if formation.n_bodies > 50 else 0.5)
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
