"""The local frame on the Earth, and the geographic formats: GeoJSON, KML tracks, QGroundControl missions.

Frames
------
* **local** (the studies'): x, y in metres; headings in rad counter-clockwise from x.
* **ENU** at the origin: the plane tangent to the WGS84 ellipsoid there, east and north in
  metres. The local x axis is ``rotation_deg`` counter-clockwise from east:
  ``east = x cos ρ − y sin ρ``, ``north = x sin ρ + y cos ρ`` (0: x east, y north).
* **geodetic**: WGS84 latitude, longitude (deg) and height above the ellipsoid (m), from ENU
  (up = 0: the site is that tangent plane) by ``pymap3d.enu2geodetic``, exact (closed form,
  no series); ``pymap3d.geodetic2enu`` takes them back. A point d from the origin lies
  d²/(2R) above the origin's height (8 cm at 1 km).
* **heading** in the geographic formats: degrees clockwise from north, in [0, 360), north
  being the ENU frame's (true north at the origin; at 2 km it differs from the local meridian
  by about 0.02° at mid latitudes).

pymap3d (pure Python on numpy, vectorised) rather than pyproj: the conversion needed is the
closed-form ENU ↔ geodetic on one ellipsoid, which pymap3d does with no PROJ database or binary.

Examples
--------
>>> f = GeoFrame(47.0, 8.0, 400.0, 90.0)
>>> e, n = f.to_enu(np.array([100.0]), np.array([0.0]))  # local x turned to north
>>> e.round(9).tolist(), n.round(9).tolist(), f.bearing_deg(np.array([0.0])).tolist()
([0.0], [100.0], [0.0])
"""

from __future__ import annotations

import datetime as dt
import json
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..checks import check_finite
from ..errors import CoilpathError, InputError
from .motion import MotionTable

__all__ = ["ALT_RANGE_M", "GeoFrame", "geojson_text", "kml_document", "mission_text"]

FloatArray = NDArray[np.float64]

# Digits written: 1e-10° is 0.01 mm on the ground; heights to 0.1 mm; the rest to 1e-9 of their unit.
_DEG_DIGITS = 10
_ALT_DIGITS = 4
_VALUE_DIGITS = 9
# QGroundControl's plain-text mission (https://docs.qgroundcontrol.com/master/en/qgc-dev-guide/file_formats/plan.html
# and mavlink.io/en/file_formats): MAVLink frames and commands.
_QGC_HEADER = "QGC WPL 110"
_FRAME_GLOBAL, _FRAME_MISSION, _FRAME_GLOBAL_RELATIVE_ALT = 0, 2, 3
_NAV_WAYPOINT, _DO_CHANGE_SPEED = 16, 178
#: Heights the origin may have (m above the WGS84 ellipsoid), as the scenario's ``[geodetic] alt_m``.
ALT_RANGE_M = (-1000.0, 100_000.0)
_SPEED_STEP_MPS = 1e-3  # a new DO_CHANGE_SPEED item when the speed changes by more than this


