"""What every figure shares: an Agg figure without pyplot, array checks, plan-view axes, styles, saving.

Figures are built with :class:`matplotlib.figure.Figure` on an Agg canvas — no
pyplot, no global backend switch, no global style — so importing :mod:`coilpath.plot`
never changes a user's matplotlib state. Nothing here touches the file system except
:func:`save_figure`.

Examples
--------
>>> fig = new_figure((4.0, 3.0))
>>> fig.get_size_inches().tolist(), isinstance(fig.canvas, FigureCanvasAgg)
([4.0, 3.0], True)
"""

from __future__ import annotations

import math
import struct
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError

__all__ = [
    "CIRCLE_STYLE",
    "FIGURE_DPI",
    "FIGURE_FORMATS",
    "PATH_STYLE",
    "PNG_COMPRESS_LEVEL",
    "SPEED_CMAP",
    "ColourScale",
    "FloatArray",
    "as_array",
    "bounds",
    "circle_points",
    "fmt_number",
    "new_figure",
    "plan_axes",
    "png_bytes",
    "polyline",
    "save_figure",
    "single_axes",
    "speed_norm",
]

FloatArray = NDArray[np.float64]

#: Resolution of saved raster figures (dots per inch).
FIGURE_DPI = 150
#: zlib level of saved PNGs (1: fastest; lossless, the pixels are those of any level).
PNG_COMPRESS_LEVEL = 1
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: Colour map for speeds.
SPEED_CMAP = "viridis"
#: The file formats :func:`save_figure` writes.
FIGURE_FORMATS = ("png", "svg", "pdf")
#: A path polyline, drawn thin behind the bodies.
PATH_STYLE = {"color": "0.55", "lw": 0.6, "zorder": 1}
#: The turning circle, dashed.
CIRCLE_STYLE = {"fill": False, "ec": "tab:red", "lw": 1.0, "ls": "--", "zorder": 1}


def new_figure(figsize: tuple[float, float], layout: str | None = "constrained") -> Figure:
    """A figure of ``figsize`` inches on its own Agg canvas (no pyplot state), laid out "constrained".

    ``layout=None``: no layout engine, for a figure that places its axes itself. Its PNGs are
    written by :func:`png_bytes` (the Agg picture, unfiltered rows, zlib).
    """
    fig = Figure(figsize=figsize, dpi=100, layout=layout)
    _Canvas(fig)
    return fig


class _Canvas(FigureCanvasAgg):
    """Agg, its PNG encoded by :func:`png_bytes` instead of Pillow: the same pixels for a third of the time.

    Pillow filters every row five ways to choose one (adaptive filtering), ~60 % of its PNG time
    on a figure's mostly flat picture; unfiltered rows at zlib's fastest level are as small or
    smaller there (the 11 figures of a default run: 3.07 MB against 3.24 MB, 0.21 s against 0.56 s).
    """

    def print_png(self, filename_or_obj, *, metadata=None, pil_kwargs=None, **_savefig):
        # savefig has set the figure's dpi, face and edge colours (``_savefig``: those it passes on).
        FigureCanvasAgg.draw(self)
        level = (pil_kwargs or {}).get("compress_level", PNG_COMPRESS_LEVEL)
        blob = png_bytes(np.asarray(self.buffer_rgba()), self.figure.dpi, metadata, level)
        if hasattr(filename_or_obj, "write"):
            filename_or_obj.write(blob)
        else:
            Path(filename_or_obj).write_bytes(blob)


def png_bytes(
    rgba: ArrayLike, dpi: float = FIGURE_DPI, metadata: Mapping[str, str | None] | None = None, level: int = 1
) -> bytes:
    """A PNG file of an 8-bit RGBA picture: unfiltered rows (filter type 0), zlib at ``level``.

    Its text chunks are matplotlib's: ``Software`` (matplotlib's version) and ``metadata``'s
    keys (a value of None leaves a key out; Latin-1 text in tEXt, other text in iTXt as UTF-8);
    its resolution (pHYs) is ``dpi`` in dots per metre, as Pillow rounds it.

    Parameters
    ----------
    rgba : array_like of uint8, shape (height, width, 4)
    dpi : float, default FIGURE_DPI
    metadata : mapping of str to str or None, optional
    level : int, default 1
        zlib's compression level, 0–9 (lossless: the same pixels at every level).

    Examples
    --------
    >>> import io
    >>> from PIL import Image
    >>> px = np.zeros((2, 3, 4), np.uint8); px[..., 3] = 255; px[1, 2] = (255, 0, 0, 255)
    >>> im = Image.open(io.BytesIO(png_bytes(px, 150, {"Title": "two rows"})))
    >>> im.mode, im.size, np.array_equal(np.asarray(im), px), im.info["Title"], round(im.info["dpi"][0])
    ('RGBA', (3, 2), True, 'two rows', 150)
    """
    px = np.asarray(rgba)
    if px.dtype != np.uint8 or px.ndim != 3 or px.shape[2] != 4 or not px.shape[0] or not px.shape[1]:
        raise InputError("rgba", "an 8-bit RGBA picture: uint8 of shape (height, width, 4)", f"{px.dtype} {px.shape}")
    h, w = px.shape[:2]
    rows = np.zeros((h, 1 + 4 * w), np.uint8)  # each row: its filter type (0, none), then its bytes
    rows[:, 1:] = px.reshape(h, 4 * w)
    ppm = int(dpi / 0.0254 + 0.5)  # Pillow's rounding of the resolution
    text = {"Software": f"Matplotlib version{matplotlib.__version__}, https://matplotlib.org/", **(metadata or {})}
    chunks = [(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0)), (b"pHYs", struct.pack(">IIB", ppm, ppm, 1))]
    for key, value in text.items():
        if value is None:
            continue
        try:
            chunks.append((b"tEXt", key.encode("latin-1") + b"\0" + value.encode("latin-1")))
        except UnicodeEncodeError:
            chunks.append((b"iTXt", key.encode("latin-1") + b"\0\0\0\0\0" + value.encode("utf-8")))
    chunks += [(b"IDAT", zlib.compress(rows, level)), (b"IEND", b"")]
    out = [_PNG_SIGNATURE]
    for kind, data in chunks:
        out += [struct.pack(">I", len(data)), kind, data, struct.pack(">I", zlib.crc32(kind + data))]
    return b"".join(out)


