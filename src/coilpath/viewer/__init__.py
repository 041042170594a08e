"""The interactive viewer of a run: ``viewer.html``, one self-contained page (no network, opens from disk).

:mod:`~coilpath.viewer.data` computes what the page shows from a run's result objects (body
corners, speeds, the exact clearance and each body's nearest body, frame by frame);
:mod:`~coilpath.viewer.page` writes the page and rebuilds it in a results folder
(``coilpath view RESULTS``).
"""

from .data import (
    APPROACH_FRAMES,
    MAX_BODY_FRAMES,
    VIEWER_HORIZON,
    ViewerData,
    ViewerScene,
    nearest_bodies,
    sample_frames,
    scene_from_state,
    viewer_cost,
    viewer_data,
)
from .page import (
    VIEWER_FILE,
    VIEWER_ONLY,
    page_document,
    read_viewer_document,
    rebuild_viewer,
    viewer_html,
    write_viewer,
)

__all__ = [
    "APPROACH_FRAMES",
    "MAX_BODY_FRAMES",
    "VIEWER_FILE",
    "VIEWER_HORIZON",
    "VIEWER_ONLY",
    "ViewerData",
    "ViewerScene",
    "nearest_bodies",
    "page_document",
    "read_viewer_document",
    "rebuild_viewer",
    "sample_frames",
    "scene_from_state",
    "viewer_cost",
    "viewer_data",
    "viewer_html",
    "write_viewer",
]
