"""End-to-end tests of the coilpath command: every command in-process through cli.main, and one real subprocess."""

import csv
import json
import os
import subprocess
import sys
import time
import tracemalloc
import warnings
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from coilpath import cli
from coilpath.cli import main
from coilpath.output import MANIFEST, staged_output
from coilpath.scenario import Scenario, load_scenario
from coilpath.studies import max_lead_speed, trajectory, turnaround_geometry
from conftest import read_sheets

ROOT = Path(__file__).resolve().parents[1]
SMALL = ROOT / "tests" / "data" / "small.toml"
UAV40 = ROOT / "scenarios" / "uav40.toml"
DEEP = 600
ALL_STUDIES = ("trajectory", "first_contact", "min_pitch", "turnaround", "max_speed", "collision_probability")


def _runs(n_runs: int, count: int = 1_000_000) -> str:
    run = f"{{count = {count}, length = 2.2, width = 0.3, hole = 0.275}}"
    return "[formation]\nbodies = [" + ", ".join([run] * n_runs) + "]"


def _one_error_line(err: str, needle: str) -> str:
    """The single line of ``err``, checked to be a coilpath error containing ``needle``."""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("coilpath: error:") and needle in lines[0], lines[0]
    assert "Traceback" not in err
    return lines[0]


# ---------------------------------------------------------------------------------------------
# coilpath run


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "x"
    assert main(["run", str(SMALL), "--out", str(out), "--quiet"]) == 0
    return out


def test_small_scenario_writes_every_file_it_asks_for(small_run):
    files = {str(p.relative_to(small_run)) for p in small_run.rglob("*") if p.is_file()}
    figs = {
        f"figures/{n}.png"
        for n in (
            *("formation", "speed_heatmap", "clearance", "pitch_margin", "turnaround", "speed_ratio"),
            # The paper's figures this run allows (no contact: no Fig. 4 or Fig. 9).
            *("paper_fig2_velocities", "paper_fig5_turning_space", "paper_fig7_turn_situations"),
        )
    }
    # No contact in this scenario, so there is no result2.xlsx / first_contact.csv.
    tables = {"summary.json", "trajectory.csv", "turnaround.csv", "result1.xlsx", "result4.xlsx", "viewer.html"}
    assert files == {MANIFEST, *tables} | figs
    for f in figs:
        with Image.open(small_run / f) as im:
            im.verify()
            assert im.size[0] > 300 and im.size[1] > 200


def test_small_scenario_summary_matches_the_studies(small_run):
    s = json.loads((small_run / "summary.json").read_text(encoding="utf-8"))
    assert list(s) == ["trajectory", "first_contact", "min_pitch", "turnaround", "max_lead_speed"]
    sc = load_scenario(SMALL)
    f = sc.build_formation()
    assert s["trajectory"] == {"t_start_s": 0.0, "t_end_s": 20.0, "dt_s": 0.5, "handles": f.n_handles}
    assert s["first_contact"] == {"time_s": None, "bodies": None, "lead_polar_angle_rad": None, "lead_xy_m": None}
    geo = turnaround_geometry(pitch=1.0, turn_radius=2.5, ratio=2.0)
    assert s["turnaround"]["length_m"] == geo.length
    assert set(s["turnaround"]) >= {"length_m", "radii_m", "entry_m", "exit_m", "join_m", "centres_m"}
    ms = max_lead_speed(f, turn=turnaround_geometry(1.0, 2.5, 2.0), speed_limit=1.5)
    assert s["max_lead_speed"] == ms.summary()
    assert set(s["min_pitch"]) == {"pitch_m", "turn_radius_m"}


