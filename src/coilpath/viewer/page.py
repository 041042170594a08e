"""The viewer page: one self-contained HTML file (data and script inline, no network), and its rebuild.

The page is :file:`page.html` (package data) with the viewer's data as one JSON document
inline: plain numbers for the per-frame quantities it prints, base64 float32 / int32 arrays
for the corners, body speeds and nearest bodies it draws. Its script only draws and looks
things up (no physics): see :mod:`coilpath.viewer.data` for what is computed where.
:func:`rebuild_viewer` re-renders a results folder's ``viewer.html`` from the data inside it
(or from new data) and publishes the folder again through :func:`coilpath.output.staged_output`.
"""

from __future__ import annotations

import base64
import json
import shutil
import tempfile
from importlib import resources
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..output import check_output, read_manifest, staged_output
from .data import ViewerData, ViewerScene

__all__ = [
    "FORMAT",
    "MAX_PAGE_BYTES",
    "SPEED_COLOURS",
    "VIEWER_FILE",
    "VIEWER_ONLY",
    "page_document",
    "read_viewer_document",
    "rebuild_viewer",
    "viewer_html",
    "write_viewer",
]

#: Version tag of the page's data document.
FORMAT = "coilpath-viewer/1"
#: The file name in a results folder.
VIEWER_FILE = "viewer.html"
#: Largest viewer page read back by :func:`read_viewer_document` (bytes).
MAX_PAGE_BYTES = 256 * 2**20
#: Scenario overrides that leave only what the page shows (``coilpath view RESULTS SCENARIO`` re-runs these).
VIEWER_ONLY = {
    **{f"studies.{n}.enabled": False for n in ("min_pitch", "max_speed", "collision_probability", "entry_radius")},
    **{"outputs.csv": False, "outputs.workbooks": "never", "outputs.figure_formats": ["png"]},
    **{"outputs.figures": True, "outputs.viewer": True},
}
_DATA_OPEN = '<script id="coilpath-data" type="application/json">'
_DATA_CLOSE = "</script>"


def _b64(a: np.ndarray, dtype: str) -> str:
    """Little-endian bytes of ``a`` as ``dtype``, base64 (the page reads them as a typed array)."""
    return base64.b64encode(np.ascontiguousarray(a, dtype=np.dtype(dtype).newbyteorder("<")).tobytes()).decode()


#: 11 stops of the figures' speed colour map (matplotlib's viridis, ``SPEED_CMAP``) as #rrggbb: a copy, so that
#: writing the page loads no matplotlib (~0.4 s of a run); tests/test_viewer.py checks it against matplotlib's.
SPEED_COLOURS = (
    "#440154", "#482475", "#414487", "#355f8d", "#2a788e", "#21918c", "#22a884", "#44bf70", "#7ad151", "#bddf26",
    "#fde725",
)  # fmt: skip


def _scene_document(s: ViewerScene) -> dict:
    corners = s.corners.reshape(-1, 2)
    ext = np.concatenate((corners, s.path_xy.reshape(-1, 2), *s.outlines))
    r = s.turn_radius
    if r is not None:  # the turning area about the origin (none on a route)
        ext = np.concatenate((ext, [[-r, -r], [r, r]]))
    extent = [float(ext[:, 0].min()), float(ext[:, 0].max()), float(ext[:, 1].min()), float(ext[:, 1].max())]
    lo, hi = float(s.speed.min()), float(s.speed.max())
    return {
        "name": s.name,
        "title": s.title,
        "n_frames": s.n_frames,
        "n_bodies": s.n_bodies,
        "t": [float(x) for x in s.t],  # full precision: the first contact's time is shown to 1e-6 s
        "max_speed": np.round(s.max_speed, 6).tolist(),
        "max_handle": [int(k) for k in s.max_handle],
        # Rounded to the printed 4 decimals' resolution and beyond; exactly 0 stays 0.
        "clearance": np.round(s.clearance.value, 7).tolist(),
        "pair": s.clearance.pair.astype(int).tolist(),
        "turn_radius": r,
        "extent": [round(v, 4) for v in extent],
        "speed_min": lo,
        "speed_max": hi if hi > lo else lo + 1e-6,
        "contact": s.contact,
        "phase": list(s.phase) if s.phase is not None else None,
        "outlines": [np.round(o, 4).tolist() for o in s.outlines],  # the site's boundary and obstacles (m)
        "corners": _b64(s.corners, "f4"),
        "speed": _b64(s.speed, "f4"),
        "nearest": _b64(s.nearest, "i4"),
        "nearest_sep": _b64(s.nearest_sep, "f4"),
        "path": _b64(s.path_xy, "f4"),
    }


def page_document(data: ViewerData) -> dict:
    """The JSON document the page reads.

    Examples
    --------
    >>> d = page_document(ViewerData("demo", ("lead",), ()))
    >>> d["format"], d["title"], d["scenes"], len(d["colours"])
    ('coilpath-viewer/1', 'demo', [], 11)
    """
    return {
        "format": FORMAT,
        "title": data.title,
        "labels": list(data.labels),
        "horizon": data.horizon,
        "colours": list(SPEED_COLOURS),
        "scenes": [_scene_document(s) for s in data.scenes],
    }


