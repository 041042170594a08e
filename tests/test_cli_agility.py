"""Tests of ``coilpath agility`` and the vehicle-limit flags of ``coilpath max-speed``: the printed summary and
agility.csv are the study's numbers to the digits written, bad flags are one line and exit 2, a run draws
the figure."""

import csv
import json

import pytest

from coilpath.cli import main
from coilpath.formation import Formation, bench_dragon
from coilpath.scenario import load_scenario
from coilpath.studies import agility, max_lead_speed, turnaround_geometry
from test_cli import SMALL

WINDOW = ["--start", "-2", "--end", "12", "--step", "0.5"]


def _small_agility(**limits):
    sc = load_scenario(SMALL)
    turn = turnaround_geometry(sc.turn.pitch, sc.turn.radius, sc.turn.arc_ratio)
    return agility(sc.build_formation(), turn=turn, t_start=-2.0, t_end=12.0, dt=0.5, speed_limit=1.5, **limits)


def test_agility_prints_the_study_summary_and_writes_one_row_per_handle(tmp_path, capsys):
    out = tmp_path / "a"
    args = ["agility", str(SMALL), *WINDOW, "--max-lateral-accel", "1.0", "--max-yaw-rate", "2", "--json"]
    assert main([*args, "--out", str(out)]) == 0
    got = json.loads(capsys.readouterr().out)["agility"]
    want = _small_agility(max_lateral_accel=1.0, max_yaw_rate=2.0)
    assert got == json.loads(json.dumps(want.summary()))
    assert got["peaks"]["lateral_accel"]["limit"] == 1.0 and got["peaks"]["speed"]["limit"] == 1.5
    with open(out / "agility.csv", newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 61
    for row, ref in zip(rows, want.rows(), strict=True):
        assert float(row["speed_mps"]) == round(ref["speed_mps"], 6)
        assert float(row["lateral_accel_mps2"]) == round(ref["lateral_accel_mps2"], 6)
    assert rows[-1]["yaw_rate_radps"] == ""  # the last handle has no body behind it


def test_max_speed_honours_the_limit_flags(tmp_path, capsys):
    f = Formation(bench_dragon().bodies[:8])  # the default echelon's peaks are in its first links
    assert main(["max-speed", "--max-lateral-accel", "1.0", "--json", "--out", str(tmp_path / "m")]) == 0
    got = json.loads(capsys.readouterr().out)["max_lead_speed"]
    want = max_lead_speed(f, n_profile=0, max_lateral_accel=1.0)
    assert round(got["speed_mps"], 6) == round(want.speed_mps, 6) == 0.786902
    assert got["binding"] == "lateral_accel" and got["limits"]["max_lateral_accel"]["agent"] == 1
    assert round(got["handle"], 6) == 3 and round(got["peak_ratio"], 6) == 1.604793  # the speed ratio's peak


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["max-speed", "--max-yaw-rate", "-1"], "--max-yaw-rate"),
        (["max-speed", "--min-turn-radius", "0"], "--min-turn-radius"),
        (["agility", "--max-accel", "nan"], "--max-accel"),
        (["agility", "--step", "0"], "--step"),
    ],
)
def test_bad_flags_are_one_line_and_exit_2(tmp_path, capsys, args, needle):
    assert main([*args, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("coilpath: error:") and needle in err[0], err
    assert not (tmp_path / "x").exists()


def test_a_run_with_the_agility_table_draws_its_figure(tmp_path):
    text = SMALL.read_text(encoding="utf-8")
    for table in ("trajectory", "min_pitch", "turnaround"):
        text = text.replace(f"[studies.{table}]\n", f"[studies.{table}]\nenabled = false\n")
    off = "".join(f"[studies.{s}]\nenabled = false\n" for s in ("first_contact", "max_speed"))
    text = text.replace('workbooks = "always"', 'workbooks = "never"')
    scenario = tmp_path / "agile.toml"
    scenario.write_text(text + off + "[studies.agility]\nenabled = true\nt_start = -2.0\nt_end = 12.0\ndt = 0.5\n")
    out = tmp_path / "r"
    assert main(["run", str(scenario), "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert summary["agility"]["window_s"] == [-2.0, 12.0]
    assert (out / "agility.csv").exists() and (out / "figures" / "agility.png").stat().st_size > 1000
