"""``coilpath run`` with ``[outputs] export`` and ``coilpath export``: the files, their exact values, bad input.

The run is a 6-body formation over short windows (about a second). CSV values are compared
with the kinematics recomputed here (speed_ratios of the study's own state) to the bit: the
CSV writes the shortest text that reads back exactly.
"""

import csv
import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coilpath.budget import BudgetError, limit
from coilpath.cli import main
from coilpath.errors import InputError
from coilpath.export import COLUMNS, FORMATS, export_cost, geo
from coilpath.kinematics import speed_ratios
from coilpath.output import MANIFEST, staged_output
from coilpath.runner import preflight, run_study
from coilpath.scenario import Scenario, geodetic, load_scenario
from coilpath.scenario.geodetic import EXPORT_FORMATS

SCENARIO = """
name = "export"
[formation]
bodies = [{ count = 1, length = 1.2, width = 0.25, hole = 0.1 }, { count = 5, length = 0.9, width = 0.25, hole = 0.1 }]
[path]
pitch = 0.4
start_turns = 6.0
[turn]
pitch = 1.0
radius = 2.5
[studies.trajectory]
t_end = 6.0
dt = 0.5
[studies.turnaround]
t_start = -4.0
t_end = 4.0
dt = 0.5
[studies.first_contact]
enabled = false
[studies.min_pitch]
enabled = false
[studies.max_speed]
enabled = false
[outputs]
figures = false
workbooks = "never"
export = ["csv", "geojson"]
export_of = "handles"
[geodetic]
lat_deg = 47.3977
lon_deg = 8.5456
alt_m = 488.0
rotation_deg = 30.0
epoch = 2026-05-01T10:00:00Z
"""
N_BODIES, N_TRAJ, N_TURN = 6, 13, 17


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    d = tmp_path_factory.mktemp("export")
    (d / "s.toml").write_text(SCENARIO, encoding="utf-8")
    assert main(["run", str(d / "s.toml"), "--out", str(d / "results"), "-q"]) == 0
    return d


def _one_line_error(capsys, needle):
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("coilpath: error: ") and needle in err, err
    return err


def _read_csv(path):
    with open(path, encoding="utf-8", newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1:]


def test_the_format_lists_and_height_ranges_agree():
    assert FORMATS == EXPORT_FORMATS and geo.ALT_RANGE_M == geodetic.ALT_RANGE_M


def test_run_writes_the_store_and_the_formats_asked_for(run):
    files = {p.relative_to(run / "results").as_posix() for p in (run / "results").rglob("*") if p.is_file()}
    want = {"export/motion.npz"} | {f"export/{m}.{e}" for m in ("trajectory", "turnaround") for e in ("csv", "geojson")}
    assert want <= files and not any(f.endswith((".kml", ".parquet")) for f in files)
    summary = json.loads((run / "results" / "summary.json").read_text(encoding="utf-8"))["export"]
    assert summary == {
        "motions": ["trajectory", "turnaround"],
        "of": "handles",
        "formats": ["csv", "geojson"],
        "store": "export/motion.npz",
    }


@pytest.mark.parametrize(
    ("motion", "study", "n_times"), [("trajectory", "trajectory", N_TRAJ), ("turnaround", "turn_motion", N_TURN)]
)
def test_csv_values_are_the_runs_exact_values(run, motion, study, n_times):
    sc = load_scenario(run / "s.toml")
    f = sc.build_formation()
    res = run_study(sc, f, study)  # the same study again: deterministic
    st = res.state
    r = speed_ratios(res.path, st)  # the library's exact dr/ds and curvature
    v = sc.motion.lead_speed
    head, rows = _read_csv(run / "results" / "export" / f"{motion}.csv")
    assert tuple(head) == COLUMNS and len(rows) == n_times * (N_BODIES + 1)
    cols = {c: np.array([float(row[i]) for row in rows]).reshape(n_times, -1) for i, c in enumerate(head) if i != 2}
    assert [row[2] for row in rows[: N_BODIES + 1]] == f.labels("en")
    np.testing.assert_array_equal(cols["t_s"][:, 0], st.t)
    np.testing.assert_array_equal(cols["x_m"], st.xy[..., 0])
    np.testing.assert_array_equal(cols["y_m"], st.xy[..., 1])
    np.testing.assert_array_equal(cols["speed_mps"], st.speed)
    np.testing.assert_array_equal(cols["accel_mps2"], r.tangential(v, 0.0))
    np.testing.assert_array_equal(cols["curvature_per_m"], r.curvature)
    np.testing.assert_array_equal(cols["yaw_rate_ccw_rad_s"], r.curvature * st.speed)
    np.testing.assert_array_equal(cols["heading_ccw_from_x_rad"], np.arctan2(st.tangent[..., 1], st.tangent[..., 0]))


