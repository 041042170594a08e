"""Tests for coilpath.runner: scenario fields become study arguments, and errors name those fields."""

import inspect

import pytest

from coilpath import studies
from coilpath.budget import BudgetError, Cost, limit
from coilpath.errors import InputError, PlacementError
from coilpath.runner import STUDY_FIELDS, in_scenario_terms, run_study, scenario_field, study_arguments
from coilpath.scenario import Scenario
from coilpath.turn.design import DesignConstraints, design_turnaround

STUDY_FUNCTIONS = {
    "trajectory": studies.trajectory,
    "first_contact": studies.first_contact,
    "min_pitch": studies.min_pitch,
    "turnaround": studies.turnaround_geometry,
    "turn_motion": studies.turn_motion,
    "max_speed": studies.max_lead_speed,
    "entry_radius": studies.entry_radius_study,
    "collision_probability": studies.collision_probability_peak,
    "design": design_turnaround,
    "speed_profile": studies.speed_profile,
    "agility": studies.agility,
    "route_contact": studies.route_contact,
    "route_max_speed": studies.route_max_speed,
}


TURN_PARAMS = set(inspect.signature(studies.turnaround_geometry).parameters)
CONSTRAINT_PARAMS = set(inspect.signature(DesignConstraints).parameters)


@pytest.mark.parametrize("name", sorted(STUDY_FIELDS))
def test_every_mapped_parameter_is_a_parameter_of_the_study(name):
    params = set(inspect.signature(STUDY_FUNCTIONS[name]).parameters)
    mapped = set(STUDY_FIELDS[name])
    if "constraints" in params:  # the designer: its constraints are one argument too, the GA's settings its own
        rest = mapped - TURN_PARAMS - CONSTRAINT_PARAMS
        assert mapped & CONSTRAINT_PARAMS and rest <= params
        assert set(study_arguments(Scenario(), name)) == {"turn", "constraints"} | rest
    elif "turn" in params:  # the turn's fields build the one ``turn`` argument
        assert mapped & TURN_PARAMS and mapped - TURN_PARAMS <= params
        assert set(study_arguments(Scenario(), name)) == (mapped - TURN_PARAMS) | {"turn"}
    else:
        assert mapped <= params
        assert set(study_arguments(Scenario(), name)) == mapped


def test_the_turn_studies_get_the_scenarios_s_curve():
    sc = Scenario().with_values({"turn.pitch": 1.5, "turn.radius": 4.2, "turn.arc_ratio": 1.5})
    for name in ("turn_motion", "max_speed", "entry_radius", "design"):
        turn = study_arguments(sc, name)["turn"]
        assert (turn.pitch, turn.turn_radius, turn.ratio) == (1.5, 4.2, 1.5)
        assert turn.length == pytest.approx(studies.turnaround_geometry(1.5, 4.2, 1.5).length, rel=1e-15)


def test_a_turn_the_formation_cannot_follow_names_the_turn_field():
    sc = Scenario().with_values({"turn.radius": 2.0})
    with pytest.raises(InputError) as e:
        run_study(sc, sc.build_formation(), "max_speed")
    assert e.value.field == "turn.radius"
    assert "must hold the longest link" in str(e.value)


def test_the_speed_profile_and_design_arguments_are_their_sections_fields():
    sc = Scenario().with_overrides(
        {"studies.speed_profile.ds": 0.25, "studies.speed_profile.method": "toppra", "design.population": 40}
    )
    sp = study_arguments(sc, "speed_profile")
    dumped = sc.studies.speed_profile.model_dump(exclude={"enabled"})
    fields = {f: p for p, f in STUDY_FIELDS["speed_profile"].items() if f.startswith("studies.speed_profile.")}
    assert fields and {f.rsplit(".", 1)[1]: sp[p] for f, p in fields.items()} == {
        k: v for k, v in dumped.items() if f"studies.speed_profile.{k}" in fields
    }
    assert sp[fields["studies.speed_profile.method"]] == "toppra"
    ga = study_arguments(sc, "design")
    design = {p: f for p, f in STUDY_FIELDS["design"].items() if f.startswith("design.")}
    assert design and {p: ga[p] for p in design} == {p: sc.design.model_dump()[f[7:]] for p, f in design.items()}


def test_arguments_come_from_the_scenario():
    sc = Scenario().with_values({"studies.trajectory.dt": 0.5, "path.start_turns": 10.0, "turn.radius": 4.0})
    kw = study_arguments(sc, "trajectory")
    assert kw["dt"] == 0.5
    assert kw["theta_lead"] == pytest.approx(20 * 3.141592653589793, rel=1e-15)
    assert study_arguments(sc, "max_speed")["turn"].turn_radius == 4.0


def test_a_study_error_names_the_scenario_field():
    sc = Scenario().with_values({"studies.trajectory.t_end": 3000.0})
    with pytest.raises(InputError) as e:
        run_study(sc, sc.build_formation(), "trajectory")
    assert e.value.field == "studies.trajectory.t_end"
    assert str(e.value).startswith("studies.trajectory.t_end = 3000.0 is out of range")


def test_translation_of_each_error_kind():
    err = in_scenario_terms(InputError("dt", "> 0 s", 0.0), "turn_motion")
    assert (err.field, err.allowed, err.value) == ("studies.turnaround.dt", "> 0 s", 0.0)
    with limit(max_bytes=10.0):
        try:
            from coilpath.budget import require

            require(Cost(bytes=100.0, what="a table", field="dt"))
        except BudgetError as b:
            budget_err = b
    moved = in_scenario_terms(budget_err, "trajectory")
    assert isinstance(moved, BudgetError) and moved.field == "studies.trajectory.dt"
    assert str(moved).startswith("studies.trajectory.dt: a table needs about 100 B")
    other = in_scenario_terms(PlacementError("no room behind the lead"), "first_contact")
    assert isinstance(other, PlacementError) and str(other) == "studies.first_contact: no room behind the lead"
    assert scenario_field("trajectory", "formation") == "formation.bodies"
    assert scenario_field("trajectory", "unknown_param") == "unknown_param"


def test_the_designer_gets_the_scenarios_constraints_and_names_their_fields():
    sc = Scenario().with_values({"limits.speed_limit": 1.5, "motion.lead_speed": 0.8})
    c = study_arguments(sc, "design")["constraints"]
    assert (c.speed_limit, c.lead_speed, c.clearance_margin) == (1.5, 0.8, 0.0)
    err = in_scenario_terms(InputError("speed_limit", "> 0 m/s", -1.0), "design")
    assert err.field == "limits.speed_limit"


def test_the_designers_settings_come_from_the_design_table():
    sc = Scenario().with_overrides({"design.population": 40, "design.objective": "speed", "design.seed": 7})
    kw = study_arguments(sc, "design")
    assert (kw["population"], kw["generations"], kw["objective"], kw["seed"]) == (40, 50, "speed", 7)