@dataclass(frozen=True)
class GeoFrame:
    """The local frame placed on the WGS84 ellipsoid.

    Attributes
    ----------
    lat_deg, lon_deg : float
        The origin (deg): -90 < lat < 90, -180 <= lon <= 180.
    alt_m : float
        Height of the origin above the ellipsoid (m).
    rotation_deg : float
        Angle from east to the local x axis, counter-clockwise (deg).
    epoch : datetime
        The instant of t = 0 s (time-zone aware).
    """

    lat_deg: float
    lon_deg: float
    alt_m: float = 0.0
    rotation_deg: float = 0.0
    epoch: dt.datetime = dt.datetime(2000, 1, 1, tzinfo=dt.UTC)

    def __post_init__(self) -> None:
        lat, lon = check_finite("lat_deg", self.lat_deg), check_finite("lon_deg", self.lon_deg)
        if not -90.0 < lat < 90.0:
            raise InputError("lat_deg", "-90 < latitude < 90 deg (the poles have no east or north)", self.lat_deg)
        if not -180.0 <= lon <= 180.0:
            raise InputError("lon_deg", "-180 … 180 deg", self.lon_deg)
        if not ALT_RANGE_M[0] <= check_finite("alt_m", self.alt_m) <= ALT_RANGE_M[1]:
            raise InputError(
                "alt_m", f"{ALT_RANGE_M[0]:g} … {ALT_RANGE_M[1]:g} m above the WGS84 ellipsoid", self.alt_m
            )
        check_finite("rotation_deg", self.rotation_deg)
        if self.epoch.tzinfo is None:
            raise InputError("epoch", "a date-time with a time zone (e.g. 2026-05-01T10:00:00Z)", self.epoch)

    def to_enu(self, x: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
        """East and north (m) of local points ``x``, ``y`` (m, any shape).

        Examples
        --------
        >>> e, n = GeoFrame(0.0, 0.0, rotation_deg=30.0).to_enu(np.array([2.0]), np.array([0.0]))
        >>> e.round(9).tolist(), n.round(9).tolist()  # x points 30° north of east
        ([1.732050808], [1.0])
        """
        c, s = math.cos(math.radians(self.rotation_deg)), math.sin(math.radians(self.rotation_deg))
        return x * c - y * s, x * s + y * c

    def to_geodetic(self, x: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Latitude, longitude (deg) and ellipsoidal height (m) of local points (m, any shape).

        Examples
        --------
        >>> f = GeoFrame(47.0, 8.0, 400.0)
        >>> lat, lon, h = f.to_geodetic(np.array([1000.0]), np.array([2000.0]))
        >>> x, y, up = f.to_local(lat, lon, h)
        >>> float(abs(x[0] - 1000.0)) < 1e-6, float(abs(y[0] - 2000.0)) < 1e-6, float(abs(up[0])) < 1e-6
        (True, True, True)
        """
        import pymap3d

        e, n = self.to_enu(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        lat, lon, h = pymap3d.enu2geodetic(e, n, np.zeros_like(e), self.lat_deg, self.lon_deg, self.alt_m)
        return np.asarray(lat, dtype=float), np.asarray(lon, dtype=float), np.asarray(h, dtype=float)

    def to_local(self, lat: FloatArray, lon: FloatArray, h: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Local x, y and the height above the site's plane (m) of geodetic points (deg, deg, m).

        Examples
        --------
        >>> f = GeoFrame(47.0, 8.0, 400.0)
        >>> [float(v[0].round(9)) for v in f.to_local(np.array([47.0]), np.array([8.0]), np.array([400.0]))]
        [0.0, 0.0, 0.0]
        """
        import pymap3d

        e, n, up = pymap3d.geodetic2enu(lat, lon, h, self.lat_deg, self.lon_deg, self.alt_m)
        c, s = math.cos(math.radians(self.rotation_deg)), math.sin(math.radians(self.rotation_deg))
        e, n = np.asarray(e, dtype=float), np.asarray(n, dtype=float)
        return e * c + n * s, -e * s + n * c, np.asarray(up, dtype=float)

    def bearing_deg(self, heading: FloatArray) -> FloatArray:
        """Headings (rad, counter-clockwise from local x) as degrees clockwise from north, in [0, 360).

        Examples
        --------
        >>> GeoFrame(0.0, 0.0).bearing_deg(np.array([0.0, np.pi / 2, np.pi, -np.pi / 2])).tolist()
        [90.0, 0.0, 270.0, 180.0]
        """
        b = np.mod(90.0 - np.degrees(heading) - self.rotation_deg, 360.0)
        return np.where(b >= 360.0, 0.0, b) + 0.0  # mod can round up to 360; +0.0 drops -0

    def times_iso(self, t: FloatArray) -> list[str]:
        """ISO 8601 UTC instants (to the microsecond, ``Z``) of times ``t`` (s after :attr:`epoch`).

        Examples
        --------
        >>> GeoFrame(0.0, 0.0).times_iso(np.array([-1.5, 0.0, 61.25]))
        ['1999-12-31T23:59:58.500000Z', '2000-01-01T00:00:00.000000Z', '2000-01-01T00:01:01.250000Z']
        """
        base = np.datetime64(self.epoch.astimezone(dt.UTC).replace(tzinfo=None), "us")
        us = np.rint(np.asarray(t, dtype=float) * 1e6).astype(np.int64)
        return [f"{s}Z" for s in np.datetime_as_string(base + us.astype("timedelta64[us]"), unit="us")]

    def origin(self) -> dict:
        """The frame as the ``[geodetic]`` fields (for the files' metadata).

        Examples
        --------
        >>> GeoFrame(47.0, 8.0).origin()["epoch"]
        '2000-01-01T00:00:00+00:00'
        """
        return {
            "lat_deg": self.lat_deg,
            "lon_deg": self.lon_deg,
            "alt_m": self.alt_m,
            "rotation_deg": self.rotation_deg,
            "epoch": self.epoch.isoformat(),
        }


def _by_point(a: FloatArray, digits: int) -> list[list[float]]:
    """``a`` (T, N) rounded, as one list per handle or agent (the files are written point by point)."""
    return (np.round(a, digits) + 0.0).T.tolist()


def _coordinates(tab: MotionTable, frame: GeoFrame) -> list[list[tuple[float, float, float]]]:
    """The (longitude, latitude, height) of every sample, one list per handle or agent (deg, deg, m)."""
    lat, lon, h = frame.to_geodetic(tab.x, tab.y)
    lon_p, lat_p, h_p = _by_point(lon, _DEG_DIGITS), _by_point(lat, _DEG_DIGITS), _by_point(h, _ALT_DIGITS)
    return [list(zip(*c, strict=True)) for c in zip(lon_p, lat_p, h_p, strict=True)]


def geojson_text(tab: MotionTable, frame: GeoFrame) -> str:
    """An RFC 7946 FeatureCollection of one motion, as compact JSON text: a LineString per handle or agent
    (when there are two times or more), then a Point per sample.

    Coordinates are ``[longitude, latitude, height]`` (deg, deg, m above the WGS84 ellipsoid).
    Properties (docs/exports.md): on each LineString ``motion, kind, index, label, t_start_s,
    t_end_s, start_time, end_time``; on each Point ``motion, kind, index, label, t_s, time``
    (ISO 8601 UTC), ``heading_deg`` (clockwise from north), ``speed_mps``, ``accel_mps2``,
    ``curvature_per_m`` (positive turning left), ``yaw_rate_dps`` (clockwise positive, as the heading).
    The text is written directly (numbers as Python's shortest repr, as ``json`` writes them):
    three times as fast as building the dicts and encoding them.

    Examples
    --------
    >>> tab = MotionTable("m", "agent", ("a",), np.array([0.0, 1.0]), np.array([[0.0], [1.0]]),
    ...     np.zeros((2, 1)), np.zeros((2, 1)), np.ones((2, 1)), *(np.zeros((2, 1)),) * 3)
    >>> doc = json.loads(geojson_text(tab, GeoFrame(0.0, 0.0)))
    >>> [f["geometry"]["type"] for f in doc["features"]], doc["features"][2]["properties"]["heading_deg"]
    (['LineString', 'Point', 'Point'], 90.0)
    """
    times = frame.times_iso(tab.t)
    t = tab.t.tolist()
    columns = (
        ("heading_deg", frame.bearing_deg(tab.heading)),
        ("speed_mps", tab.speed),
        ("accel_mps2", tab.accel),
        ("curvature_per_m", tab.curvature),
        ("yaw_rate_dps", -np.degrees(tab.yaw_rate)),
    )
    for name, a in columns:
        if not np.isfinite(a).all():  # JSON has no NaN: never write one
            raise CoilpathError(f"the {tab.name} motion's {name} is not finite everywhere: nothing written")
    values = [_by_point(a, _VALUE_DIGITS) for _, a in columns]
    keys = [f'"{name}":' for name, _ in columns]
    span = f'"t_start_s":{t[0]!r},"t_end_s":{t[-1]!r},"start_time":"{times[0]}","end_time":"{times[-1]}"'
    coords = _coordinates(tab, frame)
    lines, points = [], []
    for k, label in enumerate(tab.labels):
        who = f'"motion":{json.dumps(tab.name)},"kind":"{tab.kind}","index":{k},"label":{json.dumps(label)}'
        xyz = [f"[{a!r},{b!r},{c!r}]" for a, b, c in coords[k]]
        if len(xyz) >= 2:  # RFC 7946 §3.1.4: a LineString has two or more positions
            lines.append(
                f'{{"type":"Feature","geometry":{{"type":"LineString","coordinates":[{",".join(xyz)}]}},'
                f'"properties":{{{who},{span}}}}}'
            )
        head = '{"type":"Feature","geometry":{"type":"Point","coordinates":'
        for i, (ti, when, p) in enumerate(zip(t, times, xyz, strict=True)):
            rest = ",".join(f"{key}{v[k][i]!r}" for key, v in zip(keys, values, strict=True))
            points.append(f'{head}{p}}},"properties":{{{who},"t_s":{ti!r},"time":"{when}",{rest}}}}}')
    return '{"type":"FeatureCollection","features":[' + ",".join(lines + points) + "]}"


def kml_document(tab: MotionTable, frame: GeoFrame) -> str:
    """KML 2.2 of one motion: a ``gx:Track`` per handle or agent, time-stamped, that Google Earth animates.

    Each track has a ``when`` (ISO 8601 UTC), a ``gx:coord`` (lon lat height) and a
    ``gx:angles`` (heading clockwise from north, tilt 0, roll 0) per sample; the tracks are
    clamped to the ground (Google Earth's heights are above sea level, not the ellipsoid).

    Examples
    --------
    >>> tab = MotionTable("m", "agent", ("a",), np.array([0.0, 1.0]), np.array([[0.0], [1.0]]),
    ...     np.zeros((2, 1)), np.zeros((2, 1)), np.ones((2, 1)), *(np.zeros((2, 1)),) * 3)
    >>> text = kml_document(tab, GeoFrame(0.0, 0.0))
    >>> text.count("<gx:Track>"), text.count("<when>")
    (1, 2)
    """
    import simplekml

    bearing = _by_point(frame.bearing_deg(tab.heading), _VALUE_DIGITS)
    times = frame.times_iso(tab.t)
    kml = simplekml.Kml(name=f"coilpath {tab.name}")
    for k, (label, coords) in enumerate(zip(tab.labels, _coordinates(tab, frame), strict=True)):
        track = kml.newgxtrack(name=f"{tab.kind} {k}: {label}")
        track.altitudemode = simplekml.AltitudeMode.clamptoground
        track.newwhen(times)
        track.newgxcoord(coords)
        track.newgxangle([(b, 0.0, 0.0) for b in bearing[k]])
    return kml.kml(format=False)  # simplekml's pretty printing takes ten times as long


def mission_text(tab: MotionTable, frame: GeoFrame, k: int) -> str:
    """A QGroundControl plain-text mission (``QGC WPL 110``) for handle or agent ``k`` of one motion.

    Item 0 is the home position (the agent's first sample, global frame, ellipsoidal height);
    then a ``NAV_WAYPOINT`` (16) per sample in the frame ``GLOBAL_RELATIVE_ALT`` (3), its
    height above home, its yaw (param 4) the heading in degrees clockwise from north, preceded
    by a ``DO_CHANGE_SPEED`` (178, ground speed in m/s) wherever the speed changes by more than
    1 mm/s. The format carries no times: the speeds do.

    Examples
    --------
    >>> tab = MotionTable("m", "agent", ("a",), np.array([0.0, 1.0]), np.array([[0.0], [1.0]]),
    ...     np.zeros((2, 1)), np.zeros((2, 1)), np.ones((2, 1)), *(np.zeros((2, 1)),) * 3)
    >>> print(mission_text(tab, GeoFrame(0.0, 0.0), 0).replace("\\t", " "), end="")
    QGC WPL 110
    0 1 0 16 0 0 0 0 0.0000000000 0.0000000000 0.0000 1
    1 0 2 178 1 1.000000 -1 0 0 0 0 1
    2 0 3 16 0 0 0 90.000000 0.0000000000 0.0000000000 0.0000 1
    3 0 3 16 0 0 0 90.000000 0.0000000000 0.0000089832 0.0000 1
    """
    lat, lon, h = frame.to_geodetic(tab.x[:, k], tab.y[:, k])
    # Fixed-point text (no exponents), as ground stations write it.
    lat_s = [f"{v:.{_DEG_DIGITS}f}" for v in lat.tolist()]
    lon_s = [f"{v:.{_DEG_DIGITS}f}" for v in lon.tolist()]
    rel = [f"{v:.{_ALT_DIGITS}f}" for v in (h - h[0] + 0.0).tolist()]  # the frame is relative to home
    yaw = [f"{v:.6f}" for v in frame.bearing_deg(tab.heading[:, k]).tolist()]
    speed = np.round(tab.speed[:, k], 6).tolist()
    home = f"{lat_s[0]}\t{lon_s[0]}\t{h[0]:.{_ALT_DIGITS}f}"
    rows = [_QGC_HEADER, f"0\t1\t{_FRAME_GLOBAL}\t{_NAV_WAYPOINT}\t0\t0\t0\t0\t{home}\t1"]
    last = math.inf
    for i in range(tab.n_times):
        if abs(speed[i] - last) > _SPEED_STEP_MPS:
            rows.append(
                f"{len(rows) - 1}\t0\t{_FRAME_MISSION}\t{_DO_CHANGE_SPEED}\t1\t{speed[i]:.6f}\t-1\t0\t0\t0\t0\t1"
            )
            last = speed[i]
        rows.append(
            f"{len(rows) - 1}\t0\t{_FRAME_GLOBAL_RELATIVE_ALT}\t{_NAV_WAYPOINT}\t0\t0\t0\t{yaw[i]}"
            f"\t{lat_s[i]}\t{lon_s[i]}\t{rel[i]}\t1"
        )
    return "\n".join(rows) + "\n"
