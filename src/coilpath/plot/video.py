"""Videos of a formation moving: MP4 through imageio-ffmpeg's own ffmpeg binary, GIF only as the fallback.

:func:`write_video` draws frames a study computed (the runner's animation stage puts
them in the results; nothing here places a chain or evaluates a path). The fast path:
one figure, drawn once without its moving artists; each frame restores that background,
updates the moving artists (the formation as one :class:`~matplotlib.collections.PolyCollection`,
the lead marker, the time stamp, the live curves) and draws only them, and the RGB
buffer is piped to ffmpeg. Every frame carries a time stamp and a scale bar.

Shapes: ``H`` handles, ``N = H - 1`` bodies, ``F`` frames, ``M`` points of a polyline.

Examples
--------
>>> nice_length(7.3), nice_length(0.9), nice_length(24.0)
(2.0, 0.2, 5.0)
"""

from __future__ import annotations

import math
import subprocess
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle
from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar
from numpy.typing import ArrayLike, NDArray

from ..errors import CoilpathError, InputError
from ..formation import Formation
from .base import CIRCLE_STYLE, PATH_STYLE, ColourScale, as_array, bounds, circle_points, polyline
from .formation import body_polygons, body_speeds, draw_bodies

__all__ = [
    "GIF_MAX_FRAMES",
    "LiveCurve",
    "SpeedProfile",
    "ffmpeg_available",
    "frame_indices",
    "nice_length",
    "write_video",
]

#: Frames of a GIF written when imageio-ffmpeg cannot run (a GIF holds every frame in memory).
GIF_MAX_FRAMES = 60
_DPI = 80
_PLAN_PX = (640, 640)  # pixels of a plan view alone; multiples of 16 (h264's macro blocks)
_PANEL_PX = 448  # extra width for the live panels


def ffmpeg_available() -> bool:
    """Whether imageio-ffmpeg's ffmpeg binary (or one it finds) can be used.

    Examples
    --------
    >>> isinstance(ffmpeg_available(), bool)
    True
    """
    try:
        import imageio_ffmpeg

        imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError):
        return False
    return True


def frame_indices(n: int, max_frames: int) -> NDArray[np.intp]:
    """``min(n, max_frames)`` indices of ``n`` samples, evenly spread, first and last kept.

    Examples
    --------
    >>> frame_indices(5, 10).tolist(), frame_indices(301, 4).tolist()
    ([0, 1, 2, 3, 4], [0, 100, 200, 300])
    """
    if n <= max_frames:
        return np.arange(n)
    return np.round(np.linspace(0, n - 1, max_frames)).astype(np.intp)


def nice_length(span: float) -> float:
    """The largest round length (1, 2 or 5 × 10^k m) up to a third of ``span`` (m), for a scale bar."""
    target = max(span, 1e-9) / 3.0
    k = math.floor(math.log10(target))
    for m in (5.0, 2.0, 1.0):
        if m * 10.0**k <= target:
            return m * 10.0**k
    return 10.0**k  # pragma: no cover - m = 1 always fits


@dataclass(frozen=True)
class LiveCurve:
    """A quantity over time, drawn up to the current frame beside the plan view.

    Attributes
    ----------
    y : ndarray, shape (F,)
        Its value at every frame's time (same frames as the video).
    label : str
        Axis label with its unit.
    level : float, optional
        A reference line (e.g. 0 m of clearance, the speed limit).
    level_label : str
    note : str
        Said on the panel (e.g. "capped at 0.5 m: the search horizon").
    """

    y: NDArray[np.float64]
    label: str
    level: float | None = None
    level_label: str = ""
    note: str = ""


@dataclass(frozen=True)
class SpeedProfile:
    """Every handle's speed at the current frame, against the handle index (the speed distribution).

    Attributes
    ----------
    speed : ndarray, shape (F, H)
        m/s.
    level : float, optional
        A reference speed (m/s), e.g. the limit.
    level_label : str
    """

    speed: NDArray[np.float64]
    level: float | None = None
    level_label: str = ""


