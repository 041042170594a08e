"""Tests for coilpath.scenario: defaults, the shipped files, and every class of bad file."""

from pathlib import Path

import pytest

from coilpath.formation import bench_dragon
from coilpath.scenario import Scenario, ScenarioError, load_scenario, parse_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def test_empty_file_is_the_default_scenario():
    s = parse_scenario("")
    assert s == Scenario()
    assert s.build_formation() == bench_dragon()
    assert s.is_contest_geometry()
    assert load_scenario(None) == Scenario()


def test_shipped_default_equals_no_file():
    s = load_scenario(SCENARIOS / "default.toml")
    d = Scenario()
    # Same model in every section that affects results (name/description are labels).
    for section in ("formation", "path", "motion", "turn", "limits", "uncertainty", "studies", "outputs"):
        a, b = getattr(s, section), getattr(d, section)
        if section == "formation":
            assert a.build() == b.build()
        else:
            assert a == b, section
    assert s.is_contest_geometry()


def test_every_shipped_scenario_validates():
    files = sorted(SCENARIOS.glob("*.toml"))
    assert len(files) >= 2
    for f in files:
        load_scenario(f)


def test_body_runs_build_the_formation():
    s = parse_scenario(
        """
[formation]
bodies = [{count = 1, length = 1.2, width = 0.25, hole = 0.1}, {count = 39, length = 0.8, width = 0.25, hole = 0.1}]
"""
    )
    f = s.build_formation()
    assert f.n_bodies == 40
    assert f.links[0] == pytest.approx(1.0) and f.links[1] == pytest.approx(0.6)
    assert not s.is_contest_geometry()


@pytest.mark.parametrize(
    ("text", "needles"),
    [
        ("a = [1,", ["TOML syntax error", "line"]),
        ("[path]\npitch = 0.5\n[path]\n", ["TOML syntax error"]),
        ("[pathh]\npitch = 1", ["pathh: unknown key"]),
        ("[path]\npich = 1", ["path.pich: unknown key"]),
        ('[path]\npitch = "wide"', ["path.pitch", "number"]),
        ("[path]\npitch = -0.5", ["path.pitch", "greater than 0"]),
        ("[path]\npitch = nan", ["path.pitch"]),
        ("[motion]\nhead_speed = 0", ["motion.head_speed", "greater than 0"]),
        ("[turn]\nradius = 4\nentry_radius = 5", ["turn", "entry_radius must be in (0, radius = 4]"]),
        ("[formation]\nbodies = []", ["formation.bodies", "at least 1"]),
        ("[formation]\nbodies = [{length = 2, width = 0.3, hole = 1}]", ["formation.bodies[0]", "hole must be <"]),
        ("[formation]\nbodies = [{length = 0, width = 0.3, hole = 0}]", ["formation.bodies[0].length"]),
        ("[formation]\npreset = 'dragon'", ["formation.preset"]),
        ("[studies.trajectory]\ndt = 0", ["studies.trajectory.dt", "greater than 0"]),
        ("[studies.trajectory]\nt_start = 5\nt_end = 1", ["t_end must be >= t_start"]),
        ("[studies.min_pitch]\npitch_lo = 0.5\npitch_hi = 0.4", ["pitch_lo must be < pitch_hi"]),
        ("[uncertainty]\nsigma = -0.1", ["uncertainty.sigma", "greater than or equal to 0"]),
        ("[outputs]\nfigure_formats = ['bmp']", ["outputs.figure_formats[0]"]),
    ],
)
def test_bad_files_name_the_field(text, needles):
    with pytest.raises(ScenarioError) as e:
        parse_scenario(text, "bad.toml")
    msg = "\n".join(e.value.problems)
    assert msg.startswith("bad.toml: ")
    for n in needles:
        assert n in msg


def test_all_problems_are_reported_at_once():
    with pytest.raises(ScenarioError) as e:
        parse_scenario("[path]\npitch = -1\nfoo = 1\n[motion]\nhead_speed = -2\n", "x.toml")
    assert len(e.value.problems) == 3
    assert "and 2 more problems" in str(e.value)


def test_unreadable_file(tmp_path):
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path / "missing.toml")
    bad = tmp_path / "bin.toml"
    bad.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(ScenarioError, match="UTF-8"):
        load_scenario(bad)
