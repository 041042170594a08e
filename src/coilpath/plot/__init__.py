"""Figures and animation of an echelon, drawn from the numbers study results hold.

One topic per module, every public name re-exported here:

- :mod:`coilpath.plot.base` — the Agg figure (no pyplot), array checks, styles, :func:`save_figure`;
- :mod:`coilpath.plot.formation` — body rectangles and the formation coloured by speed;
- :mod:`coilpath.plot.studies` — the turnaround, clearance, speeds, speed ratio,
  minimum pitch, genetic planner and sweep heat-map figures;
- :mod:`coilpath.plot.video` — the videos of a formation moving (MP4 through imageio-ffmpeg);
- :mod:`coilpath.plot.paper` — the paper's figures: velocity vectors, the point sets at contact.
- :mod:`coilpath.plot.speed_profile` — the time-optimal lead speed with its limit curves.
- :mod:`coilpath.plot.space` — the site (boundary, obstacles) under the formation and the clearance to it.

Figures never compute kinematics or build paths: the caller (``coilpath.runner``,
the ``design`` command) passes arrays read from result objects. Importing this
package never changes a user's matplotlib state. Nothing touches the file system
except :func:`save_figure` and :func:`write_video`.
"""

from __future__ import annotations

from .base import FIGURE_DPI, SPEED_CMAP, ColourScale, save_figure
from .formation import body_polygons, body_speeds, formation_figure
from .paper import pointset_contact_figure
from .space import draw_space, space_clearance_figure, space_figure
from .speed_profile import speed_profile_figure
from .studies import (
    clearance_figure,
    ga_curves_figure,
    ga_history_figure,
    pitch_margin_figure,
    speed_heatmap,
    speed_ratio_figure,
    sweep_heatmap_figure,
    turnaround_figure,
)
from .video import LiveCurve, SpeedProfile, write_video

__all__ = [
    "FIGURE_DPI",
    "SPEED_CMAP",
    "ColourScale",
    "LiveCurve",
    "SpeedProfile",
    "body_polygons",
    "body_speeds",
    "clearance_figure",
    "draw_space",
    "formation_figure",
    "ga_curves_figure",
    "ga_history_figure",
    "pitch_margin_figure",
    "pointset_contact_figure",
    "save_figure",
    "space_clearance_figure",
    "space_figure",
    "speed_heatmap",
    "speed_profile_figure",
    "speed_ratio_figure",
    "sweep_heatmap_figure",
    "turnaround_figure",
    "write_video",
]