class _Frames:
    """The video's sink: RGBA frames piped to imageio-ffmpeg's ffmpeg (h264 MP4), or kept (few, small) for a GIF.

    ffmpeg is driven through its own pipe, closed in every case: imageio-ffmpeg's
    ``write_frames`` leaves its stdin pipe open when ffmpeg has already exited.
    """

    def __init__(self, stem: Path, size: tuple[int, int], fps: float, n_frames: int) -> None:
        self.mp4 = ffmpeg_available()
        self.path = stem.parent / f"{stem.name}.{'mp4' if self.mp4 else 'gif'}"
        self.fps = fps
        self.keep = set() if self.mp4 else set(frame_indices(n_frames, GIF_MAX_FRAMES).tolist())
        self.gif: list = []
        self.k = 0
        self.mp4_broken = False
        if self.mp4:
            import imageio_ffmpeg

            w, h = size
            cmd = [imageio_ffmpeg.get_ffmpeg_exe(), "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgba"]
            cmd += ["-s", f"{w}x{h}", "-r", f"{fps:g}", "-i", "-", "-an", "-c:v", "libx264", "-preset", "faster"]
            cmd += ["-crf", "23", "-pix_fmt", "yuv420p", "-movflags", "+faststart", str(self.path)]
            self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)

    def add(self, rgba: memoryview) -> None:
        """One frame: the canvas's RGBA buffer, piped as it is (no copy)."""
        if self.mp4 and self.mp4_broken:
            return
        if self.mp4:
            try:
                self.proc.stdin.write(rgba)
            except BrokenPipeError:  # ffmpeg stopped: close() reports why
                self.mp4_broken = True
        elif self.k in self.keep:
            from PIL import Image

            self.gif.append(Image.fromarray(np.asarray(rgba)[:, :, :3]).reduce(2))
        self.k += 1

    def close(self) -> Path:
        if self.mp4:
            try:
                _, err = self.proc.communicate(timeout=120)  # closes stdin: ffmpeg finishes the file
            except BrokenPipeError:  # stdin's last flush, to an ffmpeg that already stopped
                _, err = self.proc.communicate(timeout=120)
            except subprocess.TimeoutExpired:
                self.abort()
                raise CoilpathError(f"ffmpeg did not finish {self.path.name} within 120 s") from None
            if self.proc.returncode != 0:
                raise CoilpathError(f"ffmpeg could not write {self.path.name}: {err.decode(errors='replace').strip()}")
        else:
            step_ms = 1000.0 * self.k / max(len(self.gif), 1) / self.fps  # the kept frames span the whole video
            self.gif[0].save(self.path, save_all=True, append_images=self.gif[1:], duration=step_ms, loop=0)
        return self.path

    def abort(self) -> None:
        """Stop ffmpeg and close its pipes (a frame failed to draw)."""
        if self.mp4:
            self.proc.kill()
            self.proc.communicate()


