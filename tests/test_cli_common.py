"""Tests for coilpath.cli.common: the progress display starts no thread; a command's scenario and its switches."""

import threading
from pathlib import Path

import pytest

from coilpath.cli.common import Stages, command_scenario
from coilpath.scenario import ScenarioError


def test_the_stage_bar_runs_no_refresh_thread(capsys):
    before = threading.active_count()
    with Stages(("trajectory", "figures"), enabled=True, delay_s=0.0) as bar:
        bar.step("trajectory")
        bar.step("figures")
        assert threading.active_count() == before  # redrawn at each stage instead
    assert "done" in capsys.readouterr().err  # the last state is drawn


def test_the_stage_bar_appears_with_the_first_stage_past_its_delay(capsys, monkeypatch):
    import time

    clock = [100.0]
    monkeypatch.setattr(time, "monotonic", lambda: clock[0])
    with Stages(("trajectory", "first contact", "figures"), enabled=True, delay_s=0.5) as bar:
        bar.step("trajectory")
        clock[0] += 0.4
        bar.step("first contact")  # 0.4 s after the first stage: still nothing drawn
        assert bar.progress is None
        clock[0] += 0.2
        bar.step("figures")  # 0.6 s: drawn from here
        assert bar.progress is not None
    err = capsys.readouterr().err
    assert "done" in err


def test_work_planned_past_the_delay_draws_the_bar_from_its_first_stage(capsys):
    bar = Stages(("min pitch",), enabled=True, delay_s=0.5)
    with bar:
        bar.plan({"min_pitch": 4.2})  # the pre-flight's estimate: a long single-stage command
        bar.step("min pitch")
        assert bar.progress is not None
    assert "done" in capsys.readouterr().err


def test_a_study_command_hands_its_plan_to_the_bar(tmp_path, monkeypatch, capsys):
    from coilpath.cli import main

    seen = []
    real = Stages.plan

    def plan(self, seconds):
        seen.append(dict(seconds))
        real(self, {name: 60.0 for name in seconds})  # as if long: the bar is drawn

    monkeypatch.setattr(Stages, "plan", plan)
    assert main(["trajectory", "-o", str(tmp_path / "out")]) == 0
    assert [list(s) for s in seen] == [["trajectory"]] and 0 < seen[0]["trajectory"] < 1
    assert "done" in capsys.readouterr().err


def test_a_command_that_ends_within_the_delay_prints_no_bar_and_loads_no_progress_display():
    import subprocess
    import sys

    code = (
        "import sys\nfrom coilpath.cli.common import Stages\n"
        "with Stages(('trajectory',), enabled=True) as bar:\n    bar.step('trajectory')\n"
        "print('rich.progress' in sys.modules)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60)
    assert done.stdout.strip() == "False" and done.stderr == ""


def _as_before(file, flags, values, only):
    """The scenario of a command as it was made before the switches were turned off unvalidated: one validation."""
    from coilpath.cli.common import TOGGLES
    from coilpath.scenario import load_scenario

    overrides = {flags[f]: v for f, v in values.items() if v is not None}
    overrides |= {f"studies.{name}.enabled": name in only for name in TOGGLES}
    overrides |= {"outputs.figures": False, "outputs.animation": False}
    return load_scenario(file).with_overrides(overrides)


SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


@pytest.mark.parametrize("only", [("trajectory",), ("first_contact",), ("max_speed",), ("turnaround", "max_speed"),
                                  ("agility",), ("speed_profile",)])  # fmt: skip
@pytest.mark.parametrize("file", [None, SCENARIOS / "uav40.toml"], ids=["default", "uav40"])
def test_a_study_commands_scenario_is_the_one_validated_with_its_switches(only, file):
    flags = {"--pitch": "path.pitch", "--limit": "limits.speed_limit"}
    for values in ({"--pitch": None, "--limit": None}, {"--pitch": 0.6, "--limit": None}):
        sc, given = command_scenario(file, flags, values, only)
        assert sc == _as_before(file, flags, values, only)
        assert given == {f for f, v in values.items() if v is not None}


def test_a_study_turned_on_by_its_command_is_still_validated():
    # [studies.entry_radius] is off by default with no radii: turning it on is refused, naming the field.
    with pytest.raises(ScenarioError, match="radii: give at least one entry radius"):
        command_scenario(None, {}, {}, ("entry_radius",))
    with pytest.raises(ScenarioError, match=r"path\.pitch"):
        command_scenario(None, {"--pitch": "path.pitch"}, {"--pitch": -1.0}, ("trajectory",))
