"""The turn: its geometry, the traversal engine and (in :mod:`coilpath.turn.design`) the genetic designer.

* :mod:`coilpath.turn.geometry` — the two-arc S-curve between the in-spiral and the
  out-spiral (:func:`s_curve`), its composite path (:func:`turnaround_path`), the
  link bound (:func:`minimum_turn_radius`) and the pieces the designer shares.
* :mod:`coilpath.turn.traversal` — a formation placed along any turn path: the
  traversal window, the chain's extent, the peak speed ratio and the clearance
  scan. The studies (:mod:`coilpath.studies.turn`) and the designer's exact
  verification both run on it.
* :mod:`coilpath.turn.design` — genes, fast evaluation, exact verification and the
  GA (imports pymoo, so it is not loaded with this package).

Examples
--------
>>> from coilpath.turn import s_curve
>>> round(s_curve(1.7).length, 6)
13.621245
"""

from .geometry import (
    Turnaround,
    arc_max_radius,
    entry_frame,
    minimum_turn_radius,
    s_curve,
    spiral_legs,
    turn_polylines,
    turnaround_path,
)
from .traversal import (
    CLEARANCE_HORIZON,
    ClearanceScan,
    TurnPaths,
    chain_extent,
    clearance_scan,
    default_clearance,
    peak_speed_ratio,
    place_on_turn,
    speed_profile,
    traversal,
    traversal_window,
    turn_paths,
)

__all__ = [
    "CLEARANCE_HORIZON",
    "ClearanceScan",
    "TurnPaths",
    "Turnaround",
    "arc_max_radius",
    "chain_extent",
    "clearance_scan",
    "default_clearance",
    "entry_frame",
    "minimum_turn_radius",
    "peak_speed_ratio",
    "place_on_turn",
    "s_curve",
    "speed_profile",
    "spiral_legs",
    "traversal",
    "traversal_window",
    "turn_paths",
    "turn_polylines",
    "turnaround_path",
]
