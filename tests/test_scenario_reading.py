"""Tests for coilpath.scenario.reading: the size cap, devices, empty, truncated and non-UTF-8 files, nesting."""

import os
import threading
import time
from pathlib import Path

import pytest

from coilpath.scenario import MAX_FILE_BYTES, Scenario, ScenarioError, load_scenario, parse_scenario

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
    (problem,) = e.value.problems
    assert problem.startswith(f"deep.toml: {needle}")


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
    f.write_bytes(b"\xff\xfe\x00")  # a UTF-16 byte-order mark
    with pytest.raises(ScenarioError) as e:
        load_scenario(f)
    assert e.value.problems == [f"{f}: not UTF-8 text: byte 0xff at offset 0 (line 1) cannot be decoded"]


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
    # A control character in the name is escaped: the problem stays one line.
    with pytest.raises(ScenarioError) as e:
        load_scenario(tmp_path / "two\nlines.toml")
    (problem,) = e.value.problems
    assert "\n" not in problem and "two\\x0alines.toml: cannot read the scenario file" in problem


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
