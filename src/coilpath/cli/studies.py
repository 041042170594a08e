"""``coilpath run``, ``validate`` and the study commands: ``run`` with one study, flags as scenario overrides."""

# No `from __future__ import annotations` in the command modules: typer reads every command's hints
# with typing.get_type_hints, which compiles each string annotation (~30 ms of every start-up).

import sys
from pathlib import Path
from typing import Annotated

import typer

from ..errors import CoilpathError
from .common import (
    BUDGET_FLAGS,
    JsonOpt,
    MaxMemoryOpt,
    MaxSecondsOpt,
    OutOpt,
    QuietOpt,
    ScenarioArg,
    app,
    command_scenario,
    in_flag_terms,
    opt,
    run_command,
    study_command,
)

__all__ = [
    "contact_cmd",
    "max_speed_cmd",
    "min_pitch_cmd",
    "run",
    "speed_profile_cmd",
    "trajectory_cmd",
    "turnaround_cmd",
    "validate",
]


@app.command()
def run(
    scenario: ScenarioArg = None,
    out_dir: OutOpt = Path("results"),
    animate: Annotated[bool, typer.Option("--animate", help="Also write the five videos (MP4) into videos/.")] = False,
    max_memory: MaxMemoryOpt = None,
    max_seconds: MaxSecondsOpt = None,
    quiet: QuietOpt = False,
    as_json: JsonOpt = False,
    scheduler: Annotated[
        str | None,
        typer.Option(
            help="Send the time chunks of the contact scans (first contact, minimum pitch) as tasks to the Dask "
            "scheduler at this address (e.g. tcp://127.0.0.1:8786); the same results. Exit status 3 if tasks are lost.",
            show_default=False,
        ),
    ] = None,
) -> None:
    """Run every study of a scenario; write tables, workbooks and figures (default: results/)."""
    values = {"--max-memory": max_memory, "--max-seconds": max_seconds}
    kw = {"only": None, "out_dir": out_dir, "quiet": quiet, "as_json": as_json, "animate": animate}
    if scheduler is None:
        run_command(scenario, {}, values, **kw)
        return
    from ..parallel import WorkersLost, dask_pool

    try:
        with dask_pool(scheduler=scheduler) as pool:
            run_command(scenario, {}, values, **kw, map_fn=pool)
    except WorkersLost as e:  # the cluster failed, not the run: one line, exit 3, nothing published (as sweeps)
        print(f"coilpath: error: {e}; nothing was written", file=sys.stderr)
        raise typer.Exit(3) from None


@app.command()
def validate(
    scenario: Annotated[Path, typer.Argument(help="Scenario file (TOML).")],
    max_memory: MaxMemoryOpt = None,
    max_seconds: MaxSecondsOpt = None,
) -> None:
    """Check a scenario file as `run` would, without running it: every field, every study's preconditions and cost."""
    from ..budget import format_bytes, limit
    from ..runner import preflight
    from ..scenario import ScenarioError

    try:
        sc, given = command_scenario(
            scenario, BUDGET_FLAGS, {"--max-memory": max_memory, "--max-seconds": max_seconds}, None
        )
    except ScenarioError as e:
        for line in e.problems:
            print(line, file=sys.stderr)
        raise typer.Exit(2) from None
    try:
        with limit(**sc.budget_limits()):
            plan = preflight(sc)
    except CoilpathError as e:
        raise in_flag_terms(e, BUDGET_FLAGS, given) from None
    seconds = sum(c.seconds for _, c in plan)
    memory = max((c.bytes for _, c in plan), default=0.0)
    studies = ", ".join(dict.fromkeys(name for name, _ in plan)) or "none"
    print(
        f"{scenario}: ok — {sc.name!r}, {sc.formation.n_bodies} bodies, studies: {studies}; "
        f"estimated {seconds:.3g} s, peak memory {format_bytes(memory)}"
    )


PitchOpt = Annotated[float | None, typer.Option(help="Spiral pitch (m), > 0; path.pitch.", show_default=False)]
SpeedOpt = Annotated[
    float | None, typer.Option("--speed", help="Lead speed (m/s), > 0; motion.lead_speed.", show_default=False)
]
TurnsOpt = Annotated[
    float | None,
    typer.Option(
        "--theta", help="Lead's spiral angle at t = 0, in turns (16 = θ 32π); path.start_turns.", show_default=False
    ),
]
RadiusOpt = Annotated[
    float | None, typer.Option("--radius", help="Turning-area radius R (m), > 0.", show_default=False)
]
RatioOpt = Annotated[
    float | None,
    typer.Option("--ratio", help="First arc radius over the second, k > 0; turn.arc_ratio.", show_default=False),
]
StudyScenarioArg = Annotated[
    Path | None,
    typer.Argument(
        help="Scenario file (TOML); the flags override its fields. Default: the paper's 223-agent echelon.",
        show_default=False,
    ),
]


