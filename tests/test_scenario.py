"""Tests for coilpath.scenario: defaults, the shipped files, and every class of bad file."""

import json
import os
import threading
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from coilpath import budget, cli
from coilpath.cli import main
from coilpath.formation import bench_dragon
from coilpath.scenario import (
    MAX_BODIES,
    MAX_FILE_BYTES,
    FormationSpec,
    Scenario,
    ScenarioError,
    load_scenario,
    parse_scenario,
)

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


def test_unreadable_file(tmp_path):
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path / "missing.toml")
    bad = tmp_path / "bin.toml"
    bad.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(ScenarioError, match="UTF-8"):
        load_scenario(bad)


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


def test_an_integer_for_a_float_field_is_fine():
    s = parse_scenario("[path]\npitch = 1\nstart_turns = 20\n[studies.trajectory]\nt_start = -5\nt_end = 5")
    assert type(s.path.pitch) is float and s.path.pitch == 1.0
    assert type(s.studies.trajectory.t_start) is float and s.path.start_turns == 20.0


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


def test_unknown_keys_list_the_allowed_ones():
    with pytest.raises(ScenarioError) as e:
        parse_scenario("[path]\npich = 0.5\n[limits]\nspeed = 2", "bad.toml")
    assert e.value.problems == [
        "bad.toml: path.pich: unknown key: allowed pitch, start_turns, clockwise",
        "bad.toml: limits.speed: unknown key: allowed speed_limit",
    ]


def test_many_problems_are_listed_up_to_a_cap():
    text = "".join(f"k{i} = 1\n" for i in range(200))
    with pytest.raises(ScenarioError) as e:
        parse_scenario(text, "bad.toml")
    problems = e.value.problems
    assert len(problems) == 51
    assert problems[0].startswith("bad.toml: k0: unknown key")
    assert problems[-1] == "bad.toml: … and 150 more problems not listed"


@pytest.mark.parametrize("name", ["../elsewhere", "a/b", "a\\b", "tab\there", "x" * 101, ""])
def test_names_that_cannot_name_a_folder_are_refused(name):
    with pytest.raises(ScenarioError, match=r"bad\.toml: name: "):
        parse_scenario(f"name = {json.dumps(name)}", "bad.toml")


# ---------------------------------------------------------------------------------------------
# Reading files: size cap, devices, empty, truncated, not UTF-8, nesting.

DEEP = 600


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("a = " + "[" * DEEP + "]" * DEEP, "nested more than 32 levels deep (arrays or inline tables) at line 1"),
        ("a = " + "{b = " * DEEP + "1" + "}" * DEEP, "nested more than 32 levels deep (arrays or inline tables)"),
        ("[path]\npitch = [" + "[" * DEEP + "]" * DEEP + "]", "nested more than 32 levels deep"),
        ("name = 'x'\n" + "a" + ".a" * DEEP + " = 1", "a dotted key with more than 32 parts at line 2"),
        ("[" + "a." * DEEP + "a]", "a dotted key with more than 32 parts at line 1"),
        ("[[" + "a." * DEEP + "a]]", "a dotted key with more than 32 parts"),
        ("a = [" * 100_000, "nested more than 32 levels deep"),
    ],
    ids=["arrays", "inline-tables", "array-in-a-field", "dotted-key", "table-header", "array-of-tables", "unclosed"],
)
def test_deep_nesting_is_one_problem_not_a_recursion_error(text, needle):
    t0 = time.perf_counter()
    with pytest.raises(ScenarioError) as e:
        parse_scenario(text, "deep.toml")
    assert time.perf_counter() - t0 < 1.0
    assert e.value.problems == [f"deep.toml: {needle}"] or e.value.problems[0].startswith(f"deep.toml: {needle}")
    assert len(e.value.problems) == 1