def viewer_html(doc: dict) -> str:
    """The page, with ``doc`` (:func:`page_document`) inline.

    ``<`` in the JSON is written as ``\\u003c``, so no text in it can close the script element.

    Examples
    --------
    >>> html = viewer_html(page_document(ViewerData("a </script> b", ("lead",), ())))
    >>> html.count("</script>"), "a \\\\u003c/script> b" in html, "http" in html
    (2, True, False)
    """
    template = resources.files(__package__).joinpath("page.html").read_text(encoding="utf-8")
    blob = json.dumps(doc, ensure_ascii=False, separators=(",", ":"), allow_nan=False).replace("<", "\\u003c")
    title = str(doc.get("title") or "coilpath viewer").replace("&", "&amp;").replace("<", "&lt;")
    return template.replace("__COILPATH_TITLE__", title).replace("__COILPATH_DATA__", blob)


def write_viewer(path: Path, data: ViewerData | dict) -> int:
    """Write the page to ``path`` (a file in a staging folder); returns its size in bytes.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "viewer.html"
    >>> write_viewer(p, ViewerData("demo", ("lead",), ())) == p.stat().st_size
    True
    >>> read_viewer_document(p)["title"]
    'demo'
    """
    doc = data if isinstance(data, dict) else page_document(data)
    text = viewer_html(doc).encode("utf-8")
    Path(path).write_bytes(text)
    return len(text)


def read_viewer_document(path: Path | str) -> dict:
    """The data document inside a viewer page coilpath wrote.

    Raises
    ------
    InputError
        If the file is missing, too large, or not a coilpath viewer page.
    """
    p = Path(path)
    allowed = f"a viewer.html written by coilpath (at most {MAX_PAGE_BYTES // 2**20} MiB)"
    try:
        if p.stat().st_size > MAX_PAGE_BYTES:
            raise InputError(str(p), allowed, f"{p.stat().st_size} bytes")
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(str(p), allowed, getattr(e, "strerror", None) or type(e).__name__) from None
    start = text.find(_DATA_OPEN)
    end = text.find(_DATA_CLOSE, start + len(_DATA_OPEN)) if start >= 0 else -1
    try:
        doc = json.loads(text[start + len(_DATA_OPEN) : end]) if end >= 0 else None
    except (json.JSONDecodeError, RecursionError):
        doc = None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise InputError(str(p), allowed, "a page without coilpath's viewer data")
    return doc


def rebuild_viewer(folder: Path | str, data: ViewerData | dict | None = None, *, scenario=None, run=None) -> Path:
    """Write ``folder/viewer.html`` again: from ``data``, a re-run of ``scenario``, or the page already there.

    The folder is published again as a whole (its other files copied unchanged) through
    :func:`coilpath.output.staged_output`, so a folder that is not coilpath's is refused
    and a failure leaves it as it was.

    Parameters
    ----------
    folder : path or OutputTarget
        A results folder coilpath wrote.
    data : ViewerData or dict, optional
        New data, or its :func:`page_document`.
    scenario : Scenario, optional
        Without ``data``: re-run what the page shows (:data:`VIEWER_ONLY`) with ``run``.
    run : callable, optional
        The pipeline, :func:`coilpath.runner.run_scenario` (``run(scenario, folder)``), for ``scenario``.
        Without ``data`` or ``scenario``, the data inside ``folder/viewer.html`` is used.

    Returns
    -------
    Path
        The page.

    Raises
    ------
    InputError
        ``folder`` is not a results folder coilpath wrote, or (without ``data`` or
        ``scenario``) holds no viewer page of coilpath's.
    OutputError
        ``folder`` cannot be written.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "r"
    >>> with staged_output(out, command="run") as stage:
    ...     _ = (stage / "summary.json").write_text("{}")
    >>> rebuild_viewer(out, ViewerData("demo", ("lead",), ())).name, sorted(p.name for p in out.iterdir())
    ('viewer.html', ['.coilpath-manifest.json', 'summary.json', 'viewer.html'])
    >>> rebuild_viewer(out).name, read_manifest(out)["command"]  # again, from the page's own data
    ('viewer.html', 'run')
    """
    target = check_output(folder)
    manifest = read_manifest(target.path) if target.path.is_dir() else None
    if manifest is None:
        raise InputError("RESULTS", "a results folder written by coilpath", target.given)
    if data is None and scenario is not None:  # the one pipeline, only what the page shows, into a scratch folder
        with tempfile.TemporaryDirectory() as tmp:
            run(scenario.with_overrides(VIEWER_ONLY), Path(tmp) / "v")
            data = read_viewer_document(Path(tmp) / "v" / VIEWER_FILE)
    if data is None:
        doc = read_viewer_document(target.path / VIEWER_FILE)
    else:
        doc = data if isinstance(data, dict) else page_document(data)
    with staged_output(target, command=manifest.get("command")) as stage:
        for f in manifest["files"]:
            if f["path"] != VIEWER_FILE:
                dest = stage / f["path"]
                dest.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(target.path / f["path"], dest)
        write_viewer(stage / VIEWER_FILE, doc)
    return target.path / VIEWER_FILE
