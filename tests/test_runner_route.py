"""[route] through the scenario and the run: parsing with located errors, the planned studies, the two shipped
sites run by ``coilpath run`` (small windows), and one-line errors naming the route's fields."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

from coilpath.cli import main
from coilpath.errors import InputError
from coilpath.paths import route_path
from coilpath.runner import planned_studies, preflight, run_study
from coilpath.scenario import ScenarioError, load_scenario, parse_scenario
from coilpath.studies import route_max_speed
from coilpath.studies.route import lead_in

ROOT = Path(__file__).resolve().parents[1]
SITES = {"square_route": ROOT / "scenarios" / "square_route.toml", "airfield": ROOT / "scenarios" / "airfield.toml"}

SMALL = """
name = "r"
[formation]
bodies = [{count = 6, length = 2.2, width = 0.3, hole = 0.275}]
[studies.trajectory]
t_end = 10.0
[outputs]
figures = false
viewer = false
[route]
"""


@pytest.mark.parametrize(
    ("table", "where"),
    [
        (
            'segments = [{kind = "line", length = 1}, {kind = "arc", radius = -1, angle = 3}]',
            "route.segments[1].radius",
        ),
        ('segments = [{kind = "arc", radius = 1}]', "route.segments[0].angle"),
        ('segments = [{kind = "helix"}]', "route.segments[0]"),
        ("waypoints = [[0, 0], [1]]", "route.waypoints[1]"),
        ('waypoints = [[0, 0], [1, 0]]\nmethod = "spline"', "route.method"),
        ("waypoints = [[0, 0], [1, 0]]\nsegments = [{kind = 'line', length = 1}]", "route"),
        ("method = 'biarc'", "route"),
        ("waypoints = [[0, 0], [1, 0]]\nspeed = 3", "route.speed"),
    ],
)
def test_route_table_errors_name_the_field(table, where):
    with pytest.raises(ScenarioError) as e:
        parse_scenario(SMALL + table, "s.toml")
    assert str(e.value).startswith(f"s.toml: {where}:"), str(e.value)


def test_a_route_plans_the_studies_of_any_path_and_skips_the_spirals():
    sc = parse_scenario(SMALL + 'segments = [{kind = "line", length = 40}]')
    assert planned_studies(sc) == ["route", "trajectory", "route_contact", "route_max_speed"]
    assert [name for name, _ in preflight(sc)] == planned_studies(sc)
    assert not sc.is_contest_geometry()
    sc = sc.with_overrides({"studies.collision_probability.enabled": True, "uncertainty.sigma": 0.01})
    assert "collision_probability" in planned_studies(sc)  # a route has no turnaround: its motion either way
    sc = sc.with_overrides({"studies.collision_probability.window": "trajectory"})
    assert "collision_probability" in planned_studies(sc)
    sc = sc.with_overrides({"studies.agility.enabled": True, "studies.speed_profile.enabled": True})
    assert planned_studies(sc)[-2:] == ["speed_profile", "agility"]


@pytest.mark.parametrize(
    ("table", "needle"),
    [
        ('segments = [{kind = "line", length = 40}, {kind = "arc", radius = 2, angle = 0}]', "route.segments[1].angle"),
        (
            "waypoints = [[0, 0], [30, 0], [30, 30]]\nmin_turn_radius = 40",
            # The biarc (0, 0) at 0° to (30, 0) at 45° (the bisector there): d = 8.385 m, its second arc
            # from (16.228, -2.965) turns at 2·(t × c)/|c|² = 0.0770 1/m (by hand).
            "route.waypoints[1] = 'radius 12.9844 m' is out of range",
        ),
        (
            'waypoints = [[0, 0], [30, 0], [30, 5], [60, 5]]\nmethod = "clothoid"\nmin_turn_radius = 6',
            "route.waypoints[2]",
        ),
        ('segments = [{kind = "line", length = 4}]', "studies.trajectory.t_end = 10.0 is out of range"),
    ],
)
def test_route_geometry_errors_are_one_line_naming_the_field(tmp_path, capsys, table, needle):
    f = tmp_path / "bad.toml"
    f.write_text(SMALL + table, encoding="utf-8")
    assert main(["validate", str(f)]) == 2
    assert main(["run", str(f), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("coilpath: error: ") and needle in err[-1], err
    assert not any("Traceback" in line for line in err)


def _small_site(name: str, tmp_path: Path, t_end: float) -> Path:
    """The shipped site with a short trajectory window and no figures (the rest as shipped)."""
    text = SITES[name].read_text(encoding="utf-8")
    text = re.sub(r"(?m)^t_end = .*$", f"t_end = {t_end}", text)
    f = tmp_path / f"{name}.toml"
    f.write_text(text + "\n[outputs]\nfigures = false\nviewer = false\n", encoding="utf-8")
    return f


@pytest.mark.parametrize(("name", "t_end"), [("square_route", 12.0), ("airfield", 8.0)])
def test_the_shipped_sites_run(tmp_path, name, t_end):
    f = _small_site(name, tmp_path, t_end)
    out = tmp_path / "out"
    assert main(["run", str(f), "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    sc = load_scenario(SITES[name])
    formation = sc.build_formation()
    path = route_path(sc.route, lead_in=lead_in(formation))
    assert summary["route"]["length_m"] == pytest.approx(path.s_max, abs=1e-9)
    assert summary["route"]["lead_in_m"] == pytest.approx(lead_in(formation), abs=1e-9)
    assert set(summary["route"]["skipped"]) == {"min_pitch", "turnaround"}
    assert summary["trajectory"]["t_end_s"] == t_end
    assert summary["route_contact"]["time_s"] is None  # both sites are clear
    ms = route_max_speed(formation, path=path, speed_limit=sc.limits.speed_limit)
    assert summary["route_max_speed"]["speed_mps"] == pytest.approx(ms.speed_mps, rel=1e-12)
    rows = (out / "trajectory.csv").read_text(encoding="utf-8").splitlines()
    assert len(rows) == 1 + (int(t_end / sc.studies.trajectory.dt) + 1) * formation.n_handles
    lead = [r.split(",") for r in rows[1:] if r.split(",")[1] == "0"]
    v = sc.motion.lead_speed
    want = path.point([v * float(r[0]) for r in lead])
    got = np.array([[float(r[3]), float(r[4])] for r in lead])
    assert np.abs(got - want).max() <= 5e-7  # written to 6 decimals
    assert (out / "route_clearance.csv").is_file()


def test_a_line_arc_clothoid_arc_line_route_runs(tmp_path):
    table = """start = {x = 2.0, y = -1.0, heading = 30.0}