def single_axes(
    ax: Axes | None, figsize: tuple[float, float], margins: tuple[float, float, float, float] | None = None
) -> tuple[Figure, Axes]:
    """``(figure, ax)`` of a given axes, or a new figure of ``figsize`` inches with one axes.

    ``margins``: ``(left, bottom, right, top)`` inches around the new axes, fixed (no layout
    engine: its pass costs about as much as drawing the figure); default a constrained layout.

    Examples
    --------
    >>> fig, ax = single_axes(None, (5.0, 4.0), margins=(1.0, 0.5, 0.5, 0.4))
    >>> [round(float(v), 3) for v in ax.get_position().bounds], fig.get_layout_engine()
    ([0.2, 0.125, 0.7, 0.775], None)
    """
    if ax is not None:
        try:
            return ax.get_figure(root=True), ax
        except TypeError:  # matplotlib < 3.10: ax.figure is the root figure
            return ax.figure, ax
    if margins is None:
        fig = new_figure(figsize)
        return fig, fig.add_subplot()
    (w, h), (left, bottom, right, top) = figsize, margins
    fig = new_figure(figsize, layout=None)
    fig.subplots_adjust(left=left / w, bottom=bottom / h, right=1.0 - right / w, top=1.0 - top / h)
    return fig, fig.add_subplot()


def as_array(field: str, value: ArrayLike, shape: tuple[int | None, ...]) -> FloatArray:
    """``value`` as float64 with the given shape (``None`` = any length), or an InputError naming ``field``.

    Examples
    --------
    >>> as_array("t", [0, 1, 2], (None,)).tolist()
    [0.0, 1.0, 2.0]
    >>> as_array("xy", [1.0, 2.0], (None, 2))
    Traceback (most recent call last):
    ...
    coilpath.errors.InputError: xy = 'shape (2,)' is out of range: allowed an array of shape (*, 2)
    """
    a = np.asarray(value, dtype=float)
    if a.ndim != len(shape) or any(n is not None and n != m for n, m in zip(shape, a.shape, strict=True)):
        want = "(" + ", ".join("*" if n is None else str(n) for n in shape) + ")"
        raise InputError(field, f"an array of shape {want}", f"shape {a.shape}")
    return a


def polyline(field: str, value: ArrayLike | None) -> FloatArray | None:
    """An optional polyline ``(M, 2)`` (m) as float64; ``None`` stays ``None``."""
    return None if value is None else as_array(field, value, (None, 2))


def plan_axes(ax: Axes) -> None:
    """Make ``ax`` an equal-aspect plan view with metre axes and a light grid."""
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, lw=0.3, alpha=0.5)


def fmt_number(x: float, digits: int = 4) -> str:
    """``x`` with at most ``digits`` decimals and no trailing zeros (for labels).

    Examples
    --------
    >>> fmt_number(4.5), fmt_number(3.0054181), fmt_number(float("inf"))
    ('4.5', '3.0054', 'inf')
    """
    return f"{x:.{digits}f}".rstrip("0").rstrip(".") if math.isfinite(x) else str(x)


def speed_norm(values: FloatArray, vmin: float | None, vmax: float | None) -> Normalize:
    """Colour scale over the finite ``values`` (m/s), widened a little if they are all equal.

    Examples
    --------
    >>> n = speed_norm(np.array([1.0, np.nan, 2.0]), None, None)
    >>> float(n.vmin), float(n.vmax)
    (1.0, 2.0)
    """
    finite = values[np.isfinite(values)]
    lo = float(vmin) if vmin is not None else (float(finite.min()) if finite.size else 0.0)
    hi = float(vmax) if vmax is not None else (float(finite.max()) if finite.size else 1.0)
    if hi <= lo:
        lo, hi = lo - 0.005 * max(abs(lo), 1.0), hi + 0.005 * max(abs(hi), 1.0)
    return Normalize(lo, hi)