def test_export_command_writes_every_format_for_agents(run, capsys):
    out = run / "all"
    args = ["export", str(run / "results"), "--out", str(out), "--json"]
    assert main([*args, *(a for f in FORMATS for a in ("--format", f))]) == 0
    printed = json.loads(capsys.readouterr().out)
    files = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())
    assert printed == {"export": {"formats": list(FORMATS), "of": "agents", "files": len(files) - 1}}  # - manifest
    missions = [f for f in files if f.startswith("mission/")]
    assert len(missions) == 2 * N_BODIES and "mission/turnaround/agent_005.waypoints" in missions
    _, rows = _read_csv(out / "trajectory.csv")
    assert len(rows) == N_TRAJ * N_BODIES
    import pyarrow.parquet as pq

    table = pq.read_table(out / "turnaround.parquet")
    assert tuple(table.column_names) == COLUMNS and table.num_rows == N_TURN * N_BODIES
    _, crow = _read_csv(out / "turnaround.csv")
    np.testing.assert_array_equal(table.column("speed_mps").to_numpy(), [float(r[6]) for r in crow])
    root = ET.parse(out / "trajectory.kml").getroot()
    tracks = root.findall(".//{http://www.google.com/kml/ext/2.2}Track")
    assert len(tracks) == N_BODIES
    assert all(len(t.findall("{http://www.opengis.net/kml/2.2}when")) == N_TRAJ for t in tracks)
    first = tracks[0].find("{http://www.opengis.net/kml/2.2}when").text
    assert first == "2026-05-01T10:00:00.000000Z"  # the scenario's epoch: t = 0 s
    assert json.loads((out / MANIFEST).read_text(encoding="utf-8"))["command"] == "export"


def test_origin_and_rotation_flags_override_the_runs_frame(run, capsys):
    out = run / "moved"
    assert (
        main(
            [
                "export",
                str(run / "results"),
                "-f",
                "geojson",
                "--origin",
                "-33.86,151.21",
                "--rotation",
                "0",
                "-o",
                str(out),
                "-q",
            ]
        )
        == 0
    )
    doc = json.loads((out / "trajectory.geojson").read_text(encoding="utf-8"))
    lon, lat, h = doc["features"][0]["geometry"]["coordinates"][0]
    assert abs(lat + 33.86) < 1e-3 and abs(lon - 151.21) < 1e-3 and abs(h - 488.0) < 1.0  # the run's height kept


def test_a_run_without_geodetic_needs_an_origin(tmp_path, capsys):
    text = SCENARIO.split("[geodetic]")[0].replace('export = ["csv", "geojson"]', 'export = ["csv"]')
    (tmp_path / "s.toml").write_text(text, encoding="utf-8")
    assert main(["run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "r"), "-q"]) == 0
    assert main(["export", str(tmp_path / "r"), "-f", "kml", "-o", str(tmp_path / "k")]) == 2
    _one_line_error(capsys, "--origin")
    assert not (tmp_path / "k").exists()
    assert main(["export", str(tmp_path / "r"), "-f", "kml", "--origin", "1,2,3", "-o", str(tmp_path / "k"), "-q"]) == 0
    assert (tmp_path / "k" / "turnaround.kml").is_file()


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["-f", "shp"], "--format = 'shp'"),
        (["-f", "kml", "--origin", "95,0"], "--origin = 95.0"),
        (["-f", "kml", "--origin", "45"], "--origin = '45'"),
        (["-f", "kml", "--origin", "45,7,1e9"], "--origin = 1000000000.0"),
        (["-f", "kml", "--rotation", "nan"], "--rotation"),
        (["-f", "kml", "--epoch", "yesterday"], "--epoch = 'yesterday'"),
        ([], "--format"),
    ],
)
def test_bad_flags_one_line_exit_2_nothing_written(run, capsys, args, needle):
    out = run / "bad"
    assert main(["export", str(run / "results"), *args, "-o", str(out)]) == 2
    _one_line_error(capsys, needle)
    assert not out.exists()


def test_folders_that_are_not_a_runs_export_are_refused(run, tmp_path, capsys):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("x")
    with staged_output(tmp_path / "plain", command="run") as stage:  # coilpath's, but no export
        (stage / "summary.json").write_text("{}")
    for folder, needle in [
        (tmp_path / "mine", "results folder of `coilpath run`"),
        (tmp_path / "nowhere", "results folder of `coilpath run`"),
        (tmp_path / "plain", "[outputs] export"),
    ]:
        assert main(["export", str(folder), "-f", "csv", "-o", str(tmp_path / "o")]) == 2
        _one_line_error(capsys, needle)
    assert main(["export", str(run / "results"), "-f", "csv", "-o", str(run / "results" / "inner")]) == 2
    _one_line_error(capsys, "--out")
    assert main(["export", str(run / "results"), "-f", "csv", "-o", str(tmp_path / "mine")]) == 2  # not coilpath's
    _one_line_error(capsys, "did not write it")
    assert (tmp_path / "mine" / "notes.txt").read_text() == "x"