def test_brackets_and_dots_inside_strings_and_comments_are_not_nesting():
    deep = "[{" * 20 + "." * 40  # 40 levels, 40 dots: over both limits, 80 characters (a valid name)
    text = (
        f'description = "{deep} \\" {deep}"\n'
        f"name = '{deep}'\n"
        f"# {deep}\n"
        f"[path] # {deep}\npitch = 0.5 # {deep}\n"
        f'[sweep]\ngrid."turn.radius" = [4.5, 5.0, 5.5]  # {deep}\n'
    )
    s = parse_scenario(text)
    assert s.name == deep and s.path.pitch == 0.5
    assert parse_scenario(f"description = '''\n{deep}\n'''").description == deep + "\n"
    assert parse_scenario(f'description = """\n{deep} "" \\"""\n"""').description == deep + ' "" """\n'


def test_nesting_the_scenario_needs_is_fine():
    s = parse_scenario(
        "[sweep]\ngrid.'turn.radius' = {start = 4, stop = 5, num = 3}\n"
        "[formation]\nbodies = [{count = 1, length = 1, width = 0.5, hole = 0.1}]"
    )
    assert s.sweep.axes() == {"turn.radius": [4.0, 4.5, 5.0]}


@pytest.mark.skipif(not Path("/dev/zero").exists(), reason="no /dev/zero on this platform")
def test_dev_zero_is_refused_at_once():
    t0 = time.perf_counter()
    with pytest.raises(ScenarioError) as e:
        load_scenario("/dev/zero")
    assert time.perf_counter() - t0 < 1.0
    assert e.value.problems == ["/dev/zero: larger than 1 MiB: not a scenario file"]


def test_a_file_over_the_size_cap_is_refused(tmp_path):
    big = tmp_path / "big.toml"
    big.write_text("# " + "x" * MAX_FILE_BYTES + "\n", encoding="utf-8")
    with pytest.raises(ScenarioError) as e:
        load_scenario(big)
    assert e.value.problems == [f"{big}: larger than 1 MiB ({MAX_FILE_BYTES + 3:,} bytes): not a scenario file"]
    # Just under the cap: read and parsed (a comment: the default scenario).
    big.write_text("#" + "x" * (MAX_FILE_BYTES - 2) + "\n", encoding="utf-8")
    assert load_scenario(big) == Scenario()


@pytest.mark.parametrize("content", [b"", b"\n", b"  \n\t\n"])
def test_an_empty_file_is_reported_as_empty(tmp_path, content):
    f = tmp_path / "empty.toml"
    f.write_bytes(content)
    with pytest.raises(ScenarioError) as e:
        load_scenario(f)
    assert e.value.problems == [
        f'{f}: the file is empty: write at least name = "..." (or give no file for the default scenario)'
    ]


def test_a_file_with_only_a_name_is_the_default_scenario(tmp_path):
    f = tmp_path / "named.toml"
    f.write_text('name = "default"\n', encoding="utf-8")
    assert load_scenario(f) == Scenario()


@pytest.mark.parametrize(
    ("text", "line", "what"),
    [
        ("a = [1,", 1, "Invalid value"),
        ('[path]\npitch = 0.5\nname = "abc', 3, "Unterminated string"),
        ("[path]\npitch = 0.5\n[formation]\nbodies = [\n  {count = 1, length = 1, width = 1, hole = 0},\n", 5, ""),
        ("[studies.trajectory]\ndt = ", 2, "Invalid value"),
        ("[path]\npitch = 0.5\n[stu", 3, ""),
    ],
)
def test_a_truncated_file_says_so_with_the_line(tmp_path, text, line, what):
    f = tmp_path / "cut.toml"
    f.write_text(text, encoding="utf-8")
    with pytest.raises(ScenarioError) as e:
        load_scenario(f)
    (problem,) = e.value.problems
    assert problem.startswith(f"{f}: TOML syntax error at the end of the file (line {line}), truncated?: ")
    assert what in problem


def test_invalid_utf8_names_the_byte_offset_and_line(tmp_path):
    f = tmp_path / "latin1.toml"
    f.write_bytes('name = "ok"\n# café\n'.encode() + "# naïve\n".encode("latin-1"))
    with pytest.raises(ScenarioError) as e:
        load_scenario(f)
    offset = len('name = "ok"\n# café\n# na'.encode())
    assert e.value.problems == [f"{f}: not UTF-8 text: byte 0xef at offset {offset} (line 3) cannot be decoded"]