@dataclass(frozen=True)
class ColourScale:
    """The colour scale of a speed-coloured figure or video: its limits (m/s) and colour map.

    Attributes
    ----------
    vmin, vmax : float, optional
        Limits (m/s); a missing one is the extreme of the finite values drawn.
    cmap : str, default "viridis"

    Examples
    --------
    >>> n = ColourScale(vmax=3.0).norm(np.array([1.0, 2.0]))
    >>> float(n.vmin), float(n.vmax)
    (1.0, 3.0)
    """

    vmin: float | None = None
    vmax: float | None = None
    cmap: str = SPEED_CMAP

    def norm(self, values: FloatArray) -> Normalize:
        """The normalisation of ``values`` (m/s) on this scale (:func:`speed_norm`)."""
        return speed_norm(np.asarray(values, dtype=float), self.vmin, self.vmax)


def bounds(*arrays: FloatArray | None, pad: float = 0.04) -> tuple[float, float, float, float]:
    """``(x0, x1, y0, y1)`` around every finite point of ``arrays`` (any shape ending in 2; ``None`` skipped).

    The box is widened by ``pad`` times its larger side on each side.

    Examples
    --------
    >>> [round(float(v), 6) for v in bounds(np.array([[0.0, 0.0], [10.0, 5.0]]), None, pad=0.1)]
    [-1.0, 11.0, -1.0, 6.0]
    """
    pts = np.concatenate([a.reshape(-1, 2) for a in arrays if a is not None and a.size])
    pts = pts[np.isfinite(pts).all(axis=1)]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    m = pad * float(max(hi - lo)) + 1e-9
    return lo[0] - m, hi[0] + m, lo[1] - m, hi[1] + m


def circle_points(radius: float | None) -> FloatArray | None:
    """The corners of the square around a circle of ``radius`` (m) about the origin, for :func:`bounds`."""
    if radius is None:
        return None
    return np.array([[-radius, -radius], [radius, radius]], dtype=float)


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
        if fmt not in FIGURE_FORMATS:
            raise InputError("formats", f"any of {', '.join(FIGURE_FORMATS)}", fmt)
    stem.parent.mkdir(parents=True, exist_ok=True)
    written = []
    engine = fig.get_layout_engine()
    # Deterministic SVG ids and no timestamps, so reruns give identical files.
    try:
        if engine is not None and formats and formats[0] == "png":
            _lay_out(fig, engine, dpi)
        with matplotlib.rc_context({"svg.hashsalt": "coilpath", "svg.fonttype": "path"}):
            for i, fmt in enumerate(formats):
                out = stem.parent / f"{stem.name}.{fmt}"
                metadata = {"Date": None} if fmt == "svg" else ({"CreationDate": None} if fmt == "pdf" else None)
                # zlib's fastest level: a third of the time of the default 6 for ~8 % larger files.
                extra = {"pil_kwargs": {"compress_level": PNG_COMPRESS_LEVEL}} if fmt == "png" else {}
                fig.savefig(out, format=fmt, dpi=dpi, metadata=metadata, **extra)
                written.append(out)
                if i == 0 and engine is not None and len(formats) > 1:
                    # One layout for every format: computed on the first, kept for the others
                    # (constrained layout costs about two extra drawing passes per file).
                    _drop_engine(fig)
    finally:
        if engine is not None and fig.get_layout_engine() is not engine:
            fig.set_layout_engine(engine)  # the caller's figure as it was
    return written


def _lay_out(fig: Figure, engine, dpi: int) -> None:
    """Lay ``fig`` out as ``savefig`` of a PNG at ``dpi`` would, then take its layout engine off.

    ``savefig`` lays a figure with a layout engine out in a first pass that draws every artist
    with rendering disabled, then draws the picture: the engine run alone, on the same Agg
    canvas at the same resolution, is the same layout without that pass's drawing (the PNGs
    are pixel for pixel the same, tests/test_cli_startup.py), about a third of a figure's time.
    """
    saved = fig.dpi
    fig.dpi = dpi
    try:
        engine.execute(fig)
    finally:
        fig.dpi = saved
    _drop_engine(fig)


def _drop_engine(fig: Figure) -> None:
    """Take ``fig``'s layout engine off, keeping the layout it made.

    Not ``set_layout_engine("none")``: its place-holder engine still makes ``savefig`` run its
    disabled drawing pass (a tenth of a figure's time, for nothing once the layout is done).
    With no engine at all (``None``, the rc defaults held off) ``savefig`` draws once.
    """
    with matplotlib.rc_context({"figure.autolayout": False, "figure.constrained_layout.use": False}):
        fig.set_layout_engine(None)
