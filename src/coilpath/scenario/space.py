"""The ``[space]`` table: the site a formation moves in — a boundary polygon or circle, and obstacles.

::

    [space]
    boundary = [[-20, -20], [20, -20], [20, 20], [-20, 20]]   # a simple polygon (m), either sense
    obstacles = [[[2, 2], [4, 2], [3, 4]]]                    # polygons no body may touch (m)
    # circle = 4.5                                            # or a circular boundary about the origin (m)
    motion = "auto"                                           # which motion is checked

Every polygon is checked as :func:`coilpath.collision.space.check_polygon` checks it
(closed or closable, 3 to 2,000 distinct vertices, no two edges touching or crossing);
a problem names the vertex, e.g. ``space.obstacles[1][3]``. Without a ``[space]``
table nothing about the space is computed (the default scenario has none).

Examples
--------
>>> s = SpaceSpec(circle=4.5)
>>> s.build().circle, s.motion
(4.5, 'auto')
>>> SpaceSpec(boundary=[[0, 0], [0, 2], [2, 2], [2, 0]]).build().boundary.tolist()  # made counter-clockwise
[[2.0, 0.0], [2.0, 2.0], [0.0, 2.0], [0.0, 0.0]]
"""

from __future__ import annotations

import re
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator
from pydantic_core import InitErrorDetails, PydanticCustomError

from ..errors import InputError

__all__ = ["MAX_OBSTACLES", "SPACE_MOTIONS", "SpaceSpec"]

#: The motions the space clearance can check: ``auto`` takes the route when the scenario
#: has one, else the trajectory, else the turnaround.
SPACE_MOTIONS = ("auto", "trajectory", "turnaround", "route")

#: Most obstacles of a site (each is checked, and costs the kernel its edges at every body and time).
MAX_OBSTACLES = 1000

#: A vertex's coordinate (m): within ±10,000 km (coilpath.collision.space.MAX_COORDINATE).
Coordinate = Annotated[float, Field(ge=-1e7, le=1e7, allow_inf_nan=False)]
Vertex = Annotated[list[Coordinate], Field(min_length=2, max_length=2)]
Polygon = Annotated[list[Vertex], Field(min_length=3)]


class SpaceSpec(BaseModel):
    """The ``[space]`` table (m): at most one of ``boundary`` and ``circle``, any number of ``obstacles``."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, defer_build=True)

    boundary: Polygon | None = Field(None, description="a simple polygon [[x, y], ...] every body must stay inside (m)")
    obstacles: list[Polygon] = Field(
        default_factory=lambda: [],  # not `list`: a builtin's signature costs start-up (scenario.model)
        max_length=MAX_OBSTACLES,
        description="polygons no body may touch (m)",
    )
    circle: Annotated[float, Field(gt=0, allow_inf_nan=False)] | None = Field(
        None, description="radius of a circular boundary about the origin (m), instead of a polygon"
    )
    motion: Literal["auto", "trajectory", "turnaround", "route"] = Field(
        "auto", description="the motion checked: the route if there is one, else the trajectory (auto)"
    )

    @model_validator(mode="wrap")
    @classmethod
    def _simple_polygons(cls, data, handler):
        spec = handler(data)
        from ..collision.space import check_polygon  # here: the kernel's own check, loaded only with a [space]

        problems = []
        polygons = [("boundary", spec.boundary)] if spec.boundary is not None else []
        polygons += [(f"obstacles[{k}]", o) for k, o in enumerate(spec.obstacles)]
        for name, points in polygons:
            try:
                check_polygon(name, points)
            except InputError as e:
                problems.append(_details(e))
        if spec.boundary is not None and spec.circle is not None:
            problems.append(_detail(("circle",), "a circle or a boundary polygon, not both", spec.circle))
        if problems:
            raise ValidationError.from_exception_data("SpaceSpec", problems)
        return spec

    def build(self):
        """The :class:`~coilpath.collision.space.Space` of this table (checked, polygons counter-clockwise)."""
        from ..collision.space import make_space

        return make_space(boundary=self.boundary, obstacles=list(self.obstacles), circle=self.circle)


def _detail(loc: tuple, allowed: str, value) -> InitErrorDetails:
    msg = PydanticCustomError("space_polygon", "allowed {allowed}, got {value}", {"allowed": allowed, "value": value})
    return InitErrorDetails(type=msg, loc=loc, input=value)


def _details(err: InputError) -> InitErrorDetails:
    """The pydantic error of a polygon problem, located at the polygon or its vertex (``obstacles[1][3]``)."""
    parts = [int(k) if k.isdigit() else k for k in re.findall(r"[A-Za-z_]+|\d+", err.field)]
    return _detail(tuple(parts), err.allowed, err.value)
