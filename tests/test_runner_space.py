"""The [space] table through the scenario and the run: parsing, located errors, the stage, its outputs.

Small runs: a 12-body formation on the default spiral (trajectory only, 61 times), so a
run takes well under a second besides its figure.
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import Point, Polygon

from coilpath.errors import InputError
from coilpath.geometry import body_corners
from coilpath.runner import preflight, run_scenario
from coilpath.scenario import parse_scenario

SMALL = """
name = "space"
outputs = {figures = false, viewer = false}
formation.bodies = [{count = 12, length = 1.65, width = 0.3, hole = 0.275}]
[studies]
trajectory = {t_end = 60.0}
first_contact = {enabled = false}
min_pitch = {enabled = false}
turnaround = {enabled = false}
max_speed = {enabled = false}
"""


def _scenario(space: str, extra: str = ""):
    return parse_scenario(SMALL + extra + "\n[space]\n" + space, "s.toml")


def test_default_scenario_has_no_space_and_plans_no_space_study():
    sc = parse_scenario(SMALL)
    assert sc.space is None
    assert "space_clearance" not in [name for name, _ in preflight(sc)]


def test_a_motion_the_run_does_not_compute_is_refused_naming_space_motion():
    sc = _scenario('circle = 30\nmotion = "turnaround"')
    with pytest.raises(InputError) as e:
        preflight(sc)
    assert e.value.field == "space.motion" and "trajectory" in e.value.allowed


def test_run_reports_the_space_clearance_checked_against_shapely(tmp_path):
    # A square site around the coil (r ≈ 8.8 m) with a dent from the left to x = -8 m that the lead runs
    # into after about a third of a turn, and one obstacle.
    site = [[-12, -12], [12, -12], [12, 12], [-12, 12], [-12, 1], [-8, 1], [-8, -1], [-12, -1]]
    obstacle = [[6, -1], [7, -1], [7, 1], [6, 1]]
    sc = _scenario(f"boundary = {site}\nobstacles = [{obstacle}]")
    plan = dict(preflight(sc))
    assert plan["space_clearance"].seconds < 1.0
    report = run_scenario(sc, tmp_path / "out")
    out = tmp_path / "out"
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))["space_clearance"]
    assert summary == report.summary["space_clearance"]
    assert summary["motion"] == "trajectory" and summary["space"]["boundary_vertices"] == 8
    # Every printed number against shapely at the times the CSV lists (6 decimals).
    from coilpath.kinematics import simulate
    from coilpath.studies import default_spiral_path

    f = sc.build_formation()
    path = default_spiral_path(f, sc.path.pitch, sc.theta_lead, clockwise=sc.path.clockwise)
    rows = (out / "space_clearance.csv").read_text(encoding="utf-8").splitlines()
    assert rows[0] == "t_s,boundary_m,boundary_body,obstacle0_m,obstacle0_body"
    poly, obs = Polygon(site), Polygon(obstacle)
    for line in rows[1::10]:
        t, b, bb, o, ob = line.split(",")
        rects = [Polygon(r) for r in body_corners(simulate(path, f, [float(t)]).xy[0], f)]
        signed = [
            r.distance(poly.exterior) if poly.contains(r) else 0.0 if r.intersects(poly) else -r.distance(poly)
            for r in rects
        ]
        dist = [r.distance(obs) for r in rects]
        assert float(b) == pytest.approx(min(signed), abs=1e-6) and int(bb) == int(np.argmin(signed))
        assert float(o) == pytest.approx(min(dist), abs=1e-6) and int(ob) == int(np.argmin(dist))
    first = summary["first_exit"]
    assert 0 < first["time_s"] < 60 and not summary["feasible"]
    for dt, inside in ((-1e-6, True), (1e-6, False)):  # inside just before the exit time, touching just after
        rects = [Polygon(r) for r in body_corners(simulate(path, f, [first["time_s"] + dt]).xy[0], f)]
        assert all(poly.contains(r) and r.distance(poly.exterior) > 0 for r in rects) is inside
    heads = {q: v for q, v, _ in report.headlines}
    assert heads["trajectory in the space"] == ("feasible" if summary["feasible"] else "infeasible")


def test_a_circle_space_with_figures(tmp_path):
    sc = _scenario("circle = 14.0", "").with_overrides({"outputs.figures": True, "outputs.figure_formats": ["png"]})
    report = run_scenario(sc, tmp_path / "out")
    s = report.summary["space_clearance"]
    assert s["space"]["boundary"] == "circle" and s["feasible"] is True
    assert (tmp_path / "out" / "figures" / "space_clearance.png").stat().st_size > 0
    # The smallest clearance is the circle's radius less the farthest corner of any body.
    f = sc.build_formation()
    from coilpath.kinematics import simulate
    from coilpath.studies import default_spiral_path

    path = default_spiral_path(f, sc.path.pitch, sc.theta_lead, clockwise=sc.path.clockwise)
    t = s["boundary"]["at_time_s"]
    corners = body_corners(simulate(path, f, [t]).xy[0], f).reshape(-1, 2)
    far = max(Point(0, 0).distance(Point(p)) for p in corners)
    assert s["boundary"]["min_clearance_m"] == pytest.approx(14.0 - far, abs=1e-9)
    assert math.isfinite(s["boundary"]["min_clearance_m"])


@pytest.mark.parametrize("name", ["square_route", "airfield"])
def test_the_shipped_sites_report_their_space(tmp_path, name):
    """The example sites' [space] on their routes (12 s of each): clear, with shapely's clearances."""
    from coilpath.kinematics import simulate
    from coilpath.paths import route_path
    from coilpath.scenario import load_scenario
    from coilpath.studies.route import lead_in

    root = Path(__file__).resolve().parents[1]
    sc = load_scenario(root / "scenarios" / f"{name}.toml")
    sc = sc.with_overrides({"studies.trajectory.t_end": 12.0, "outputs.figures": False, "outputs.viewer": False})
    report = run_scenario(sc, tmp_path / "out")
    s = report.summary["space_clearance"]
    assert s["motion"] == "route" and s["feasible"] is True
    f = sc.build_formation()
    path = route_path(sc.route, lead_in=lead_in(f))
    site = Polygon(sc.space.boundary)
    b = s["boundary"]
    rects = [Polygon(r) for r in body_corners(simulate(path, f, [b["at_time_s"]], sc.motion.lead_speed).xy[0], f)]
    assert b["min_clearance_m"] == pytest.approx(min(r.distance(site.exterior) for r in rects), abs=1e-9)
    assert all(site.contains(r) for r in rects)
    for o, poly in zip(s["obstacles"], sc.space.obstacles, strict=True):
        at = simulate(path, f, [o["at_time_s"]], sc.motion.lead_speed).xy[0]
        d = [Polygon(r).distance(Polygon(poly)) for r in body_corners(at, f)]
        assert o["min_clearance_m"] == pytest.approx(min(d), abs=1e-9)
        assert d[o["body"]] == pytest.approx(min(d), abs=1e-9)  # bodies on a straight leg tie to rounding


def test_the_command_line_names_the_vertex_and_refuses_a_missing_motion(tmp_path, capsys):
    from coilpath.cli import main

    bad = tmp_path / "bad.toml"
    bad.write_text(SMALL + "\n[space]\nobstacles = [[[0, 0], [2, 0], [2, 2]], [[0, 0], [1, 1], [1, 0], [0, 1]]]\n")
    assert main(["validate", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"{bad}: space.obstacles[1][0]: allowed a simple polygon (edges [0]-[1] and [2]-[3] cross), "
                   "got a self-intersecting polygon"]  # fmt: skip
    turn = tmp_path / "turn.toml"
    turn.write_text(SMALL + '\n[space]\ncircle = 30\nmotion = "turnaround"\n')
    assert main(["run", str(turn), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("coilpath: error: space.motion") and "trajectory" in err[0]
    assert not (tmp_path / "out").exists()