def test_small_scenario_workbook_labels_and_values(small_run):
    sc = load_scenario(SMALL)
    f = sc.build_formation()
    names = f.labels()
    sheets = read_sheets(small_run / "result1.xlsx")
    pos, spd = sheets["位置"], sheets["速度"]
    assert pos[0][1:4] == ("0 s", "0.5 s", "1 s")
    assert [r[0] for r in pos[1:]] == [f"{n}{a} (m)" for n in names for a in "xy"]
    assert spd[1][0] == "龙头 (m/s)" and spd[2][0] == "第1节龙身  (m/s)" and spd[-1][0] == "龙尾（后） (m/s)"
    ref = trajectory(f, pitch=0.4, theta_lead=sc.theta_lead, t_end=20.0, dt=0.5).state
    np.testing.assert_array_equal(np.array(pos[1][1:], dtype=float), np.round(ref.xy[:, 0, 0], 6) + 0.0)
    np.testing.assert_array_equal(np.array(spd[-1][1:], dtype=float), np.round(ref.speed[:, -1], 6) + 0.0)
    turn = read_sheets(small_run / "result4.xlsx")["位置"]
    assert turn[0][1] == "-10 s" and turn[0][-1] == "10 s"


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
    ("text", "needle"),
    [
        ("[path\npitch = 1", "TOML syntax error"),
        ("[path]\npich = 1", "path.pich: unknown key"),
        ('[path]\npitch = "x"', "path.pitch"),
        ("[motion]\nlead_speed = -1", "motion.lead_speed"),
    ],
)
def test_bad_scenario_one_line_exit_2_results_untouched(tmp_path, capsys, text, needle):
    bad = tmp_path / "bad.toml"
    bad.write_text(text, encoding="utf-8")
    out = tmp_path / "results"
    out.mkdir()
    (out / "summary.json").write_text("{}")
    assert main(["run", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bad.toml" in err[0] and needle in err[0]
    assert os.listdir(out) == ["summary.json"] and (out / "summary.json").read_text() == "{}"
    assert sorted(os.listdir(tmp_path)) == ["bad.toml", "results"]


@pytest.mark.parametrize(("scenario", "under"), [(None, ""), (SMALL, "sub")], ids=["the-file", "inside-the-file"])
def test_an_output_folder_that_cannot_be_written(tmp_path, capsys, scenario, under):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    args = ["run", *([str(scenario)] if scenario else []), "--out", str(blocker / under), "--quiet"]
    assert main(args) == 2
    assert "cannot be written" in capsys.readouterr().err
    assert blocker.read_text() == "x"


# ---------------------------------------------------------------------------------------------
# The study commands: a scenario file (optional), flags as overrides of its fields, run's writer.


def test_trajectory_command_writes_csv_and_workbook(tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["trajectory", "--end", "2", "--out", str(out), "--quiet"]) == 0
    assert sorted(os.listdir(out)) == [MANIFEST, "result1.xlsx", "summary.json", "trajectory.csv"]
    first = read_sheets(out / "result1.xlsx")["位置"][0]
    assert first == (None, "0 s", "1 s", "2 s")
    assert capsys.readouterr().out == ""


def test_study_commands_print_json(tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["turnaround", "--out", str(out), "--json", "--start", "-2", "--end", "2"]) == 0
    t = json.loads(capsys.readouterr().out)["turnaround"]
    assert round(t["length_m"], 6) == 13.621245
    assert [round(v, 6) for v in t["radii_m"]] == [3.005418, 1.502709]
    assert [round(v, 6) for v in t["entry_m"]] == [-2.711856, -3.591078]
    assert sorted(os.listdir(out)) == [MANIFEST, "result4.xlsx", "summary.json", "turnaround.csv"]
    assert main(["max-speed", "--json", "--out", str(tmp_path / "m")]) == 0
    m = json.loads(capsys.readouterr().out)["max_lead_speed"]
    assert round(m["speed_mps"], 6) == 1.246266 and m["handle"] == 3
    assert main(["contact", "--out", str(out), "--json"]) == 0
    c = json.loads(capsys.readouterr().out)["first_contact"]
    assert round(c["time_s"], 6) == 412.473838 and c["bodies"] == [0, 8]
    assert [round(v, 6) for v in c["lead_xy_m"]] == [1.209931, 1.942784]
    rows = read_sheets(out / "result2.xlsx")["Sheet1"]
    assert rows[0] == (None, "横坐标x (m)", "纵坐标y (m)", "速度 (m/s)")
    assert rows[1][1:3] == (1.209931, 1.942784)


@pytest.fixture(scope="module")
def uav40_run(tmp_path_factory):
    """``coilpath run`` of uav40 with every study of the study commands, entry radius 2.8 m, no figures."""
    tmp = tmp_path_factory.mktemp("uav40")
    text = UAV40.read_text(encoding="utf-8").replace("[outputs]\n", "[outputs]\nfigures = false\n", 1)
    full = tmp / "uav40_all.toml"
    full.write_text(text + "\n[studies.entry_radius]\nenabled = true\nradii = [2.8]\n", encoding="utf-8")
    out = tmp / "all"
    assert main(["run", str(full), "--out", str(out), "--quiet"]) == 0
    return out


@pytest.mark.parametrize(
    ("args", "keys"),
    [
        (["trajectory"], ["trajectory"]),
        (["contact"], ["first_contact"]),
        (["min-pitch"], ["min_pitch"]),
        (["turnaround"], ["turnaround"]),
        (["turnaround", "--entry-radius", "2.8"], ["entry_radius_study"]),
        (["max-speed"], ["max_lead_speed"]),
    ],
    ids=["trajectory", "contact", "min-pitch", "turnaround", "turnaround-entry-radius", "max-speed"],
)
def test_study_commands_take_a_scenario_file_and_write_what_run_writes(tmp_path, capsys, uav40_run, args, keys):
    out = tmp_path / "x"
    assert main([args[0], str(UAV40), *args[1:], "--out", str(out), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)  # --json: the summary and nothing else
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert printed == summary and list(summary) == keys
    full = json.loads((uav40_run / "summary.json").read_text(encoding="utf-8"))
    assert summary == {k: full[k] for k in keys}  # the same study, with the same scenario fields
    files = sorted(p.name for p in out.iterdir())
    assert MANIFEST in files and "summary.json" in files
    for name in set(files) - {MANIFEST, "summary.json"}:  # tables: byte for byte what run wrote
        assert (out / name).read_bytes() == (uav40_run / name).read_bytes(), name
    manifest = json.loads((out / MANIFEST).read_text(encoding="utf-8"))
    assert manifest["command"] == args[0]
    assert sorted(f["path"] for f in manifest["files"]) == [f for f in files if f != MANIFEST]


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["trajectory", "--pitch", "0"], "pitch"),
        (["trajectory", "--pitch", "-1"], "pitch"),
        (["trajectory", "--pitch", "nan"], "pitch"),
        # A flag's error names the flag and the scenario field it overrides.
        (["trajectory", "--step", "0"], "--step (studies.trajectory.dt)"),
        (["trajectory", "--speed", "0"], "--speed (motion.lead_speed)"),
        (["trajectory", "--theta", "0"], "--theta (path.start_turns)"),
        (["trajectory", "--end", "2000"], "--end (studies.trajectory.t_end)"),
        (["trajectory", "--step", "1e-9"], "--step (studies.trajectory.dt): placing 300,000,000,001 times"),
        (["trajectory", "--pitch", "abc"], "--pitch"),
        (["trajectory", "--bogus"], "--bogus"),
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
def test_bad_flags_one_line_exit_2_earlier_result_kept(tmp_path, monkeypatch, capsys, args, needle):
    monkeypatch.chdir(tmp_path)  # anything written beside the output folder would show below
    out = tmp_path / "r"
    with staged_output(out) as st:  # an earlier coilpath result, which the command may replace
        (st / "keep.txt").write_text("earlier result")
    assert main([args[0], "--out", str(out), *args[1:]]) == 2
    cap = capsys.readouterr()
    _one_error_line(cap.err, needle)
    assert cap.out == ""
    assert sorted(os.listdir(out)) == [MANIFEST, "keep.txt"] and (out / "keep.txt").read_text() == "earlier result"
    assert sorted(os.listdir(tmp_path)) == ["r"]


# ---------------------------------------------------------------------------------------------
# coilpath validate: every problem of a file, one line each; exactly one line for one problem.


def test_validate_lists_every_problem(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[path]\npitch = -1\nfoo = 2\n[turn]\nradius = 0\n", encoding="utf-8")
    assert main(["validate", str(bad)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 3 and all(line.startswith(str(bad)) for line in lines)
    assert main(["validate", str(SMALL)]) == 0
    assert "ok" in capsys.readouterr().out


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
def test_validate_one_problem_one_line_exit_2(tmp_path, capsys, content, needle):
    f = tmp_path / "bad.toml"
    f.write_bytes(content)
    assert main(["validate", str(f)]) == 2
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith(f"{f}: ") and needle in lines[0]
    assert captured.out == ""


@pytest.mark.parametrize(
    ("which", "needle"),
    [
        ("folder", "is a folder"),
        ("missing", "No such file"),
        ("dev-zero", "larger than 1 MiB"),
        ("empty-arg", "is a folder"),  # "" is the current folder
    ],
)
def test_validate_paths_that_are_not_scenario_files(tmp_path, capsys, monkeypatch, which, needle):
    monkeypatch.chdir(tmp_path)
    if which == "dev-zero" and not Path("/dev/zero").exists():
        pytest.skip("no /dev/zero on this platform")
    arg = {"folder": str(tmp_path), "missing": "missing.toml", "dev-zero": "/dev/zero", "empty-arg": ""}[which]
    assert main(["validate", arg]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert needle in line


def test_validate_counts_bodies_without_building_anything_big(tmp_path, capsys):
    # Ten million bodies and no study: validate checks the formation from its runs.
    text = _runs(10) + "\n" + "".join(f"[studies.{s}]\nenabled = false\n" for s in ALL_STUDIES)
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


@pytest.mark.parametrize(
    ("exc", "needle"),
    [
        (RecursionError("maximum recursion depth exceeded"), "the input is nested too deeply to process"),
        (MemoryError(), "out of memory"),
        (OverflowError("int too large to convert to float"), "a number in the input is too large"),
    ],
)
def test_escaped_resource_errors_are_one_line(capsys, monkeypatch, exc, needle):
    def boom(path):
        raise exc

    monkeypatch.setattr("coilpath.scenario.load_scenario", boom)
    assert main(["validate", "x.toml"]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"coilpath: error: {needle}")


def test_a_python_warning_is_one_line(capsys, monkeypatch):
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


# ---------------------------------------------------------------------------------------------
# coilpath sweep and coilpath design


def test_sweep_command_errors(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # the default --out is ./sweep-<name>, checked before the sweep runs
    assert main(["sweep", str(SMALL), "--quiet"]) == 2
    assert "add a [sweep] table" in capsys.readouterr().err
    sweep = tmp_path / "s.toml"
    sweep.write_text('[sweep]\ngrid."turn.radius" = [4.5, 5.0]\n', encoding="utf-8")
    t0 = time.monotonic()
    assert main(["sweep", str(sweep), "--scheduler", "tcp://127.0.0.1:1", "--quiet", "--out", str(tmp_path / "o")]) == 2
    assert time.monotonic() - t0 < 15  # a clear error, not a hang
    _one_error_line(capsys.readouterr().err, "nothing listens at tcp://127.0.0.1:1")
    assert not (tmp_path / "o").exists()
    bad = tmp_path / "b.toml"
    bad.write_text('[sweep]\ngrid."turn.radiu" = [4.5]\n', encoding="utf-8")
    assert main(["sweep", str(bad)]) == 2
    assert "unknown parameter 'turn.radiu'" in capsys.readouterr().err
    t0 = time.monotonic()  # a mistyped worker count starts no processes
    assert main(["sweep", str(sweep), "--workers", "99999", "--quiet", "--out", str(tmp_path / "o")]) == 2
    assert time.monotonic() - t0 < 5
    _one_error_line(capsys.readouterr().err, "--workers = 99999 is out of range: allowed an integer from 1 to")
    assert not (tmp_path / "o").exists()


def test_sweep_command_writes_table_and_heatmap(tmp_path, capsys):
    sweep = tmp_path / "s.toml"
    sweep.write_text(
        """
[formation]
bodies = [
    { count = 1, length = 3.41, width = 0.30, hole = 0.275 },
    { count = 30, length = 2.2, width = 0.30, hole = 0.275 },
]
[sweep]
studies = ["turnaround"]
grid."turn.pitch" = [1.5, 1.7]
grid."turn.radius" = [4.5, 5.0]
heatmap = { x = "turn.pitch", y = "turn.radius", value = "turnaround.length_m" }
[outputs]
figure_formats = ["png"]
""",
        encoding="utf-8",
    )
    out = tmp_path / "o"
    assert main(["sweep", str(sweep), "--workers", "1", "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)["sweep"]
    assert summary["points"] == 4 and summary["errors"] == 0
    assert sorted(os.listdir(out)) == [MANIFEST, "sweep.csv", "sweep.parquet", "sweep_heatmap.png"]
    with open(out / "sweep.csv", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    geo = turnaround_geometry(pitch=1.7, turn_radius=5.0)
    row = next(r for r in rows if r["turn.pitch"] == "1.7" and r["turn.radius"] == "5.0")
    assert float(row["turnaround.length_m"]) == geo.length


def test_design_command_tiny_budget(tmp_path, capsys):
    out = tmp_path / "d"
    args = ["design", "--population", "6", "--generations", "2", "--seed", "3", "--workers", "1", "--out", str(out)]
    assert main([*args, "--json"]) == 0
    res = json.loads(capsys.readouterr().out)["design"]  # --json: nothing else on stdout
    assert res["settings"]["population"] == 6 and res["settings"]["generations"] == 2
    assert len(res["history"]["best"]) == 2
    base = res["baseline_s_curve"]
    assert round(base["length_m"], 6) == 13.621245
    assert round(base["admissible_lead_speed_mps"], 6) == 1.246266
    files = sorted(os.listdir(out))
    stems = ("ga_history", "ga_curves", "design_formation")
    assert files == sorted([MANIFEST, "design.json", *(f"{s}.png" for s in stems)])  # SVG only when asked
    assert json.loads((out / "design.json").read_text(encoding="utf-8"))["design"] == res


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--population", "1"], "population"),
        (["--generations", "0"], "generations"),
        (["--objective", "shortest"], "objective"),
        (["--algorithm", "magic"], "algorithm"),
    ],
)
def test_design_bad_input(args, needle, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # the default --out is ./design, checked before the design runs
    assert main(["design", "--workers", "1", *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]