def test_a_changed_store_is_refused(run, tmp_path, capsys):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(run / "results", copy)
    with open(copy / "export" / "motion.npz", "ab") as fh:
        fh.write(b"x")
    assert main(["export", str(copy), "-f", "csv", "-o", str(tmp_path / "o")]) == 2
    _one_line_error(capsys, "as coilpath wrote it")


def test_preflight_checks_the_export_before_anything_runs():
    geo = {"lat_deg": 1.0, "lon_deg": 2.0}
    with pytest.raises(InputError) as e:
        preflight(Scenario.model_validate({"outputs": {"export": ["kml"]}}))
    assert e.value.field == "geodetic"
    off = {"trajectory": {"enabled": False}, "turnaround": {"enabled": False}}
    with pytest.raises(InputError) as e:
        preflight(Scenario.model_validate({"outputs": {"export": ["csv"]}, "studies": off, "geodetic": geo}))
    assert e.value.field == "outputs.export"
    plan = dict(preflight(Scenario.model_validate({"outputs": {"export": list(FORMATS)}, "geodetic": geo})))
    assert plan["export"].field == "outputs.export"


def test_the_paper_formation_over_1000_steps_fits_and_a_huge_export_is_refused_naming_the_field():
    c = export_cost(223 * 1000, FORMATS, geodetic=True)  # 223 agents x 1,000 steps, every format
    assert c.bytes < 1e9 and c.seconds < 60
    with limit(max_bytes=64 * 2**30, max_seconds=300):
        with pytest.raises(BudgetError) as e:
            from coilpath.budget import require

            require(export_cost(100_000 * 100_000, ["csv"], geodetic=False))
    assert e.value.field == "outputs.export"