def test_a_utf8_byte_order_mark_is_accepted(tmp_path):
    f = tmp_path / "bom.toml"
    f.write_bytes(b'\xef\xbb\xbfname = "bom"\n')
    assert load_scenario(f).name == "bom"


def test_folders_missing_files_and_overlong_names(tmp_path):
    with pytest.raises(ScenarioError) as e:
        load_scenario(tmp_path)
    assert e.value.problems == [f"{tmp_path}: is a folder, not a scenario file"]
    with pytest.raises(ScenarioError) as e:
        load_scenario(tmp_path / "missing.toml")
    assert e.value.problems == [
        f"{tmp_path / 'missing.toml'}: cannot read the scenario file: No such file or directory"
    ]
    long = tmp_path / ("x" * 5000 + ".toml")
    with pytest.raises(ScenarioError) as e:
        load_scenario(long)
    (problem,) = e.value.problems
    assert "cannot read the scenario file: File name too long" in problem and len(problem) < 300
    with pytest.raises(ScenarioError, match="cannot read the scenario file"):
        load_scenario("bad\0name.toml")


def test_a_pipe_is_read_like_a_file(tmp_path):
    if not hasattr(os, "mkfifo"):
        pytest.skip("no named pipes on this platform")
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    # A daemon: should the reader never open the pipe, the blocked writer must not keep pytest alive.
    writer = threading.Thread(target=lambda: fifo.write_text('name = "piped"\n', encoding="utf-8"), daemon=True)
    writer.start()
    try:
        assert load_scenario(fifo).name == "piped"
    finally:
        writer.join(timeout=5)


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


# ---------------------------------------------------------------------------------------------
# The CLI: `coilpath validate` prints exactly one line and exits 2 for each single problem.


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        (b"[path]\npitch = true\n", "path.pitch: expected a finite number > 0, got true"),
        (b'[path]\npitch = "0.55"\n', "path.pitch: expected a finite number > 0"),
        (b'[path]\nclockwise = "yes"\n', "path.clockwise: expected true or false"),
        (b"[formation]\nbodies = [{count = true, length = 1, width = 1, hole = 0}]\n", "count: expected an integer"),
        (b"[path]\npitch = nan\n", "path.pitch: expected a finite number > 0, got nan"),
        (b"[studies.trajectory]\ndt = inf\n", "studies.trajectory.dt: expected a finite number > 0, got inf"),
        (b"a = " + b"[" * DEEP + b"]" * DEEP, "nested more than 32 levels deep"),
        (b"a = " + b"{b = " * DEEP + b"1" + b"}" * DEEP, "nested more than 32 levels deep"),
        (b"[" + b"a." * DEEP + b"a]", "a dotted key with more than 32 parts"),
        (b"", "the file is empty"),
        (b"[path]\npitch = 0.5\nname = 'abc", "truncated?"),
        (b"name = '\xff'", "not UTF-8 text: byte 0xff at offset 8 (line 1)"),
        (_runs(11).encode(), "formation.bodies: 11,000,000 bodies in all; allowed at most 10,000,000"),
        (b"[pathh]\npitch = 1", "pathh: unknown key"),
        (b"a = " + b"1" * 5000, "cannot read a value: an integer with too many digits"),
    ],
    ids=[
        "bool-number",
        "string-number",
        "string-bool",
        "bool-count",
        "nan",
        "inf",
        "deep-arrays",
        "deep-tables",
        "deep-key",
        "empty",
        "truncated",
        "not-utf8",
        "huge-body-count",
        "unknown-key",
        "huge-integer",
    ],
)
def test_cli_validate_one_line_exit_2(tmp_path, capsys, content, needle):
    f = tmp_path / "bad.toml"
    f.write_bytes(content)
    assert main(["validate", str(f)]) == 2
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith(f"{f}: ") and needle in lines[0]
    assert captured.out == ""


