"""End-to-end: `coilpath run` on scenarios, the study commands, and bad scenario files."""

import json
import os
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from coilpath.cli import main
from coilpath.output import MANIFEST
from coilpath.scenario import load_scenario
from coilpath.studies import max_lead_speed, trajectory, turnaround_geometry
from conftest import read_sheets

DATA = Path(__file__).parent / "data"
SMALL = DATA / "small.toml"


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "x"
    assert main(["run", str(SMALL), "--out", str(out), "--quiet"]) == 0
    return out


def test_small_scenario_writes_every_file_it_asks_for(small_run):
    files = {str(p.relative_to(small_run)) for p in small_run.rglob("*") if p.is_file()}
    figs = {
        f"figures/{n}.png"
        for n in ("formation", "speed_heatmap", "clearance", "pitch_margin", "turnaround", "speed_ratio")
    }
    # No contact in this scenario, so there is no result2.xlsx / first_contact.csv.
    tables = {"summary.json", "trajectory.csv", "turnaround.csv", "result1.xlsx", "result4.xlsx"}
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
    ms = max_lead_speed(f, pitch=1.0, turn_radius=2.5, ratio=2.0, speed_limit=1.5)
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


def test_validate_lists_every_problem(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[path]\npitch = -1\nfoo = 2\n[turn]\nradius = 0\n", encoding="utf-8")
    assert main(["validate", str(bad)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 3 and all(line.startswith(str(bad)) for line in lines)
    assert main(["validate", str(SMALL)]) == 0
    assert "ok" in capsys.readouterr().out


def test_output_folder_that_cannot_be_written(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["run", str(SMALL), "--out", str(blocker / "sub"), "--quiet"]) == 2
    assert "cannot be written" in capsys.readouterr().err
    assert blocker.read_text() == "x"


def test_sweep_command_errors(tmp_path, monkeypatch, capsys):
    import time

    monkeypatch.chdir(tmp_path)  # the default --out is ./sweep-<name>, checked before the sweep runs
    assert main(["sweep", str(SMALL), "--quiet"]) == 2
    assert "add a [sweep] table" in capsys.readouterr().err
    sweep = tmp_path / "s.toml"
    sweep.write_text('[sweep]\ngrid."turn.radius" = [4.5, 5.0]\n', encoding="utf-8")
    t0 = time.monotonic()
    assert main(["sweep", str(sweep), "--scheduler", "tcp://127.0.0.1:1", "--quiet", "--out", str(tmp_path / "o")]) == 2
    assert time.monotonic() - t0 < 15  # a clear error, not a hang
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nothing listens at tcp://127.0.0.1:1" in err[0]
    assert not (tmp_path / "o").exists()
    bad = tmp_path / "b.toml"
    bad.write_text('[sweep]\ngrid."turn.radiu" = [4.5]\n', encoding="utf-8")
    assert main(["sweep", str(bad)]) == 2
    assert "unknown parameter 'turn.radiu'" in capsys.readouterr().err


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
    import csv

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
    assert files == sorted([MANIFEST, "design.json", *(f"{s}.{x}" for s in stems for x in ("png", "svg"))])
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