def write_video(
    stem: Path | str,
    frames: Any,
    formation: Formation,
    title: str,
    *,
    path_xy: ArrayLike | None = None,
    turn_radius: float | None = None,
    panels: Sequence[LiveCurve | SpeedProfile] = (),
    n_frames: int = 150,
    fps: float = 25.0,
    scale: ColourScale | None = None,
) -> Path:
    """One video: the formation as rectangles coloured by speed, a time stamp and a scale bar; live panels beside it.

    Parameters
    ----------
    stem : Path or str
        Output path without extension (``.mp4``; ``.gif`` when imageio-ffmpeg cannot run);
        its folder is created if missing.
    frames : ChainState, or any object with ``xy``, ``speed`` and ``t``
        The ``F`` samples a study computed: handle positions ``xy`` (F, H, 2) (m), speeds
        ``speed`` (F, H) (m/s; a body gets the mean of its two handles) and times ``t`` (F,)
        (s, the time stamp).
    formation : Formation
    title : str
        What the video shows, above every frame.
    path_xy : array_like, shape (M, 2), optional
        Path polyline (m), drawn thin.
    turn_radius : float, optional
        Turning circle (m) about the origin, drawn dashed.
    panels : sequence of LiveCurve or SpeedProfile
        Drawn right of the plan view, top to bottom, each with the samples' ``F`` rows.
    n_frames : int, default 150
        Frames written: ``min(F, n_frames)`` samples evenly spread, first and last kept.
    fps : float, default 25
    scale : ColourScale, optional
        Colour limits of the speeds; default their range over the frames.

    Returns
    -------
    Path
        The file written.

    Examples
    --------
    >>> import tempfile
    >>> from types import SimpleNamespace
    >>> f = Formation.uniform(3, 2.0, 0.3, 0.2)
    >>> xy = [[[x - 1.6 * k, 0.0] for k in range(4)] for x in (0.0, 1.0, 2.0)]
    >>> frames = SimpleNamespace(xy=xy, speed=np.ones((3, 4)), t=[0.0, 1.0, 2.0])
    >>> with tempfile.TemporaryDirectory() as d:
    ...     out = write_video(Path(d) / "v", frames, f, "slide")
    ...     out.suffix in (".mp4", ".gif"), out.stat().st_size > 0
    (True, True)
    """
    H = formation.n_handles
    for name in ("xy", "speed", "t"):
        if not hasattr(frames, name):
            raise InputError("frames", "a ChainState (or an object with xy, speed and t)", type(frames).__name__)
    xy = as_array("frames.xy", frames.xy, (None, H, 2))
    F = xy.shape[0]
    if F < 1:
        raise InputError("frames.xy", "at least 1 frame", F)
    sp = as_array("frames.speed", frames.speed, (F, H))
    ts = as_array("frames.t", frames.t, (F,))
    if not (fps > 0 and math.isfinite(fps)):
        raise InputError("fps", "> 0 frames per second", fps)
    if int(n_frames) < 1:
        raise InputError("n_frames", ">= 1", n_frames)
    for k, p in enumerate(panels):
        rows = p.y.shape[0] if isinstance(p, LiveCurve) else p.speed.shape[0]
        if rows != F:
            raise InputError(f"panels[{k}]", f"{F} rows, one per sample", rows)
    keep = frame_indices(F, int(n_frames))
    path = polyline("path_xy", path_xy)
    polys = body_polygons(xy[keep], formation)  # (K, N, 4, 2)
    vb = body_speeds(sp[keep], formation.n_bodies)
    scale = scale or ColourScale()
    norm = scale.norm(vb)

    width = _PLAN_PX[0] + (_PANEL_PX if panels else 0)
    fig = Figure(figsize=(width / _DPI, _PLAN_PX[1] / _DPI), dpi=_DPI, layout="constrained")
    canvas = FigureCanvasAgg(fig)
    if panels:
        grid = fig.add_gridspec(len(panels), 2, width_ratios=(_PLAN_PX[0], _PANEL_PX))
        ax = fig.add_subplot(grid[:, 0])
        side = [fig.add_subplot(grid[k, 1]) for k in range(len(panels))]
    else:
        ax, side = fig.add_subplot(), []
    fig.suptitle(title, fontsize=10)
    x0, x1, y0, y1 = bounds(polys, path, circle_points(turn_radius))
    _plan_view(ax, path, turn_radius, (x0, x1, y0, y1))
    pc = draw_bodies(ax, polys[0], vb[0], norm, scale.cmap, lw=0.2 if formation.n_bodies > 50 else 0.5)
    pc.set_animated(True)
    pc.set_antialiased(False)  # a quarter of the frame's drawing time; at video sizes the edges still read
    cb = fig.colorbar(pc, ax=ax, shrink=0.8, pad=0.01)
    cb.set_label("speed (m/s)", fontsize=8)
    cb.ax.tick_params(labelsize=7)
    (head,) = ax.plot([], [], "o", ms=3, color="tab:red", zorder=4, animated=True)
    stamp = ax.text(
        0.02, 0.98, "", transform=ax.transAxes, va="top", fontsize=9, animated=True, zorder=6,
        bbox={"boxstyle": "round,pad=0.25", "fc": "white", "ec": "0.6", "alpha": 0.9},
    )  # fmt: skip
    updates = [_panel(a, p, ts[keep], keep) for a, p in zip(side, panels, strict=True)]
    canvas.draw()  # everything but the animated artists, laid out once
    background = canvas.copy_from_bbox(fig.bbox)
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    sink = _Frames(stem, canvas.get_width_height(), fps, keep.size)
    vmax = np.nanmax(sp[keep], axis=1)
    try:
        for n, i in enumerate(keep):
            canvas.restore_region(background)
            pc.set_verts(polys[n])
            pc.set_array(vb[n])
            head.set_data([xy[i, 0, 0]], [xy[i, 0, 1]])
            stamp.set_text(f"t = {ts[i]:8.2f} s\nmax speed {vmax[n]:.4f} m/s")
            artists = [pc, head, stamp]
            for update in updates:
                artists += update(n)
            for a in artists:
                fig.draw_artist(a)
            sink.add(canvas.buffer_rgba())
    except BaseException:
        sink.abort()
        raise
    return sink.close()


