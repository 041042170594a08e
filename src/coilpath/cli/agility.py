"""``coilpath agility``: every agent's peak speed, accelerations and yaw rate through the turn, against the limits."""

# No `from __future__ import annotations` in the command modules: typer reads every command's hints
# with typing.get_type_hints, which compiles each string annotation (~30 ms of every start-up).

from pathlib import Path
from typing import Annotated

import typer

from .common import JsonOpt, MaxMemoryOpt, MaxSecondsOpt, QuietOpt, ScenarioArg, app, opt, study_command

__all__ = ["AGILITY_FLAGS", "agility_cmd"]

#: The command's flags and the scenario field each one overrides.
AGILITY_FLAGS = {
    "--speed": "motion.lead_speed",
    "--speed-limit": "limits.speed_limit",
    "--max-accel": "limits.max_accel",
    "--max-lateral-accel": "limits.max_lateral_accel",
    "--max-yaw-rate": "limits.max_yaw_rate",
    "--min-turn-radius": "limits.min_turn_radius",
    "--start": "studies.agility.t_start",
    "--end": "studies.agility.t_end",
    "--step": "studies.agility.dt",
}


@app.command("agility")
def agility_cmd(
    scenario: ScenarioArg = None,
    speed: Annotated[float | None, opt("Constant lead speed (m/s), > 0; motion.lead_speed.")] = None,
    speed_limit: Annotated[float | None, opt("Speed limit of every handle (m/s); limits.speed_limit.")] = None,
    max_accel: Annotated[float | None, opt("Tangential acceleration limit (m/s²); limits.max_accel.")] = None,
    max_lateral_accel: Annotated[
        float | None, opt("Lateral acceleration limit (m/s²); limits.max_lateral_accel.")
    ] = None,
    max_yaw_rate: Annotated[float | None, opt("Yaw-rate limit of every body (rad/s); limits.max_yaw_rate.")] = None,
    min_turn_radius: Annotated[
        float | None, opt("Smallest radius of curvature of the path (m); limits.min_turn_radius.")
    ] = None,
    start: Annotated[float | None, opt("First time (s), 0 = the lead at the entry; studies.agility.t_start.")] = None,
    end: Annotated[float | None, opt("Last time (s); studies.agility.t_end.")] = None,
    step: Annotated[float | None, opt("Time step (s), > 0; studies.agility.dt.")] = None,
    out_dir: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")] = Path("results-agility"),
    max_memory: MaxMemoryOpt = None,
    max_seconds: MaxSecondsOpt = None,
    quiet: QuietOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """Peak speed, accelerations and yaw rate of every agent through the turn, and each limit's verdict: agility.csv."""
    study_command("agility", ("agility",), AGILITY_FLAGS, locals())
