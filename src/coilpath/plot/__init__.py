"""Figures and animation of an echelon, drawn from the numbers study results hold.

One topic per module, every public name re-exported here:

- :mod:`coilpath.plot.base` — the Agg figure (no pyplot), array checks, styles, :func:`save_figure`;
- :mod:`coilpath.plot.formation` — body rectangles and the formation coloured by speed;
- :mod:`coilpath.plot.studies` — the turnaround, clearance, speeds, speed ratio,
  minimum pitch, genetic planner and sweep heat-map figures;
- :mod:`coilpath.plot.animation` — the GIF / MP4 of a formation moving.

Figures never compute kinematics or build paths: the caller (``coilpath.runner``,
the ``design`` command) passes arrays read from result objects. Importing this
package never changes a user's matplotlib state. Nothing touches the file system
except :func:`save_figure` and :func:`write_animation`.
"""

from __future__ import annotations

from .animation import write_animation
from .base import FIGURE_DPI, SPEED_CMAP, save_figure
from .formation import body_polygons, body_speeds, formation_figure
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

__all__ = [
    "FIGURE_DPI",
    "SPEED_CMAP",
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
    "sweep_heatmap_figure",
    "turnaround_figure",
    "write_animation",
]