def _plan_view(ax, path, turn_radius, limits) -> None:
    """The static plan view: path, circle, equal-aspect metre axes and a scale bar."""
    x0, x1, y0, y1 = limits
    if path is not None:
        ax.plot(path[:, 0], path[:, 1], **{**PATH_STYLE, "lw": 0.4})
    if turn_radius is not None:
        ax.add_patch(Circle((0.0, 0.0), float(turn_radius), **CIRCLE_STYLE))
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_xlabel("x (m)", fontsize=8)
    ax.set_ylabel("y (m)", fontsize=8)
    ax.tick_params(labelsize=7)
    bar = nice_length(x1 - x0)
    sizebar = AnchoredSizeBar(ax.transData, bar, f"{bar:g} m", "lower right", pad=0.4, fontproperties={"size": 8})
    ax.add_artist(sizebar)


def _panel(ax, p: LiveCurve | SpeedProfile, t: np.ndarray, keep: np.ndarray):
    """Draw panel ``p``'s static part on ``ax``; return ``update(n) -> artists`` for frame ``n``."""
    ax.tick_params(labelsize=7)
    ax.grid(True, lw=0.3, alpha=0.5)
    if isinstance(p, SpeedProfile):
        v = p.speed[keep]
        k = np.arange(v.shape[1])
        ax.set_xlim(0, max(v.shape[1] - 1, 1))
        finite = v[np.isfinite(v)]
        lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
        _level(ax, p.level, p.level_label, lo, hi)
        ax.set_xlabel("handle (0 = lead)", fontsize=8)
        ax.set_ylabel("speed (m/s)", fontsize=8)
        ax.set_title("speed along the formation", fontsize=8)
        (line,) = ax.plot(k, v[0], color="tab:blue", lw=1.0, animated=True)

        def update_profile(n: int) -> list:
            line.set_ydata(v[n])
            return [line]

        return update_profile
    y = p.y[keep]
    ax.set_xlim(float(t[0]), float(t[-1]) if t[-1] > t[0] else float(t[0]) + 1.0)
    finite = y[np.isfinite(y)]
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    _level(ax, p.level, p.level_label, lo, hi)
    ax.set_xlabel("time (s)", fontsize=8)
    ax.set_ylabel(p.label, fontsize=8)
    if p.note:
        ax.set_title(p.note, fontsize=7)
    (line,) = ax.plot([], [], color="tab:blue", lw=1.2, animated=True)
    (dot,) = ax.plot([], [], "o", color="tab:red", ms=3.5, animated=True)

    def update_curve(n: int) -> list:
        line.set_data(t[: n + 1], y[: n + 1])
        dot.set_data([t[n]], [y[n]])
        return [line, dot]

    return update_curve


def _level(ax, level: float | None, label: str, lo: float, hi: float) -> None:
    """The y range over ``[lo, hi]`` and the reference ``level`` (dashed, labelled at the right end)."""
    if level is not None:
        lo, hi = min(lo, level), max(hi, level)
        ax.axhline(level, color="tab:red", lw=0.8, ls="--")
        if label:
            ax.text(0.99, level, label, transform=ax.get_yaxis_transform(), ha="right", va="bottom", fontsize=7)
    pad = 0.08 * (hi - lo) + 1e-4
    ax.set_ylim(lo - pad, hi + pad)
