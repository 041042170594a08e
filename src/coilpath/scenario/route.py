"""The ``[route]`` table: the formation's own path, from explicit segments or smoothed waypoints.

A route replaces the paper's manoeuvre (spiral in, S-curve, spiral out): ``coilpath run``
then runs the studies that make sense on any path along it (docs/scenarios.md, "[route]").
Its path is built by :func:`coilpath.paths.route_path`, which checks the geometry (G1 at
every joint, G2 where asked, the minimum turn radius) and names the field at fault.

Examples
--------
>>> r = RouteSpec.model_validate({"segments": [{"kind": "line", "length": 10}, {"kind": "arc", "radius": 5,
...                                "angle": 90}]})
>>> r.segments[1].radius, r.start, r.continuity
(5.0, None, 'G1')
>>> RouteSpec.model_validate({"waypoints": [[0, 0], [10, 0], [10, 10]], "method": "clothoid",
...                           "min_turn_radius": 3}).method
'clothoid'
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

__all__ = ["ArcPart", "ClothoidPart", "LinePart", "RoutePart", "RouteSpec", "SpiralPart", "StartPose"]

_PosFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
_Finite = Annotated[float, Field(allow_inf_nan=False)]
#: Most segments or waypoints of a route (as :func:`coilpath.paths.route_path` allows).
_MAX_PARTS = 10_000


class _Part(BaseModel):
    # As the scenario's other tables: strict types, unknown keys refused, frozen.
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, defer_build=True)


class StartPose(_Part):
    """Where the route starts: position (m) and heading (deg, counter-clockwise from +x)."""

    x: _Finite = 0.0
    y: _Finite = 0.0
    heading: _Finite = Field(0.0, description="start heading (deg, counter-clockwise from +x)")


class LinePart(_Part):
    """A straight segment."""

    kind: Literal["line"]
    length: _PosFloat = Field(description="length (m)")


class ArcPart(_Part):
    """A circular arc turning by ``angle`` (deg, positive left)."""

    kind: Literal["arc"]
    radius: _PosFloat = Field(description="radius (m)")
    angle: _Finite = Field(description="signed turn (deg, positive left), != 0")


class ClothoidPart(_Part):
    """A clothoid: curvature changing linearly with arc length."""

    kind: Literal["clothoid"]
    length: _PosFloat = Field(description="length (m)")
    curvature_rate: _Finite = Field(description="dκ/ds (1/m²)")
    start_curvature: _Finite | None = Field(None, description="curvature at its start (1/m); default: the route's")


class SpiralPart(_Part):
    """A piece of an Archimedean spiral, tangent to the route where it starts."""

    kind: Literal["spiral"]
    pitch: _PosFloat = Field(description="distance between turns (m)")
    turns: _Finite = Field(description="signed number of turns (positive left), != 0")
    start_radius: _PosFloat = Field(description="distance from the spiral's centre at its start (m)")
    inward: bool = Field(True, description="coil in (true) or out")


RoutePart = Annotated[LinePart | ArcPart | ClothoidPart | SpiralPart, Field(discriminator="kind")]


class RouteSpec(_Part):
    """``[route]``: explicit ``segments`` from ``start``, or ``waypoints`` smoothed by ``method``."""

    start: StartPose | None = Field(
        None, description="start pose (default the origin, heading +x); with waypoints at waypoints[0]"
    )
    segments: list[RoutePart] | None = Field(None, min_length=1, max_length=_MAX_PARTS)
    waypoints: list[Annotated[list[_Finite], Field(min_length=2, max_length=2)]] | None = Field(
        None, min_length=2, max_length=_MAX_PARTS, description="points [x, y] (m) the route visits, in order"
    )
    method: Literal["biarc", "clothoid"] = Field("biarc", description="waypoint smoothing: biarc (G1), clothoid (G2)")
    min_turn_radius: _PosFloat | None = Field(
        None, description="smallest radius of curvature (m): refused below it; the clothoid fillets' arc radius"
    )
    transition_length: _PosFloat | None = Field(
        None, description="length of each clothoid of a clothoid fillet (m); default min_turn_radius"
    )
    continuity: Literal["G1", "G2"] = Field("G1", description="segments: check curvature continuity too (G2)")

    @model_validator(mode="after")
    def _one_kind(self) -> RouteSpec:
        if (self.segments is None) == (self.waypoints is None):
            raise ValueError("give either segments or waypoints (one of them)")
        return self
