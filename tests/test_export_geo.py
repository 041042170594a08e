"""coilpath.export.geo: the local frame on WGS84, and GeoJSON, KML and QGC missions that their readers accept.

Oracles: pymap3d's inverse (geodetic → ENU) for the round trip; an independent geodetic →
ECEF closed form projected on the origin's east/north/up axes for the forward conversion;
geojson-pydantic for RFC 7946; xml.etree for the KML.
"""

import datetime as dt
import json
import math
import xml.etree.ElementTree as ET

import numpy as np
import pymap3d
import pytest
from geojson_pydantic import FeatureCollection
from hypothesis import given, settings
from hypothesis import strategies as st

from coilpath.errors import CoilpathError, InputError
from coilpath.export import GeoFrame, MotionTable, geojson_text, kml_document, mission_text

A, F_ = 6378137.0, 1 / 298.257223563  # WGS84
E2 = F_ * (2 - F_)


def _ecef(lat, lon, h):
    """Geodetic (deg, deg, m) → ECEF (m): the closed form, written here independently of pymap3d."""
    la, lo = np.radians(lat), np.radians(lon)
    n = A / np.sqrt(1 - E2 * np.sin(la) ** 2)
    return np.stack(
        ((n + h) * np.cos(la) * np.cos(lo), (n + h) * np.cos(la) * np.sin(lo), (n * (1 - E2) + h) * np.sin(la))
    )


def _table(n_points=3, n_times=4, seed=0, half=1000.0):
    """A motion on a 2 km site (x, y in ±1 km), headings and speeds arbitrary."""
    rng = np.random.default_rng(seed)
    shape = (n_times, n_points)
    xy = rng.uniform(-half, half, (2, *shape))
    vals = rng.normal(size=(5, *shape))
    return MotionTable(
        "m", "agent", tuple(f"a{k}" for k in range(n_points)), np.arange(n_times) * 0.5 - 1.0, xy[0], xy[1], *vals
    )


@settings(max_examples=30, deadline=None)
@given(lat=st.floats(-80, 80), lon=st.floats(-180, 180), alt=st.floats(-100, 5000), rot=st.floats(-359, 359))
def test_round_trip_to_local_within_a_millimetre_over_a_2_km_site(lat, lon, alt, rot):
    f = GeoFrame(lat, lon, alt, rot)
    tab = _table(4, 6, seed=int(abs(lat * 1000)) % 97)
    la, lo, h = f.to_geodetic(tab.x, tab.y)
    e, n, u = pymap3d.geodetic2enu(la, lo, h, lat, lon, alt)  # the geodesy library's inverse, by hand
    c, s = math.cos(math.radians(rot)), math.sin(math.radians(rot))
    np.testing.assert_allclose(e * c + n * s, tab.x, rtol=0, atol=1e-6)
    np.testing.assert_allclose(-e * s + n * c, tab.y, rtol=0, atol=1e-6)
    np.testing.assert_allclose(u, 0.0, rtol=0, atol=1e-6)
    # The same through the written GeoJSON (its coordinates rounded to 1e-10 deg, 0.1 mm).
    doc = json.loads(geojson_text(tab, f))
    pts = [ft for ft in doc["features"] if ft["geometry"]["type"] == "Point"]
    lon_w, lat_w, h_w = np.array([p["geometry"]["coordinates"] for p in pts]).T
    x, y, up = f.to_local(lat_w, lon_w, h_w)
    k = np.array([p["properties"]["index"] for p in pts])
    i = np.array([round((p["properties"]["t_s"] + 1.0) / 0.5) for p in pts])
    assert np.hypot(x - tab.x[i, k], y - tab.y[i, k]).max() < 1e-3 and np.abs(up).max() < 1e-3