# Each study command's flags and the scenario field each one overrides.
_TRAJECTORY_FLAGS = {
    "--start": "studies.trajectory.t_start",
    "--end": "studies.trajectory.t_end",
    "--step": "studies.trajectory.dt",
    "--pitch": "path.pitch",
    "--speed": "motion.lead_speed",
    "--theta": "path.start_turns",
}
_CONTACT_FLAGS = {
    "--pitch": "path.pitch",
    "--speed": "motion.lead_speed",
    "--theta": "path.start_turns",
    "--t-max": "studies.first_contact.t_max",
}
_MIN_PITCH_FLAGS = {
    "--radius": "turn.radius",
    "--pitch-lo": "studies.min_pitch.pitch_lo",
    "--pitch-hi": "studies.min_pitch.pitch_hi",
    "--theta": "path.start_turns",
}
_TURN_FLAGS = {"--pitch": "turn.pitch", "--radius": "turn.radius", "--ratio": "turn.arc_ratio"}
_TURNAROUND_FLAGS = {
    **_TURN_FLAGS,
    "--speed": "motion.lead_speed",
    "--start": "studies.turnaround.t_start",
    "--end": "studies.turnaround.t_end",
    "--step": "studies.turnaround.dt",
    "--entry-radius": "studies.entry_radius.radii",
}
_MAX_SPEED_FLAGS = {
    **_TURN_FLAGS,
    "--limit": "limits.speed_limit",
    **{f"--{k.replace('_', '-')}": f"limits.{k}" for k in ("max_accel", "max_lateral_accel", "max_yaw_rate")},
    "--min-turn-radius": "limits.min_turn_radius",
}
_LIMIT_FLAGS = {f"--{k.replace('_', '-')}": f"limits.{k}" for k in ("speed_limit", "max_accel", "max_lateral_accel")}
_PROFILE = {"--start": "s_start", "--end": "s_end", "--start-speed": "start_speed", "--end-speed": "end_speed"}
_PROFILE_FLAGS = {**_LIMIT_FLAGS, **{f: f"studies.speed_profile.{k}" for f, k in _PROFILE.items()}}


