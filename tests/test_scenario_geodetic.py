"""The [geodetic] table and the [outputs] export fields: read from TOML, every problem naming its field."""

import datetime as dt

import pytest

from coilpath.cli import main
from coilpath.scenario import ScenarioError, parse_scenario


def test_geodetic_table_reads_a_toml_date_time():
    sc = parse_scenario(
        "[geodetic]\nlat_deg = 47.4\nlon_deg = 8\nalt_m = 410\nrotation_deg = -15.5\n"
        "epoch = 2026-05-01T12:00:00+02:00\n"
        '[outputs]\nexport = ["kml", "mission"]\nexport_of = "handles"\n'
    )
    g = sc.geodetic
    assert (g.lat_deg, g.lon_deg, g.alt_m, g.rotation_deg) == (47.4, 8.0, 410.0, -15.5)
    assert g.epoch == dt.datetime(2026, 5, 1, 10, 0, tzinfo=dt.UTC)
    assert sc.outputs.export == ["kml", "mission"] and sc.outputs.export_of == "handles"


def test_defaults_export_nothing_and_have_no_origin():
    sc = parse_scenario("")
    assert sc.geodetic is None and sc.outputs.export == [] and sc.outputs.export_of == "agents"


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("[geodetic]\nlat_deg = 90\nlon_deg = 0\n", "geodetic.lat_deg"),
        ("[geodetic]\nlat_deg = 0\nlon_deg = -180.5\n", "geodetic.lon_deg"),
        ("[geodetic]\nlat_deg = 0\nlon_deg = 0\nalt_m = 2e5\n", "geodetic.alt_m"),
        ("[geodetic]\nlat_deg = 0\nlon_deg = 0\nrotation_deg = 360\n", "geodetic.rotation_deg"),
        ('[geodetic]\nlat_deg = "47"\nlon_deg = 0\n', "geodetic.lat_deg"),
        ("[geodetic]\nlon_deg = 0\n", "geodetic.lat_deg"),
        ("[geodetic]\nlat_deg = 0\nlon_deg = 0\nepoch = 2026-05-01T12:00:00\n", "geodetic.epoch"),  # no zone
        ("[geodetic]\nlat_deg = 0\nlon_deg = 0\nheight = 3\n", "geodetic.height"),
        ('[outputs]\nexport = ["shp"]\n', "outputs.export[0]"),
        ('[outputs]\nexport_of = "bodies"\n', "outputs.export_of"),
    ],
)
def test_every_problem_names_its_field(text, needle):
    with pytest.raises(ScenarioError) as e:
        parse_scenario(text, "s.toml")
    assert any(line.startswith(f"s.toml: {needle}") for line in e.value.problems), e.value.problems


def test_validate_refuses_a_geographic_export_without_an_origin(tmp_path, capsys):
    (tmp_path / "s.toml").write_text('[outputs]\nexport = ["geojson"]\n', encoding="utf-8")
    assert main(["validate", str(tmp_path / "s.toml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("coilpath: error: geodetic = None is out of range"), err
