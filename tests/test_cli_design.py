"""Tests of ``coilpath design``'s constraint flags and of its result whatever evaluates it (in process or Dask)."""

import json

import pytest

from coilpath.cli import main

# The echelon's first 10 bodies (its 3.41 m lead, then 2.2 m bodies) on the contest's space.
_SCENARIO = """
name = "design-head"
[formation]
bodies = [
  { count = 1, length = 3.41, width = 0.3, hole = 0.275 },
  { count = 9, length = 2.2, width = 0.3, hole = 0.275 },
]
[outputs]
figure_formats = ["png"]
"""


@pytest.fixture()
def head(tmp_path):
    path = tmp_path / "head.toml"
    path.write_text(_SCENARIO, encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--sigma", "-0.1"], "--sigma"),
        (["--p-max", "1.5"], "--p-max"),
        (["--margin", "-1"], "--margin"),
        (["--max-lateral-accel", "0"], "--max-lateral-accel"),
        (["--max-accel", "-2"], "--max-accel"),
        (["--max-yaw-rate", "0"], "--max-yaw-rate"),
        (["--min-turn-radius", "-1"], "--min-turn-radius"),
    ],
)
def test_constraint_flags_refuse_bad_values_in_one_line(args, needle, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["design", "--workers", "1", *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("coilpath: error:") and needle in err[0]


def test_constraint_flags_reach_the_designer_and_design_json(head, tmp_path, capsys):
    out = tmp_path / "d"
    args = ["design", str(head), "--population", "6", "--generations", "1", "--workers", "1", "--out", str(out)]
    args += ["--sigma", "0.05", "--p-max", "0.01", "--max-lateral-accel", "1.0", "--min-turn-radius", "0.5"]
    assert main([*args, "--json"]) == 0
    res = json.loads(capsys.readouterr().out)["design"]
    c = res["settings"]["constraints"]
    assert (c["sigma"], c["p_max"], c["max_lateral_accel"], c["min_turn_radius"]) == (0.05, 0.01, 1.0, 0.5)
    for entry in (res["best"], res["baseline_s_curve"]):
        prob, agility = entry["collision_probability"], entry["agility"]
        assert prob["sigma_m"] == 0.05 and prob["mc_ci95"][0] <= prob["peak_bound"]
        assert agility["peak_lateral_accel"] <= 1.0 + 1e-12  # at the admissible lead speed
        assert agility["lead_speed_mps"] == entry["admissible_lead_speed_mps"]
    # The S-curve's tighter arc (1.502709 m) passes the 0.5 m path check; its lateral limit sets its speed.
    assert res["baseline_s_curve"]["agility"]["min_path_radius_m"] == pytest.approx(1.502709, abs=1e-6)
    assert res["baseline_s_curve"]["agility"]["limiting"] == "max_lateral_accel"


def test_design_json_is_the_same_in_process_and_on_a_local_cluster(head, tmp_path, capsys):
    runs = []
    for workers in ("1", "2"):
        out = tmp_path / f"w{workers}"
        args = ["design", str(head), "--population", "6", "--generations", "2", "--seed", "5", "--quiet"]
        assert main([*args, "--workers", workers, "--max-lateral-accel", "1.2", "--out", str(out)]) == 0
        runs.append((out / "design.json").read_text(encoding="utf-8"))
    assert runs[0] == runs[1]
    assert json.loads(runs[0])["design"]["best"]["agility"]["limiting"] in ("speed_limit", "max_lateral_accel")