@app.command("trajectory")
def trajectory_cmd(
    scenario: StudyScenarioArg = None,
    start: Annotated[float | None, opt("First time (s); studies.trajectory.t_start.")] = None,
    end: Annotated[float | None, opt("Last time (s); studies.trajectory.t_end.")] = None,
    step: Annotated[float | None, opt("Time step (s), > 0; studies.trajectory.dt.")] = None,
    pitch: PitchOpt = None,
    speed: SpeedOpt = None,
    theta: TurnsOpt = None,
    out_dir: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")] = Path("results-trajectory"),
    max_memory: MaxMemoryOpt = None,
    max_seconds: MaxSecondsOpt = None,
    quiet: QuietOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """Positions and exact speeds of every handle on the inward spiral: trajectory.csv, result1.xlsx."""
    study_command("trajectory", ("trajectory",), _TRAJECTORY_FLAGS, locals())


@app.command("contact")
def contact_cmd(
    scenario: StudyScenarioArg = None,
    pitch: PitchOpt = None,
    speed: SpeedOpt = None,
    theta: TurnsOpt = None,
    t_max: Annotated[float | None, opt("End of the scanned window (s); studies.first_contact.t_max.")] = None,
    out_dir: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")] = Path("results-contact"),
    max_memory: MaxMemoryOpt = None,
    max_seconds: MaxSecondsOpt = None,
    quiet: QuietOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """First contact between non-neighbour bodies on the inward spiral: result2.xlsx at that instant."""
    study_command("contact", ("first_contact",), _CONTACT_FLAGS, locals())


@app.command("min-pitch")
def min_pitch_cmd(
    scenario: StudyScenarioArg = None,
    radius: RadiusOpt = None,
    pitch_lo: Annotated[float | None, opt("Lower end of the pitch search (m); studies.min_pitch.pitch_lo.")] = None,
    pitch_hi: Annotated[float | None, opt("Upper end of the pitch search (m); studies.min_pitch.pitch_hi.")] = None,
    theta: TurnsOpt = None,
    out_dir: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")] = Path("results-min-pitch"),
    max_memory: MaxMemoryOpt = None,
    max_seconds: MaxSecondsOpt = None,
    quiet: QuietOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """Smallest spiral pitch that lets the lead reach the turning circle with no contact on the way in."""
    study_command("min-pitch", ("min_pitch",), _MIN_PITCH_FLAGS, locals())


@app.command("turnaround")
def turnaround_cmd(
    scenario: StudyScenarioArg = None,
    pitch: Annotated[float | None, opt("Pitch of the turn's spirals (m), > 0; turn.pitch.")] = None,
    radius: RadiusOpt = None,
    ratio: RatioOpt = None,
    entry_radius: Annotated[
        list[float] | None,
        opt("Start the turn further in, at radius R' <= R (m); repeat to compare several (entry_radius.csv)."),
    ] = None,
    speed: SpeedOpt = None,
    start: Annotated[
        float | None, opt("First time (s), 0 = the lead at the entry; studies.turnaround.t_start.")
    ] = None,
    end: Annotated[float | None, opt("Last time (s); studies.turnaround.t_end.")] = None,
    step: Annotated[float | None, opt("Time step (s), > 0; studies.turnaround.dt.")] = None,
    out_dir: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")] = Path("results-turnaround"),
    max_memory: MaxMemoryOpt = None,
    max_seconds: MaxSecondsOpt = None,
    quiet: QuietOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """The S-curve turnaround and the motion through it (result4.xlsx); with --entry-radius, shorter turns."""
    only = ("entry_radius",) if entry_radius else ("turnaround",)
    study_command("turnaround", only, _TURNAROUND_FLAGS, locals())


@app.command("max-speed")
def max_speed_cmd(
    scenario: StudyScenarioArg = None,
    pitch: Annotated[float | None, opt("Pitch of the turn's spirals (m), > 0; turn.pitch.")] = None,
    radius: RadiusOpt = None,
    ratio: RatioOpt = None,
    limit: Annotated[float | None, opt("Speed limit of every handle (m/s), > 0; limits.speed_limit.")] = None,
    max_accel: Annotated[float | None, opt("Tangential acceleration limit (m/s²); limits.max_accel.")] = None,
    max_lateral_accel: Annotated[float | None, opt("Lateral acceleration limit (m/s²).")] = None,
    max_yaw_rate: Annotated[float | None, opt("Yaw-rate limit of every body (rad/s); limits.max_yaw_rate.")] = None,
    min_turn_radius: Annotated[float | None, opt("Smallest radius of curvature of the path (m).")] = None,
    out_dir: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")] = Path("results-max-speed"),
    max_memory: MaxMemoryOpt = None,
    max_seconds: MaxSecondsOpt = None,
    quiet: QuietOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """Largest constant lead speed that keeps every handle under the speed limit (and every agent within every
    limit given) through the whole turn."""
    study_command("max-speed", ("max_speed",), _MAX_SPEED_FLAGS, locals())


@app.command("speed-profile")
def speed_profile_cmd(
    scenario: StudyScenarioArg = None,
    speed_limit: Annotated[float | None, opt("Speed limit of every agent (m/s); limits.speed_limit.")] = None,
    max_accel: Annotated[float | None, opt("Longitudinal acceleration limit (m/s²); limits.max_accel.")] = None,
    max_lateral_accel: Annotated[float | None, opt("Lateral acceleration limit (m/s²).")] = None,
    start: Annotated[float | None, opt("Window start: lead arc position (m), 0 at the entry.")] = None,
    end: Annotated[float | None, opt("Window end: lead arc position (m).")] = None,
    start_speed: Annotated[float | None, opt("Lead speed at the start (m/s); default free.")] = None,
    end_speed: Annotated[float | None, opt("Lead speed at the end (m/s); default free.")] = None,
    out_dir: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")] = Path("results-speed-profile"),
    max_memory: MaxMemoryOpt = None,
    max_seconds: MaxSecondsOpt = None,
    quiet: QuietOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """Fastest lead motion through the turn under every agent's speed and acceleration limits: speed_profile.csv."""
    study_command("speed-profile", ("speed_profile",), _PROFILE_FLAGS, locals())