def test_a_route_run_exports_its_trajectory(tmp_path):
    """On a line–arc–line route every handle's exported curvature is the segment's: 0 or 1/5 m."""
    route = """
[route]
segments = [{kind = "line", length = 20}, {kind = "arc", radius = 5, angle = 1.5}, {kind = "line", length = 20}]
"""
    text = SCENARIO.split("[path]")[0] + route + SCENARIO[SCENARIO.index("[studies.trajectory]") :]
    text = text.replace("t_end = 6.0\ndt = 0.5", "t_end = 30.0\ndt = 1.0")
    (tmp_path / "s.toml").write_text(text, encoding="utf-8")
    assert main(["run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "r"), "-q"]) == 0
    head, rows = _read_csv(tmp_path / "r" / "export" / "trajectory.csv")
    kappa = np.array([float(r[head.index("curvature_per_m")]) for r in rows])
    heading = np.array([float(r[head.index("heading_ccw_from_x_rad")]) for r in rows])
    on_arc = np.abs(kappa - 0.2) < 1e-12
    assert len(rows) == 31 * (N_BODIES + 1) and on_arc.any()
    np.testing.assert_allclose(kappa[~on_arc], 0.0, rtol=0, atol=1e-12)
    assert heading.min() >= -1e-12 and heading.max() <= 1.5 + 1e-12
    assert not (tmp_path / "r" / "export" / "turnaround.csv").exists()  # a route has no turnaround


def test_the_shipped_airfield_exports_geojson_that_maps_back_onto_its_tables(tmp_path):
    """scenarios/airfield.toml (8 s of it) with its [geodetic] origin: GeoJSON points back to the CSV's x, y (1 mm)."""
    import re
    from pathlib import Path

    from geojson_pydantic import FeatureCollection

    from coilpath.export import GeoFrame

    site = Path(__file__).resolve().parents[1] / "scenarios" / "airfield.toml"
    text = re.sub(r"(?m)^t_end = .*$", "t_end = 8.0", site.read_text(encoding="utf-8"))
    text += '\n[outputs]\nfigures = false\nviewer = false\nexport = ["csv", "geojson"]\nexport_of = "handles"\n'
    text += "[studies.first_contact]\nenabled = false\n[studies.max_speed]\nenabled = false\n"  # not what is tested
    (tmp_path / "a.toml").write_text(text, encoding="utf-8")
    assert main(["run", str(tmp_path / "a.toml"), "--out", str(tmp_path / "r"), "-q"]) == 0
    doc = json.loads((tmp_path / "r" / "export" / "trajectory.geojson").read_text(encoding="utf-8"))
    FeatureCollection.model_validate(doc)
    _, rows = _read_csv(tmp_path / "r" / "export" / "trajectory.csv")
    pts = [f for f in doc["features"] if f["geometry"]["type"] == "Point"]
    assert len(pts) == len(rows) == 17 * 13  # 0 … 8 s at 0.5 s, 13 handles
    g = load_scenario(site).geodetic
    frame = GeoFrame(g.lat_deg, g.lon_deg, g.alt_m, g.rotation_deg, g.epoch)
    lon, lat, h = np.array([p["geometry"]["coordinates"] for p in pts]).T
    x, y, up = frame.to_local(lat, lon, h)
    by_key = {(float(r[0]), int(r[1])): (float(r[3]), float(r[4])) for r in rows}
    want = np.array([by_key[(p["properties"]["t_s"], p["properties"]["index"])] for p in pts])
    assert np.hypot(x - want[:, 0], y - want[:, 1]).max() < 1e-3 and np.abs(up).max() < 1e-3
    assert pts[0]["properties"]["time"] == "2026-05-01T08:00:00.000000Z"


def test_missions_for_more_agents_than_files_allowed_are_refused_naming_the_field():
    from coilpath.export import MAX_MISSION_FILES

    export_cost(10, ["mission"], geodetic=True, n_points=MAX_MISSION_FILES)  # fine
    with pytest.raises(InputError) as e:
        export_cost(10, ["csv", "mission"], geodetic=True, n_points=MAX_MISSION_FILES + 1)
    assert e.value.field == "outputs.export" and "one file each" in str(e.value)
    sc = Scenario.model_validate(
        {
            "formation": {"bodies": [{"count": 20_000, "length": 0.9, "width": 0.25, "hole": 0.1}]},
            "studies": {
                "turnaround": {"t_start": 0.0, "t_end": 0.0},
                **{k: {"enabled": False} for k in ("trajectory", "first_contact", "min_pitch", "max_speed")},
            },
            "outputs": {"export": ["mission"], "figures": False},
            "geodetic": {"lat_deg": 1.0, "lon_deg": 2.0},
        }
    )
    with pytest.raises(InputError) as e:  # refused by the pre-flight, before any study runs
        preflight(sc)
    assert e.value.field == "outputs.export" and "mission for 20,000" in str(e.value)


def test_a_store_whose_origin_was_edited_is_refused(tmp_path, capsys):
    from coilpath.export import MOTION_STORE, write_motion_store

    with staged_output(tmp_path / "r", command="run") as stage:  # listed in the manifest, but its origin is bad
        (stage / "export").mkdir()
        write_motion_store(stage / MOTION_STORE, [], {"geodetic": {"lat_deg": 1.0, "epoch": "noon"}})
    assert main(["export", str(tmp_path / "r"), "-f", "csv", "-o", str(tmp_path / "o")]) == 2
    _one_line_error(capsys, "as coilpath wrote it")


VALUES = [
    "0",
    "-0",
    "47.3,8.5",
    "47.3,8.5,400",
    "91,0",
    "0,181",
    "1,2,3,4",
    ",",
    "nan,0",
    "inf",
    "1e308",
    "-1e308",
    "abc",
    "",
    "2026-05-01T10:00:00Z",
    "2026-05-01",
    "30",
    "-359.9",
    "360",
    "1,5",
]


@settings(max_examples=40, deadline=None, database=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    flags=st.lists(st.sampled_from(["--origin", "--rotation", "--epoch", "--format"]), min_size=1, max_size=3),
    values=st.lists(st.sampled_from(VALUES) | st.floats().map(repr), min_size=3, max_size=3),
    fmt=st.sampled_from([*FORMATS, "shp", ""]),
)
def test_fuzzed_export_flags_exit_0_or_one_line_and_2(run, capsys, flags, values, fmt):
    out = run / "fuzz"
    args = ["export", str(run / "results"), "-f", fmt, "-o", str(out), "-q"]
    for flag, value in zip(flags, values, strict=False):
        args += [flag, value]
    before = sorted((p.relative_to(out).as_posix(), p.stat().st_size) for p in out.rglob("*")) if out.exists() else None
    rc = main(args)
    err = capsys.readouterr().err
    if rc != 0:  # a refused export leaves the earlier one as it was
        after = (
            sorted((p.relative_to(out).as_posix(), p.stat().st_size) for p in out.rglob("*")) if out.exists() else None
        )
        assert after == before
    if rc == 0:
        assert err == "" and (out / MANIFEST).is_file()
    else:
        assert rc == 2 and err.count("\n") == 1 and err.startswith("coilpath: error: "), (args, err)
        assert "Traceback" not in err