def test_forward_conversion_against_an_independent_ecef_projection():
    f = GeoFrame(47.3977, 8.5456, 488.0, 30.0)
    tab = _table(5, 5, seed=3)
    la, lo, h = f.to_geodetic(tab.x, tab.y)
    d = _ecef(la, lo, h) - _ecef(f.lat_deg, f.lon_deg, f.alt_m)[:, None, None]
    p, q = math.radians(f.lat_deg), math.radians(f.lon_deg)
    east = np.array([-math.sin(q), math.cos(q), 0.0])
    north = np.array([-math.sin(p) * math.cos(q), -math.sin(p) * math.sin(q), math.cos(p)])
    up = np.array([math.cos(p) * math.cos(q), math.cos(p) * math.sin(q), math.sin(p)])
    e_, n_, u_ = (np.tensordot(v, d, axes=(0, 0)) for v in (east, north, up))
    r = math.radians(30.0)
    np.testing.assert_allclose(e_, tab.x * math.cos(r) - tab.y * math.sin(r), rtol=0, atol=1e-6)
    np.testing.assert_allclose(n_, tab.x * math.sin(r) + tab.y * math.cos(r), rtol=0, atol=1e-6)
    np.testing.assert_allclose(u_, 0.0, rtol=0, atol=1e-6)
    # A point d from the origin lies d²/(2R) above its height (the site is the tangent plane).
    dist2 = tab.x**2 + tab.y**2
    assert np.all(h - 488.0 > 0.5 * dist2 / 6.4e6) and np.all(h - 488.0 < 0.5 * dist2 / 6.3e6)


@pytest.mark.parametrize(
    ("heading", "rotation", "bearing"),
    [
        (0.0, 0.0, 90.0),
        (math.pi / 2, 0.0, 0.0),
        (math.pi, 0.0, 270.0),
        (-math.pi / 2, 0.0, 180.0),
        (0.0, 90.0, 0.0),
        (0.0, 30.0, 60.0),
        (0.0, 90.00000000000001, 0.0),
    ],  # the last: mod 360 rounds up to 360
)
def test_bearing_is_degrees_clockwise_from_north(heading, rotation, bearing):
    b = GeoFrame(10.0, 20.0, 0.0, rotation).bearing_deg(np.array([heading]))
    assert 0.0 <= b[0] < 360.0 and b[0] == pytest.approx(bearing, abs=1e-12)


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"lat_deg": 90.0}, "lat_deg"),
        ({"lat_deg": -91.0}, "lat_deg"),
        ({"lon_deg": 181.0}, "lon_deg"),
        ({"alt_m": math.nan}, "alt_m"),
        ({"rotation_deg": math.inf}, "rotation_deg"),
        ({"epoch": dt.datetime(2020, 1, 1)}, "epoch"),
    ],
)
def test_frame_out_of_range_names_the_field(kw, field):
    with pytest.raises(InputError) as e:
        GeoFrame(**{"lat_deg": 0.0, "lon_deg": 0.0, **kw})
    assert e.value.field == field


def test_times_are_the_epoch_plus_t():
    f = GeoFrame(0.0, 0.0, epoch=dt.datetime(2026, 5, 1, 12, 0, tzinfo=dt.timezone(dt.timedelta(hours=2))))
    assert f.times_iso(np.array([0.0, 90.5])) == ["2026-05-01T10:00:00.000000Z", "2026-05-01T10:01:30.500000Z"]


def test_geojson_validates_against_rfc_7946_with_lon_lat_order():
    f = GeoFrame(47.3977, 8.5456, 488.0, 0.0)
    tab = _table(3, 4)
    doc = json.loads(geojson_text(tab, f))  # the text as written
    fc = FeatureCollection.model_validate(doc)
    kinds = [ft.geometry.type for ft in fc.features]
    assert kinds == ["LineString"] * 3 + ["Point"] * 12
    line = doc["features"][0]
    assert len(line["geometry"]["coordinates"]) == 4
    lon, lat, _ = line["geometry"]["coordinates"][0]
    assert abs(lon - 8.5456) < 0.02 and abs(lat - 47.3977) < 0.01  # [lon, lat], not [lat, lon]
    p = doc["features"][3]["properties"]
    assert set(p) == {
        "motion",
        "kind",
        "index",
        "label",
        "t_s",
        "time",
        "heading_deg",
        "speed_mps",
        "accel_mps2",
        "curvature_per_m",
        "yaw_rate_dps",
    }
    assert p["speed_mps"] == round(float(tab.speed[0, 0]), 9) and p["time"] == "1999-12-31T23:59:59.000000Z"
    assert p["heading_deg"] == pytest.approx(float(f.bearing_deg(tab.heading[:1, :1])[0, 0]), abs=1e-9)
    assert p["yaw_rate_dps"] == pytest.approx(-math.degrees(tab.yaw_rate[0, 0]), abs=1e-9)


