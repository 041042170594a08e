"""End-to-end tests of the coilpath command (in-process through cli.main, and one real subprocess)."""

import json
import os
import subprocess
import sys

import pytest

from coilpath.cli import main
from coilpath.output import MANIFEST, staged_output
from conftest import read_sheets


def run_cli(*args):
    return main(list(args))


def test_trajectory_command_writes_csv_and_workbook(tmp_path, capsys):
    out = tmp_path / "r"
    assert run_cli("trajectory", "--end", "2", "--out", str(out), "--quiet") == 0
    assert sorted(os.listdir(out)) == [MANIFEST, "result1.xlsx", "summary.json", "trajectory.csv"]
    first = read_sheets(out / "result1.xlsx")["位置"][0]
    assert first == (None, "0 s", "1 s", "2 s")
    assert capsys.readouterr().out == ""


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--pitch", "0"], "pitch"),
        (["--pitch", "-1"], "pitch"),
        (["--pitch", "nan"], "pitch"),
        # A flag's error names the flag and the scenario field it overrides.
        (["--step", "0"], "--step (studies.trajectory.dt)"),
        (["--speed", "0"], "--speed (motion.lead_speed)"),
        (["--theta", "0"], "--theta (path.start_turns)"),
        (["--end", "2000"], "--end (studies.trajectory.t_end)"),
        (["--step", "1e-9"], "--step (studies.trajectory.dt): placing 300,000,000,001 times"),
        (["--pitch", "abc"], "--pitch"),
        (["--bogus"], "--bogus"),
    ],
)
def test_bad_input_one_line_exit_2_nothing_written(tmp_path, capsys, args, needle):
    out = tmp_path / "r"
    with staged_output(out) as st:  # an earlier coilpath result, which the command may replace
        (st / "keep.txt").write_text("earlier result")
    assert run_cli("trajectory", "--out", str(out), *args) == 2
    cap = capsys.readouterr()
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("coilpath: error:") and needle in lines[0]
    assert "Traceback" not in cap.err and cap.out == ""
    assert sorted(os.listdir(out)) == [MANIFEST, "keep.txt"] and (out / "keep.txt").read_text() == "earlier result"
    assert sorted(os.listdir(tmp_path)) == ["r"]


def test_unwritable_output_folder(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert run_cli("run", "--out", str(f), "--quiet") == 2
    assert "cannot be written" in capsys.readouterr().err
    assert f.read_text() == "x"


def test_run_console_script_end_to_end(tmp_path):
    out = tmp_path / "results"
    with staged_output(out) as st:  # an earlier coilpath result: replaced as a whole
        (st / "stale.txt").write_text("old")
    p = subprocess.run(
        [sys.executable, "-m", "coilpath", "run", "--out", str(out), "--json"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert p.returncode == 0, p.stderr
    summary = json.loads(p.stdout)  # --json: nothing but the summary on stdout
    assert summary["trajectory"] == {"t_start_s": 0.0, "t_end_s": 300.0, "dt_s": 1.0, "handles": 224}
    files = set(os.listdir(out))
    assert {"summary.json", "trajectory.csv", "result1.xlsx"} <= files
    assert "stale.txt" not in files
    assert json.loads((out / "summary.json").read_text(encoding="utf-8")) == summary
    # Published references, to the printed digits.
    rows = read_sheets(out / "result1.xlsx")["位置"]
    assert (rows[1][301], rows[2][301]) == (4.420274, 2.320429)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["contact", "--pitch", "0"], "--pitch (path.pitch)"),
        (["contact", "--t-max", "-1"], "--t-max (studies.first_contact.t_max)"),
        (["min-pitch", "--radius", "0"], "--radius (turn.radius)"),
        (["min-pitch", "--radius", "20"], "--radius (turn.radius)"),
        (["min-pitch", "--pitch-lo", "0.5", "--pitch-hi", "0.4"], "pitch"),
        (["turnaround", "--ratio", "0"], "--ratio (turn.arc_ratio)"),
        (["turnaround", "--radius", "3"], "--radius (turn.radius)"),
        (["turnaround", "--entry-radius", "5"], "entry_radius"),
        (["max-speed", "--limit", "0"], "--limit (limits.speed_limit)"),
    ],
)
def test_study_commands_bad_input(tmp_path, monkeypatch, capsys, args, needle):
    monkeypatch.chdir(tmp_path)  # the default --out is ./results, checked before the study runs
    assert run_cli(*args, "--quiet") == 2
    cap = capsys.readouterr()
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("coilpath: error:") and needle in lines[0]
    assert "Traceback" not in cap.err
