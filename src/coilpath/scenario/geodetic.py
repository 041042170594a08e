"""The ``[geodetic]`` table: where the local frame of a scenario lies on the Earth, and the export formats.

The local frame of every study is a plane, x and y in metres. ``[geodetic]`` places it: its
origin at latitude ``lat_deg``, longitude ``lon_deg`` and height ``alt_m`` above the WGS84
ellipsoid, its x axis turned ``rotation_deg`` counter-clockwise from east (0: x east, y
north), and the instant ``epoch`` at which the studies' time is 0 s. The exports that need
geographic coordinates (GeoJSON, KML, missions: :mod:`coilpath.export`) read it;
``[outputs] export`` lists the formats a run writes (:data:`EXPORT_FORMATS`).

Examples
--------
>>> g = GeodeticSpec(lat_deg=47.4, lon_deg=8.55)
>>> g.alt_m, g.rotation_deg, g.epoch.isoformat()
(0.0, 0.0, '2000-01-01T00:00:00+00:00')
>>> GeodeticSpec(lat_deg=95.0, lon_deg=0.0)  # doctest: +ELLIPSIS
Traceback (most recent call last):
    ...
pydantic_core._pydantic_core.ValidationError: 1 validation error for GeodeticSpec
lat_deg
  Input should be less than 90 ...
"""

from __future__ import annotations

import datetime as dt
from typing import Annotated, Literal

from pydantic import AwareDatetime, BaseModel, ConfigDict, Field

__all__ = ["ALT_RANGE_M", "EXPORT_FORMATS", "ExportFormat", "GeodeticSpec"]

#: The export formats, in the order a run writes them (docs/exports.md).
EXPORT_FORMATS = ("csv", "parquet", "geojson", "kml", "mission")
ExportFormat = Literal["csv", "parquet", "geojson", "kml", "mission"]

#: Heights the origin may have (m above the WGS84 ellipsoid): the Dead Sea shore to the edge of space.
ALT_RANGE_M = (-1000.0, 100_000.0)


class GeodeticSpec(BaseModel):
    """The local frame on the WGS84 ellipsoid (see the module docstring for the conventions)."""

    # The scenario models' settings (strict: a TOML string is not a number).
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, defer_build=True)

    # The poles are left out: east and north are not defined there.
    lat_deg: Annotated[float, Field(gt=-90, lt=90, allow_inf_nan=False)] = Field(
        description="latitude of the local origin (deg, WGS84, north positive)"
    )
    lon_deg: Annotated[float, Field(ge=-180, le=180, allow_inf_nan=False)] = Field(
        description="longitude of the local origin (deg, WGS84, east positive)"
    )
    alt_m: Annotated[float, Field(ge=ALT_RANGE_M[0], le=ALT_RANGE_M[1], allow_inf_nan=False)] = Field(
        0.0, description="height of the local origin above the WGS84 ellipsoid (m)"
    )
    rotation_deg: Annotated[float, Field(gt=-360, lt=360, allow_inf_nan=False)] = Field(
        0.0, description="angle from east to the local x axis, counter-clockwise (deg); 0: x east, y north"
    )
    epoch: AwareDatetime = Field(
        dt.datetime(2000, 1, 1, tzinfo=dt.UTC), description="the instant of t = 0 s (a TOML date-time with offset)"
    )