segments = [
    {kind = "line", length = 20.0},
    {kind = "arc", radius = 10.0, angle = 60.0},
    {kind = "clothoid", length = 15.0, curvature_rate = -0.013333333333333334},
    {kind = "arc", radius = 10.0, angle = -45.0},
    {kind = "line", length = 20.0},
]"""
    site = "\n[space]\nboundary = [[-100, -100], [100, -100], [100, 100], [-100, 100]]\n"
    f = tmp_path / "segments.toml"
    f.write_text(SMALL + table + site, encoding="utf-8")
    out = tmp_path / "out"
    assert main(["run", str(f), "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    # 20 + 10·π/3 + 15 + 10·π/4 + 20 m; the clothoid from 1/10 to −1/10 1/m turns by 0.
    assert summary["route"]["length_m"] == pytest.approx(55 + 10 * np.pi * (1 / 3 + 1 / 4), abs=1e-9)
    assert summary["route"]["segments"] == {"LineSegment": 2, "CircularArc": 2, "Clothoid": 1}
    assert {"trajectory", "route_contact", "route_max_speed", "space_clearance"} <= set(summary)
    assert "first_contact" not in summary and "max_lead_speed" not in summary
    space = summary["space_clearance"]  # the boundary clearance along the route: well inside the 200 m square
    assert space["motion"] == "route" and space["feasible"] and space["first_exit"] is None
    assert 0.0 < space["boundary"]["min_clearance_m"] < 100.0


@pytest.mark.parametrize("name", ["first_contact", "max_speed", "min_pitch", "turn_motion", "entry_radius"])
def test_a_study_of_the_spiral_or_the_turn_is_refused_on_a_route(name):
    sc = parse_scenario(SMALL + 'segments = [{kind = "line", length = 40}]')
    with pytest.raises(InputError, match=rf"^route = '{name}' is out of range: allowed a study of any path"):
        run_study(sc, sc.build_formation(), name)
    assert run_study(sc, sc.build_formation(), "route_contact").found is False


def test_the_contact_command_on_a_route_scenario_runs_the_routes_contact(tmp_path):
    f = tmp_path / "r.toml"
    f.write_text(SMALL + 'segments = [{kind = "line", length = 40}]', encoding="utf-8")
    out = tmp_path / "o"
    assert main(["contact", str(f), "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert "route_contact" in summary and "first_contact" not in summary
