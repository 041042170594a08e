"""Plane curves parametrised by arc length: spirals, arcs, lines and composite paths.

:mod:`coilpath.paths.segments`
    The segment interface (native parameter ``q``, increasing with travel), the
    polar family ``Γ(q) = C + (ρ0 + βq)(cos(ωq + a0), sin(ωq + a0))`` and its
    formulas, circular arcs and lines.
:mod:`coilpath.paths.spiral`
    The Archimedean spiral: closed-form arc length and its inverse, float
    resolution, the inward spiral path of the studies.
:mod:`coilpath.paths.composite`
    :class:`CompositePath`: segments joined with G1 continuity, evaluated at
    arrays of arc length ``s`` (m); its :class:`SegmentTable`.
:mod:`coilpath.paths.clothoid`
    :class:`Clothoid` (curvature linear in arc length) and :class:`ClothoidTable`,
    lines, arcs and clothoids evaluated together.
:mod:`coilpath.paths.route`
    Routes: :func:`route_path` from explicit segments or from waypoints smoothed by
    biarcs (G1) or clothoid fillets (G2); :class:`RoutePath`.

Everything public is re-exported here.

Examples
--------
>>> import numpy as np
>>> path = inward_spiral(0.55, 32 * np.pi, 10.0)
>>> round(float(np.hypot(*path.point([0.0])[0])), 6), round(path.s_min, 6)
(8.8, -11.0)
"""

import sys

from ..lazy import lazy_exports
from .composite import CompositePath, SegmentTable
from .segments import (
    G1_ANGLE_TOL,
    G1_POSITION_TOL,
    LENGTH_RANGE,
    STEP_BACK_F_MAX,
    CircularArc,
    FrameSegment,
    LineSegment,
    PolarSegment,
    Segment,
    check_length,
    polar_curvature,
    polar_frame,
    polar_speed,
    polar_step_back,
)
from .spiral import ArchimedeanSpiral, inward_spiral, spiral_arc_length, spiral_arc_length_inverse, spiral_resolution

# Clothoids and routes on first use: the paper's spiral and S-curve need neither (~5 ms of every
# study command's start-up, numpy's Gauss-Legendre nodes and the route builders).
_EXPORTS = lazy_exports(
    sys.modules[__name__],
    {
        ".clothoid": "Clothoid ClothoidTable clothoid_family",
        ".route": "RoutePath biarc check_g2 clothoid_corners route_path segment_route waypoint_headings with_leads",
    },
)

__all__ = [
    "G1_ANGLE_TOL",
    "G1_POSITION_TOL",
    "LENGTH_RANGE",
    "STEP_BACK_F_MAX",
    "ArchimedeanSpiral",
    "CircularArc",
    "Clothoid",
    "ClothoidTable",
    "CompositePath",
    "FrameSegment",
    "LineSegment",
    "PolarSegment",
    "RoutePath",
    "Segment",
    "SegmentTable",
    "biarc",
    "check_g2",
    "check_length",
    "clothoid_corners",
    "clothoid_family",
    "inward_spiral",
    "polar_curvature",
    "polar_frame",
    "polar_speed",
    "polar_step_back",
    "route_path",
    "segment_route",
    "spiral_arc_length",
    "spiral_arc_length_inverse",
    "spiral_resolution",
    "waypoint_headings",
    "with_leads",
]


def __getattr__(name: str) -> object:  # a def: readers of the source see the names are lazy
    return _EXPORTS.load(name)


def __dir__() -> list[str]:
    return _EXPORTS.dir()