@pytest.mark.parametrize("which", ["folder", "missing", "dev-zero", "empty-arg"])
def test_cli_validate_paths_that_are_not_scenario_files(tmp_path, capsys, monkeypatch, which):
    monkeypatch.chdir(tmp_path)
    if which == "dev-zero" and not Path("/dev/zero").exists():
        pytest.skip("no /dev/zero on this platform")
    arg = {"folder": str(tmp_path), "missing": "missing.toml", "dev-zero": "/dev/zero", "empty-arg": ""}[which]
    assert main(["validate", arg]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1
    assert ("is a folder" in lines[0]) if which in ("folder", "empty-arg") else True
    assert ("No such file" in lines[0]) if which == "missing" else True
    assert ("larger than 1 MiB" in lines[0]) if which == "dev-zero" else True


def test_cli_validate_counts_bodies_without_building_anything_big(tmp_path, capsys):
    import tracemalloc

    # Ten million bodies and no study: validate checks the formation from its runs.
    text = _runs(10) + "\n" + "".join(f"[studies.{s}]\nenabled = false\n" for s in _ALL_STUDIES)
    f = tmp_path / "ten_million.toml"
    f.write_text(text, encoding="utf-8")
    t0 = time.perf_counter()
    assert main(["validate", str(f)]) == 0
    assert time.perf_counter() - t0 < 2.0
    assert "10000000 bodies" in capsys.readouterr().out
    tracemalloc.start()  # (slows Python down: timed above, measured here)
    try:
        assert main(["validate", str(f)]) == 0
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 64 * 2**20  # no per-body objects or arrays (10⁷ bodies would be hundreds of MiB)
    capsys.readouterr()
    # With the default studies, the pre-flight refuses the same formation by its cost, naming it.
    f.write_text(_runs(10), encoding="utf-8")
    assert main(["validate", str(f)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "formation.bodies" in err[0] and "budget" in err[0]


_ALL_STUDIES = ("trajectory", "first_contact", "min_pitch", "turnaround", "max_speed", "collision_probability")


@pytest.mark.parametrize(
    ("exc", "needle"),
    [
        (RecursionError("maximum recursion depth exceeded"), "the input is nested too deeply to process"),
        (MemoryError(), "out of memory"),
        (OverflowError("int too large to convert to float"), "a number in the input is too large"),
    ],
)
def test_cli_turns_escaped_resource_errors_into_one_line(capsys, monkeypatch, exc, needle):
    def boom(path):
        raise exc

    monkeypatch.setattr("coilpath.scenario.load_scenario", boom)
    assert main(["validate", "x.toml"]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"coilpath: error: {needle}")


def test_cli_shows_a_python_warning_as_one_line(capsys, monkeypatch):
    def warns(path):
        np.float64(1.0) / np.float64(0.0)  # numpy: RuntimeWarning "divide by zero"
        return Scenario()

    monkeypatch.setattr("coilpath.scenario.load_scenario", warns)
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        assert main(["validate", "x.toml"]) == 0
        lines = capsys.readouterr().err.splitlines()
        assert lines == ["coilpath: warning: divide by zero encountered in scalar divide (RuntimeWarning)"]
        # The display is restored afterwards: a warning outside the CLI is shown as Python shows it.
        assert warnings.showwarning is not cli._show_warning


def test_long_keys_and_odd_file_names_stay_one_short_line(tmp_path):
    with pytest.raises(ScenarioError) as e:
        parse_scenario(f'"{"k" * 5000}" = 1\n[sweep]\ngrid."{"x" * 5000}" = [1]', "bad.toml")
    assert len(e.value.problems) == 2 and all(len(p) < 250 for p in e.value.problems)
    assert any(p.startswith('bad.toml: "' + "k" * 40 + "…" + "k" * 10 + '": unknown key') for p in e.value.problems)
    assert any(p.startswith("bad.toml: sweep: unknown parameter 'xxx") for p in e.value.problems)
    with pytest.raises(ScenarioError) as e:
        load_scenario(tmp_path / "two\nlines.toml")
    (problem,) = e.value.problems
    assert "\n" not in problem and "two\\x0alines.toml: cannot read the scenario file" in problem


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
