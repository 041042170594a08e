"""Tests for coilpath.scenario.messages: one line per problem, naming the field and what it allows."""

import pytest

from coilpath.scenario import ScenarioError, parse_scenario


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
        ("[motion]\nlead_speed = 0", ["motion.lead_speed", "greater than 0"]),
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
        parse_scenario("[path]\npitch = -1\nfoo = 1\n[motion]\nlead_speed = -2\n", "x.toml")
    assert len(e.value.problems) == 3
    assert "and 2 more problems" in str(e.value)


# ---------------------------------------------------------------------------------------------
# Strict types: no bool or string coercion, finite numbers only, messages with the allowed range.


@pytest.mark.parametrize(
    ("text", "needles"),
    [
        ("[path]\npitch = true", ["path.pitch: expected a finite number > 0, got true (a boolean)"]),
        ('[path]\npitch = "0.55"', ['path.pitch: expected a finite number > 0, got "0.55" (a string)']),
        ('[path]\nclockwise = "yes"', ['path.clockwise: expected true or false, got "yes" (a string)']),
        ("[path]\nclockwise = 1", ["path.clockwise: expected true or false, got 1 (an integer)"]),
        (
            "[formation]\nbodies = [{count = true, length = 1, width = 1, hole = 0}]",
            ["formation.bodies[0].count: expected an integer from 1 to 1000000, got true (a boolean)"],
        ),
        (
            "[formation]\nbodies = [{count = 2.0, length = 1, width = 1, hole = 0}]",
            ["formation.bodies[0].count: expected an integer from 1 to 1000000, got 2.0 (a float)"],
        ),
        ("[uncertainty]\nsamples = 1e5", ["uncertainty.samples: expected an integer from 100 to 10000000"]),
        ("[uncertainty]\nprobability_bound = false", ["uncertainty.probability_bound: expected a number > 0 and < 1"]),
        ("[studies.trajectory]\nenabled = 0", ["studies.trajectory.enabled: expected true or false"]),
        ("[turn]\nentry_radius = true", ["turn.entry_radius: expected a finite number > 0, got true"]),
        ("[path]\npitch = 1979-05-27", ["path.pitch: expected a finite number > 0, got 1979-05-27 (a date or time)"]),
        ("path = 5", ["path: expected a table, got 5 (an integer)"]),
        ("name = 5", ["name: expected a string, got 5 (an integer)"]),
        ("[outputs]\nfigure_formats = 'png'", ["outputs.figure_formats: expected a list"]),
        ("[outputs]\nworkbooks = 1", ["outputs.workbooks: Input should be 'auto', 'always' or 'never', got 1"]),
        (
            "[sweep]\ngrid.'path.pitch' = [0.5, true]",
            ['sweep.grid."path.pitch"[1]: expected a finite number, got true'],
        ),
        ("[sweep]\ngrid.'path.pitch' = 'x'", ['sweep.grid."path.pitch": expected a list of numbers or a table']),
        (
            "[formation]\nbodies = [{length = 1}]",
            [
                "formation.bodies[0].width: missing: required, a finite number > 0",
                "formation.bodies[0].hole: missing: required, a finite number >= 0",
            ],
        ),
    ],
)
def test_strict_types_name_the_field_and_what_is_allowed(text, needles):
    with pytest.raises(ScenarioError) as e:
        parse_scenario(text, "bad.toml")
    assert len(e.value.problems) == len(needles)
    for problem, needle in zip(e.value.problems, needles, strict=True):
        assert problem.startswith("bad.toml: ")
        assert needle in problem


@pytest.mark.parametrize("value", ["nan", "+nan", "-nan", "inf", "+inf", "-inf", "1e400"])
@pytest.mark.parametrize(
    ("table", "key", "field"),
    [
        ("path", "pitch", "path.pitch"),
        ("studies.trajectory", "t_start", "studies.trajectory.t_start"),
        ("studies.turnaround", "t_end", "studies.turnaround.t_end"),
        ("uncertainty", "probability_bound", "uncertainty.probability_bound"),
        ("budget", "max_seconds", "budget.max_seconds"),
        ("sweep", "grid.'turn.radius' = [4.5, VALUE]\n#", 'sweep.grid."turn.radius"[1]'),
        ("sweep", "grid.'turn.radius' = {start = VALUE, stop = 1, num = 2}\n#", 'sweep.grid."turn.radius".start'),
    ],
)
def test_nan_and_inf_are_refused_everywhere(table, key, field, value):
    line = key.replace("VALUE", value) if "VALUE" in key else f"{key} = {value}"
    with pytest.raises(ScenarioError) as e:
        parse_scenario(f"[{table}]\n{line}", "bad.toml")
    assert any(p.startswith(f"bad.toml: {field}: ") for p in e.value.problems), e.value.problems


def test_unknown_keys_list_the_allowed_ones():
    with pytest.raises(ScenarioError) as e:
        parse_scenario("[path]\npich = 0.5\n[limits]\nspeed = 2", "bad.toml")
    assert e.value.problems == [
        "bad.toml: path.pich: unknown key: allowed pitch, start_turns, clockwise",
        (
            "bad.toml: limits.speed: unknown key: allowed speed_limit, max_accel, max_lateral_accel, max_yaw_rate, "
            "min_turn_radius"
        ),
    ]


def test_many_problems_are_listed_up_to_a_cap():
    text = "".join(f"k{i} = 1\n" for i in range(200))
    with pytest.raises(ScenarioError) as e:
        parse_scenario(text, "bad.toml")
    problems = e.value.problems
    assert len(problems) == 51
    assert problems[0].startswith("bad.toml: k0: unknown key")
    assert problems[-1] == "bad.toml: … and 150 more problems not listed"


@pytest.mark.parametrize(
    ("line", "needle"),
    [
        ("max_memory_gib = 0", "budget.max_memory_gib: Input should be greater than 0"),
        ("max_memory_gib = -1", "budget.max_memory_gib: Input should be greater than 0"),
        ("max_memory_gib = 1e300", "budget.max_memory_gib: Input should be less than or equal to 1048576"),
        ("max_memory_gib = nan", "budget.max_memory_gib: expected a finite number > 0 and <= 1048576, got nan"),
        ("max_memory_gib = true", "budget.max_memory_gib: expected a finite number > 0 and <= 1048576, got true"),
        ("max_seconds = 0", "budget.max_seconds: Input should be greater than 0"),
        ("max_seconds = '60'", 'budget.max_seconds: expected a finite number > 0, got "60" (a string)'),
        ("max_bytes = 1", "budget.max_bytes: unknown key: allowed max_memory_gib, max_seconds"),
    ],
)
def test_bad_budget_values(line, needle):
    with pytest.raises(ScenarioError) as e:
        parse_scenario(f"[budget]\n{line}", "bad.toml")
    (problem,) = e.value.problems
    assert problem.startswith(f"bad.toml: {needle}")


def test_long_keys_stay_one_short_line():
    with pytest.raises(ScenarioError) as e:
        parse_scenario(f'"{"k" * 5000}" = 1\n[sweep]\ngrid."{"x" * 5000}" = [1]', "bad.toml")
    assert len(e.value.problems) == 2 and all(len(p) < 250 for p in e.value.problems)
    assert any(p.startswith('bad.toml: "' + "k" * 40 + "…" + "k" * 10 + '": unknown key') for p in e.value.problems)
    assert any(p.startswith("bad.toml: sweep: unknown parameter 'xxx") for p in e.value.problems)
