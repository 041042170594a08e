"""Tests for coilpath.scenario.model: the defaults, the shipped files, the sections and their limits."""

import json
import time
from pathlib import Path

import numpy as np
import pytest

from coilpath import budget
from coilpath.formation import bench_dragon
from coilpath.scenario import MAX_BODIES, FormationSpec, Scenario, ScenarioError, load_scenario, parse_scenario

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


def test_an_integer_for_a_float_field_is_fine():
    s = parse_scenario("[path]\npitch = 1\nstart_turns = 20\n[studies.trajectory]\nt_start = -5\nt_end = 5")
    assert type(s.path.pitch) is float and s.path.pitch == 1.0
    assert type(s.studies.trajectory.t_start) is float and s.path.start_turns == 20.0


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("[studies.turnaround]\nt_start = -1e308\nt_end = 1e308", "studies.turnaround: the window t_end - t_start"),
        ("[sweep]\ngrid.'path.pitch' = {start = -1e308, stop = 1e308, num = 3}", "overflows a float"),
    ],
)
def test_spans_that_overflow_a_float_are_refused(text, needle):
    with pytest.raises(ScenarioError, match="overflows a float") as e:
        parse_scenario(text, "bad.toml")
    assert needle in e.value.problems[0]


@pytest.mark.parametrize("name", ["../elsewhere", "a/b", "a\\b", "tab\there", "x" * 101, ""])
def test_names_that_cannot_name_a_folder_are_refused(name):
    with pytest.raises(ScenarioError, match=r"bad\.toml: name: "):
        parse_scenario(f"name = {json.dumps(name)}", "bad.toml")


# ---------------------------------------------------------------------------------------------
# Sizes without building: bodies, sweep points; the [budget] table.


def _runs(n_runs: int, count: int = 1_000_000) -> str:
    run = f"{{count = {count}, length = 2.2, width = 0.3, hole = 0.275}}"
    return "[formation]\nbodies = [" + ", ".join([run] * n_runs) + "]"


def test_a_huge_formation_is_refused_without_building_it(monkeypatch):
    def no_building(*args, **kwargs):
        raise AssertionError("a body was built")

    monkeypatch.setattr(FormationSpec, "build", no_building)
    t0 = time.perf_counter()
    with pytest.raises(ScenarioError) as e:
        parse_scenario(_runs(11), "big.toml")
    assert time.perf_counter() - t0 < 1.0
    assert e.value.problems == ["big.toml: formation.bodies: 11,000,000 bodies in all; allowed at most 10,000,000"]
    # At the cap: valid, counted from the runs, still nothing built.
    t0 = time.perf_counter()
    s = parse_scenario(_runs(10))
    assert s.formation.n_bodies == MAX_BODIES == 10_000_000
    assert not s.is_contest_geometry()
    assert time.perf_counter() - t0 < 1.0


def test_n_bodies_and_runs_match_the_built_formation():
    s = parse_scenario(
        "[formation]\nbodies = [{count = 1, length = 3.41, width = 0.30, hole = 0.275},"
        " {count = 200, length = 2.20, width = 0.30, hole = 0.275},"
        " {count = 22, length = 2.2, width = 0.3, hole = 0.275}]"
    )
    assert s.formation.n_bodies == s.build_formation().n_bodies == 223
    assert s.formation.runs() == ((1, 3.41, 0.3, 0.275), (222, 2.2, 0.3, 0.275)) == Scenario().formation.runs()
    assert s.is_contest_geometry() and s.build_formation() == bench_dragon()
    assert Scenario().formation.n_bodies == 223


def test_a_sweep_grid_is_counted_and_capped():
    s = parse_scenario("[sweep]\ngrid.'turn.pitch' = {start = 1, stop = 2, num = 1000}\ngrid.'turn.radius' = [4, 5]")
    assert s.sweep.n_points == 2000
    with pytest.raises(ScenarioError) as e:
        parse_scenario(
            "[sweep]\ngrid.'turn.pitch' = {start = 1, stop = 2, num = 100000}\n"
            "grid.'turn.radius' = {start = 4, stop = 5, num = 11}",
            "big.toml",
        )
    assert e.value.problems == ["big.toml: sweep.grid: the grid has 1,100,000 points; allowed at most 1,000,000"]


def test_budget_table_gives_the_limits():
    assert Scenario().budget_limits() == {"max_bytes": None, "max_seconds": None}
    s = parse_scenario("[budget]\nmax_memory_gib = 2\nmax_seconds = 60")
    assert s.budget_limits() == {"max_bytes": 2.0 * 2**30, "max_seconds": 60.0}
    with budget.limit(**s.budget_limits()) as b:
        assert b.max_bytes == 2**31 and b.max_seconds == 60.0
    default = budget.current()
    with budget.limit(**parse_scenario("[budget]\nmax_seconds = 10").budget_limits()) as b:
        assert b.max_bytes == default.max_bytes and b.max_seconds == 10.0


