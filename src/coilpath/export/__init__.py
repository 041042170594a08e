"""Exports a vehicle or a GIS tool can load: per-agent tables, GeoJSON, KML tracks, waypoint missions.

:mod:`.motion` holds the exact motion of every handle or agent (heading, speed, tangential
acceleration, curvature, yaw rate, from the kinematics: nothing differentiated numerically)
and its store in a results folder; :mod:`.geo` the local frame on the WGS84 ellipsoid
(pymap3d) and the geographic formats; :mod:`.write` the files and their cost. Frames and
formats: docs/exports.md.
"""

from __future__ import annotations

from .geo import GeoFrame, geojson_text, kml_document, mission_text
from .motion import MOTION_STORE, MotionTable, agent_motion, handle_motion, read_motion_store, write_motion_store
from .write import (
    COLUMNS,
    FORMATS,
    GEO_FORMATS,
    MAX_MISSION_FILES,
    export_cost,
    export_results,
    read_results,
    select,
    write_exports,
    write_run_exports,
)

__all__ = [
    "COLUMNS",
    "FORMATS",
    "GEO_FORMATS",
    "MAX_MISSION_FILES",
    "MOTION_STORE",
    "GeoFrame",
    "MotionTable",
    "agent_motion",
    "export_cost",
    "export_results",
    "geojson_text",
    "handle_motion",
    "kml_document",
    "mission_text",
    "read_motion_store",
    "read_results",
    "select",
    "write_exports",
    "write_motion_store",
    "write_run_exports",
]
