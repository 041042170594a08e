"""Figures and animation of an echelon, drawn from the numbers study results hold.

One topic per module, every public name re-exported here (each module imported on first use):

- :mod:`coilpath.plot.bodies` — body rectangles and body speeds (no matplotlib);
- :mod:`coilpath.plot.base` — the Agg figure (no pyplot), array checks, styles, :func:`save_figure`;
- :mod:`coilpath.plot.formation` — the formation coloured by speed;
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

import sys

from ..lazy import lazy_exports

# Lazily: the viewer reads body_speeds without loading matplotlib (~0.4 s), a figure loads what it draws.
_EXPORTS = lazy_exports(
    sys.modules[__name__],
    {
        ".agility": "agility_figure",
        ".base": "FIGURE_DPI SPEED_CMAP ColourScale save_figure",
        ".bodies": "body_polygons body_speeds",
        ".formation": "formation_figure",
        ".paper": "pointset_contact_figure",
        ".probability": "probability_figure",
        ".space": "draw_space space_clearance_figure space_figure",
        ".speed_profile": "speed_profile_figure",
        ".studies": "clearance_figure ga_curves_figure ga_history_figure pitch_margin_figure speed_heatmap "
        "speed_ratio_figure sweep_heatmap_figure turnaround_figure",
        ".video": "LiveCurve SpeedProfile write_video",
    },
)
__all__ = _EXPORTS.names
__dir__ = _EXPORTS.dir


def __getattr__(name: str) -> object:  # a def: readers of the source see the names are lazy
    return _EXPORTS.load(name)