def test_with_values_takes_integral_floats_for_integers_and_numpy_scalars():
    s = Scenario()
    t = s.with_values({"uncertainty.samples": 1000.0, "turn.radius": np.float64(5.0), "path.pitch": np.int64(1)})
    assert t.uncertainty.samples == 1000 and type(t.uncertainty.samples) is int
    assert t.turn.radius == 5.0 and t.path.pitch == 1.0
    with pytest.raises(ScenarioError, match=r"uncertainty\.samples: expected an integer"):
        s.with_values({"uncertainty.samples": 1000.5})
    with pytest.raises(ScenarioError, match=r"path\.pitch: expected a finite number > 0, got true"):
        s.with_values({"path.pitch": True})
    for name in ("path.nope", "turn.entry_radius.x", "formation.bodies", "path.clockwise"):
        with pytest.raises(ScenarioError, match="unknown parameter"):
            s.with_values({name: 1.0})


def test_build_takes_the_runs_as_they_are():
    t0 = time.perf_counter()
    f = parse_scenario(_runs(10)).build_formation()
    assert time.perf_counter() - t0 < 1.0  # one run of 10 M bodies, not 10 M objects
    assert f.n_bodies == 10_000_000 and f.runs == ((10_000_000, 2.2, 0.3, 0.275),)
    uav = load_scenario(SCENARIOS / "uav40.toml")
    assert uav.build_formation().runs == uav.formation.runs() == ((1, 1.2, 0.25, 0.1), (39, 0.9, 0.25, 0.1))


def test_the_old_name_head_speed_is_read_with_a_warning():
    with pytest.warns(FutureWarning, match="motion.head_speed is the old name of motion.lead_speed"):
        sc = parse_scenario("[motion]\nhead_speed = 1.5\n")
    assert sc.motion.lead_speed == 1.5
    with pytest.raises(ScenarioError, match="give lead_speed only"):
        parse_scenario("[motion]\nhead_speed = 1.5\nlead_speed = 1.0\n")
    with pytest.warns(FutureWarning):
        sw = parse_scenario('[sweep]\ngrid."motion.head_speed" = [1.0, 1.2]\n')
    assert sw.sweep.axes() == {"motion.lead_speed": [1.0, 1.2]}


# ---------------------------------------------------------------------------
# The default scenario without validation, and switches turned off without validation
# ---------------------------------------------------------------------------


def _sections(model) -> list:
    """Every section (model instance) of a scenario, with its dotted prefix: the root first."""
    from pydantic import BaseModel

    out, stack = [], [("", model)]
    while stack:
        prefix, m = stack.pop()
        out.append((prefix, m))
        for name in type(m).model_fields:
            v = getattr(m, name)
            if isinstance(v, BaseModel):
                stack.append((f"{prefix}{name}.", v))
    return out


def _switches(sc) -> list[str]:
    """Every boolean field of the sections ``sc`` has, dotted."""
    return [f"{p}{k}" for p, m in _sections(sc) for k in type(m).model_fields if isinstance(getattr(m, k), bool)]


def test_the_default_scenario_is_the_validated_one_section_by_section():
    from coilpath.scenario import default_scenario

    built, validated = default_scenario(), Scenario()
    assert built == validated
    assert built.model_dump() == validated.model_dump()
    pairs = list(zip(_sections(built), _sections(validated), strict=True))
    assert len(pairs) >= 15  # every section, nested ones included
    for (pa, a), (pb, b) in pairs:
        assert pa == pb and type(a) is type(b) and a == b, pa
        assert {k: type(v) for k, v in a.__dict__.items()} == {k: type(v) for k, v in b.__dict__.items()}, pa
    assert Scenario.model_validate(built.model_dump()) == built  # and it validates


@pytest.mark.parametrize("path", [None, *sorted(SCENARIOS.glob("*.toml"))], ids=lambda p: getattr(p, "name", "default"))
def test_turning_any_switch_off_needs_no_validation(path):
    sc = load_scenario(path)
    switches = _switches(sc)
    assert {"outputs.figures", "studies.min_pitch.enabled", "path.clockwise"} <= set(switches)
    for name in switches:
        # with_overrides validates the result: a switch off keeps every scenario valid, the copy is the same.
        validated = sc.with_overrides({name: False})
        fast = sc.with_switches_off([name])
        assert fast == validated and fast.model_dump() == validated.model_dump(), name


def test_all_switches_off_at_once_equal_the_validated_copy():
    sc = load_scenario(SCENARIOS / "square_route.toml")
    names = _switches(sc)
    assert sc.with_switches_off(names) == sc.with_overrides(dict.fromkeys(names, False))


@pytest.mark.parametrize("name", ["path.pitch", "studies.min_pitch", "path.nope", "space.outer", "", 3])
def test_only_boolean_fields_can_be_switched_off(name):
    with pytest.raises(ScenarioError, match="not a boolean field"):
        Scenario().with_switches_off([name])