def test_kml_is_valid_xml_with_one_timed_track_per_agent():
    f = GeoFrame(-33.86, 151.21, 10.0, 45.0)
    tab = _table(4, 7)
    root = ET.fromstring(kml_document(tab, f).encode("utf-8"))
    ns = {"k": "http://www.opengis.net/kml/2.2", "gx": "http://www.google.com/kml/ext/2.2"}
    tracks = root.findall(".//gx:Track", ns)
    assert len(tracks) == 4
    for k, tr in enumerate(tracks):
        when = [w.text for w in tr.findall("k:when", ns)]
        coords = [c.text.split() for c in tr.findall("gx:coord", ns)]
        angles = [a.text.split() for a in tr.findall("gx:angles", ns)]
        assert when == f.times_iso(tab.t) and len(coords) == len(angles) == 7
        assert tr.find("k:altitudeMode", ns).text == "clampToGround"
        lat, lon, _ = f.to_geodetic(tab.x[:, k], tab.y[:, k])
        np.testing.assert_allclose([float(c[0]) for c in coords], lon, rtol=0, atol=1e-10)
        np.testing.assert_allclose([float(c[1]) for c in coords], lat, rtol=0, atol=1e-10)
        np.testing.assert_allclose([float(a[0]) for a in angles], f.bearing_deg(tab.heading[:, k]), atol=1e-9)


def test_qgc_mission_lines_follow_the_format():
    f = GeoFrame(47.0, 8.0, 400.0, 0.0)
    tab = _table(2, 5)
    text = mission_text(tab, f, 1)
    lines = text.splitlines()
    assert lines[0] == "QGC WPL 110"
    rows = [ln.split("\t") for ln in lines[1:]]
    assert all(len(r) == 12 for r in rows) and [int(r[0]) for r in rows] == list(range(len(rows)))
    assert rows[0][1:4] == ["1", "0", "16"]  # home: current, global frame, NAV_WAYPOINT
    wps = [r for r in rows[1:] if r[3] == "16"]
    speeds = [r for r in rows[1:] if r[3] == "178"]
    assert len(wps) == 5 and all(r[2] == "3" for r in wps)
    assert len(speeds) == len({round(float(v), 6) for v in tab.speed[:, 1]})  # random speeds: all differ
    lat, lon, h = f.to_geodetic(tab.x[:, 1], tab.y[:, 1])
    np.testing.assert_allclose([float(r[8]) for r in wps], lat, rtol=0, atol=1e-10)
    np.testing.assert_allclose([float(r[9]) for r in wps], lon, rtol=0, atol=1e-10)
    np.testing.assert_allclose([float(r[10]) for r in wps], h - h[0], rtol=0, atol=1e-4)
    np.testing.assert_allclose([float(r[7]) for r in wps], f.bearing_deg(tab.heading[:, 1]), rtol=0, atol=1e-6)


def test_a_non_finite_value_is_refused_not_written_as_nan():
    tab = _table(2, 3)
    tab.speed[1, 1] = float("nan")
    with pytest.raises(CoilpathError, match="speed_mps is not finite"):
        geojson_text(tab, GeoFrame(0.0, 0.0))


def test_no_format_writes_a_nan(tmp_path):
    from coilpath.export import FORMATS, write_exports

    tab = _table(2, 3)
    tab.curvature[0, 0] = float("inf")
    with pytest.raises(CoilpathError, match="curvature are not finite"):
        write_exports(tmp_path / "x", [tab], FORMATS, GeoFrame(0.0, 0.0))
    assert not (tmp_path / "x").exists()


def test_a_single_instant_has_points_and_no_one_position_linestring():
    doc = json.loads(geojson_text(_table(3, 1), GeoFrame(47.0, 8.0)))
    FeatureCollection.model_validate(doc)
    assert [f["geometry"]["type"] for f in doc["features"]] == ["Point"] * 3
