"""The ``coilpath`` command.

Bad input never produces a traceback: a :class:`~coilpath.errors.CoilpathError` or
a usage error prints one line on stderr and exits with status 2.
"""

from __future__ import annotations

import contextlib
import json
import signal
import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from . import __version__, output
from .errors import CoilpathError

try:  # recent typer ships its own copy of click
    from typer._click.exceptions import ClickException
except ImportError:  # pragma: no cover - older typer on the real click
    from click.exceptions import ClickException
from typer import Abort, Exit

__all__ = ["app", "main"]

app = typer.Typer(
    name="coilpath",
    help="Plan and simulate echelons of rigid agents hinged end to end (spiral coiling, collisions, turnarounds).",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)

err = Console(stderr=True)
out = Console()

OutOpt = Annotated[Path, typer.Option("--out", "-o", help="Output folder.")]
QuietOpt = Annotated[bool, typer.Option("--quiet", "-q", help="No progress display.")]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print the summary as JSON on stdout, nothing else.")]


def _version(value: bool) -> None:
    if value:
        print(f"coilpath {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Show the version and exit.")
    ] = False,
) -> None:
    """Plan and simulate echelons: chains of rigid agents linked end to end."""


def _headline_table(rows: list[tuple[str, str, str]]) -> Table:
    table = Table(title="coilpath results", show_lines=False)
    table.add_column("quantity")
    table.add_column("coilpath", justify="right")
    table.add_column("published reference", justify="right")
    for r in rows:
        table.add_row(*r)
    return table


ScenarioArg = Annotated[
    Path | None,
    typer.Argument(help="Scenario file (TOML). Default: the paper's 223-agent echelon.", show_default=False),
]


class _Stages:
    """A rich progress bar over named stages (on stderr), or nothing when quiet.

    The bar appears with the first stage, so that input refused by the pre-flight
    checks prints its one line and nothing else.
    """

    def __init__(self, names: tuple[str, ...], enabled: bool) -> None:
        self.enabled = enabled
        self.names = names
        self.progress = None

    def __enter__(self):
        return self

    def step(self, name: str) -> None:
        if not self.enabled:
            return
        if self.progress is None:
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

            self.progress = Progress(
                TextColumn("[bold]{task.description:<22}"), BarColumn(), TimeElapsedColumn(), console=err
            )
            self.progress.__enter__()
            self.task = self.progress.add_task("starting", total=len(self.names))
        done = self.names.index(name) if name in self.names else len(self.names)
        self.progress.update(self.task, description=name, completed=done)

    def __exit__(self, *exc):
        if self.progress is not None:
            if exc[0] is None:
                self.progress.update(self.task, description="done", completed=len(self.names))
            self.progress.__exit__(*exc)
        return False


class _CountBar:
    """A rich bar of done / total on stderr (a sweep's points, a design's generations), or nothing when off.

    It starts with the first update, so that input refused before any work prints its one line only.
    """

    def __init__(self, label: str, enabled: bool) -> None:
        self.label, self.enabled, self.bar = label, enabled, None

    def update(self, done: int, total: int | None, description: str = "") -> None:
        if not self.enabled:
            return
        if self.bar is None:
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

            columns = (TextColumn(f"[bold]{self.label}"), BarColumn(), MofNCompleteColumn())
            self.bar = Progress(*columns, TextColumn("{task.description}"), TimeElapsedColumn(), console=err)
            self.bar.start()
            self.bar.add_task("", total=total)
        self.bar.update(self.bar.task_ids[0], completed=done, total=total, description=description)

    def stop(self) -> None:
        if self.bar is not None:
            self.bar.stop()
            self.bar = None


def _emit(data: dict, as_json: bool, quiet: bool, text: str) -> None:
    if as_json:
        print(json.dumps(data, ensure_ascii=False))
    elif not quiet:
        out.print(text)


MaxMemoryOpt = Annotated[
    float | None,
    typer.Option(
        "--max-memory", help="Memory budget (GiB) of each study; default half of this machine's.", show_default=False
    ),
]
MaxSecondsOpt = Annotated[
    float | None,
    typer.Option("--max-seconds", help="Budget of estimated run time (s); default 300.", show_default=False),
]

#: The scenario fields behind the budget flags of every command.
_BUDGET_FLAGS = {"--max-memory": "budget.max_memory_gib", "--max-seconds": "budget.max_seconds"}


def _flag_name(field: str, flags: dict[str, str]) -> str | None:
    """The flag that set scenario field ``field`` (possibly with a note in brackets), if any."""
    base = field.split(" ", 1)[0]
    return next((flag for flag, f in flags.items() if f == base), None)


def _in_flag_terms(e: CoilpathError, flags: dict[str, str], given: set[str]) -> CoilpathError:
    """``e`` restated to name the flag (and its scenario field) when a flag of this command set that field."""
    from .budget import BudgetError
    from .errors import InputError
    from .scenario import ScenarioError

    def label(field: str) -> str | None:
        flag = _flag_name(field, flags)
        return f"{flag} ({field})" if flag in given else None

    if isinstance(e, ScenarioError):
        problems = []
        for line in e.problems:
            head, sep, rest = line.partition(": ")
            field, sep2, msg = rest.partition(": ")
            new = label(field) if head == "scenario" and sep and sep2 else None
            problems.append(f"{new}: {msg}" if new else line)
        return ScenarioError(problems)
    field = getattr(e, "field", None)
    new = label(field) if isinstance(field, str) else None
    if new is None:
        return e
    if isinstance(e, BudgetError):
        return e.with_field(new)
    if isinstance(e, InputError):
        return InputError(new, e.allowed, e.value)
    return e


#: The study toggles of a scenario: a study command enables its own and no other.
_TOGGLES = (
    "trajectory",
    "first_contact",
    "min_pitch",
    "turnaround",
    "max_speed",
    "collision_probability",
    "entry_radius",
    "speed_profile",
)


def _command_scenario(
    file: Path | None, flags: dict[str, str], values: dict[str, object], only: tuple[str, ...] | None
):
    """The scenario of a command: the file (default: the paper's echelon) with the flags given as overrides.

    ``values`` maps flags to the values given (``None``: not given); ``only`` restricts
    the run to these studies, without figures or animation (the study commands).
    """
    from .scenario import load_scenario

    sc = load_scenario(file)
    given = {flag for flag, v in values.items() if v is not None}
    overrides = {flags[flag]: values[flag] for flag in given}
    if only is not None:
        overrides |= {f"studies.{name}.enabled": name in only for name in _TOGGLES}
        overrides |= {"outputs.figures": False, "outputs.animation": False}
    try:
        return sc.with_overrides(overrides), given
    except CoilpathError as e:
        raise _in_flag_terms(e, flags, given) from None


def _run_command(
    file: Path | None,
    flags: dict[str, str],
    values: dict[str, object],
    *,
    only: tuple[str, ...] | None,
    out_dir: Path,
    quiet: bool,
    as_json: bool,
    animate: bool = False,
    command: str = "run",
) -> None:
    """scenario → pre-flight → studies → files: ``coilpath run`` and every study command."""
    from .runner import STAGES, run_scenario

    flags = {**flags, **_BUDGET_FLAGS}
    sc, given = _command_scenario(file, flags, values, only)
    target = output.check_output(out_dir)  # refuse a folder that is not coilpath's before any work
    stages = STAGES if animate or sc.outputs.animation else tuple(s for s in STAGES if s != "animation")
    try:
        with _Stages(stages, not quiet and not as_json) as bar:
            report = run_scenario(sc, target, step=bar.step, animate=animate or None, command=command)
    except CoilpathError as e:
        raise _in_flag_terms(e, flags, given) from None
    if as_json:
        print(json.dumps(report.summary, ensure_ascii=False))
        return
    if not quiet:
        out.print(_headline_table(report.headlines))
        out.print(f"wrote {len(report.files)} files to {out_dir}/")


@app.command()
def run(
    scenario: ScenarioArg = None,
    out_dir: OutOpt = Path("results"),
    animate: Annotated[bool, typer.Option("--animate", help="Also write the five videos (MP4) into videos/.")] = False,
    max_memory: MaxMemoryOpt = None,
    max_seconds: MaxSecondsOpt = None,
    quiet: QuietOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """Run every study of a scenario; write tables, workbooks and figures (default: results/)."""
    _run_command(
        scenario,
        {},
        {"--max-memory": max_memory, "--max-seconds": max_seconds},
        only=None,
        out_dir=out_dir,
        quiet=quiet,
        as_json=as_json,
        animate=animate,
    )


@app.command()
def validate(
    scenario: Annotated[Path, typer.Argument(help="Scenario file (TOML).")],
    max_memory: MaxMemoryOpt = None,
    max_seconds: MaxSecondsOpt = None,
) -> None:
    """Check a scenario file as `run` would, without running it: every field, every study's preconditions and cost."""
    from .budget import format_bytes, limit
    from .runner import preflight
    from .scenario import ScenarioError

    try:
        sc, given = _command_scenario(
            scenario, _BUDGET_FLAGS, {"--max-memory": max_memory, "--max-seconds": max_seconds}, None
        )
    except ScenarioError as e:
        for line in e.problems:
            print(line, file=sys.stderr)
        raise Exit(2) from None
    try:
        with limit(**sc.budget_limits()):
            plan = preflight(sc)
    except CoilpathError as e:
        raise _in_flag_terms(e, _BUDGET_FLAGS, given) from None
    seconds = sum(c.seconds for _, c in plan)
    memory = max((c.bytes for _, c in plan), default=0.0)
    studies = ", ".join(dict.fromkeys(name for name, _ in plan)) or "none"
    print(
        f"{scenario}: ok — {sc.name!r}, {sc.formation.n_bodies} bodies, studies: {studies}; "
        f"estimated {seconds:.3g} s, peak memory {format_bytes(memory)}"
    )


def _opt(help_text: str, *names: str):
    return typer.Option(*names, help=help_text, show_default=False)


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
_MAX_SPEED_FLAGS = {**_TURN_FLAGS, "--limit": "limits.speed_limit"}
_LIMIT_FLAGS = {f"--{k.replace('_', '-')}": f"limits.{k}" for k in ("speed_limit", "max_accel", "max_lateral_accel")}
_PROFILE = {"--start": "s_start", "--end": "s_end", "--start-speed": "start_speed", "--end-speed": "end_speed"}
_PROFILE_FLAGS = {**_LIMIT_FLAGS, **{f: f"studies.speed_profile.{k}" for f, k in _PROFILE.items()}}


def _study_command(command: str, only: tuple[str, ...], flags: dict[str, str], params: dict) -> None:
    """A study command: ``run`` with the studies ``only``; ``params`` are the command's arguments by name.

    A flag ``--t-max`` is the argument ``t_max``; an empty repeated option counts as not given.
    """
    values = {flag: params[flag[2:].replace("-", "_")] for flag in {**flags, **_BUDGET_FLAGS}}
    values = {flag: (None if v == [] else v) for flag, v in values.items()}
    _run_command(
        params["scenario"],
        flags,
        values,
        only=only,
        out_dir=params["out_dir"],
        quiet=params["quiet"],
        as_json=params["as_json"],
        command=command,
    )


@app.command("trajectory")
def trajectory_cmd(
    scenario: StudyScenarioArg = None,
    start: Annotated[float | None, _opt("First time (s); studies.trajectory.t_start.")] = None,
    end: Annotated[float | None, _opt("Last time (s); studies.trajectory.t_end.")] = None,
    step: Annotated[float | None, _opt("Time step (s), > 0; studies.trajectory.dt.")] = None,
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
    _study_command("trajectory", ("trajectory",), _TRAJECTORY_FLAGS, locals())


@app.command("contact")
def contact_cmd(
    scenario: StudyScenarioArg = None,
    pitch: PitchOpt = None,
    speed: SpeedOpt = None,
    theta: TurnsOpt = None,
    t_max: Annotated[float | None, _opt("End of the scanned window (s); studies.first_contact.t_max.")] = None,
    out_dir: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")] = Path("results-contact"),
    max_memory: MaxMemoryOpt = None,
    max_seconds: MaxSecondsOpt = None,
    quiet: QuietOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """First contact between non-neighbour bodies on the inward spiral: result2.xlsx at that instant."""
    _study_command("contact", ("first_contact",), _CONTACT_FLAGS, locals())


@app.command("min-pitch")
def min_pitch_cmd(
    scenario: StudyScenarioArg = None,
    radius: RadiusOpt = None,
    pitch_lo: Annotated[float | None, _opt("Lower end of the pitch search (m); studies.min_pitch.pitch_lo.")] = None,
    pitch_hi: Annotated[float | None, _opt("Upper end of the pitch search (m); studies.min_pitch.pitch_hi.")] = None,
    theta: TurnsOpt = None,
    out_dir: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")] = Path("results-min-pitch"),
    max_memory: MaxMemoryOpt = None,
    max_seconds: MaxSecondsOpt = None,
    quiet: QuietOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """Smallest spiral pitch that lets the lead reach the turning circle with no contact on the way in."""
    _study_command("min-pitch", ("min_pitch",), _MIN_PITCH_FLAGS, locals())


@app.command("turnaround")
def turnaround_cmd(
    scenario: StudyScenarioArg = None,
    pitch: Annotated[float | None, _opt("Pitch of the turn's spirals (m), > 0; turn.pitch.")] = None,
    radius: RadiusOpt = None,
    ratio: RatioOpt = None,
    entry_radius: Annotated[
        list[float] | None,
        _opt("Start the turn further in, at radius R' <= R (m); repeat to compare several (entry_radius.csv)."),
    ] = None,
    speed: SpeedOpt = None,
    start: Annotated[
        float | None, _opt("First time (s), 0 = the lead at the entry; studies.turnaround.t_start.")
    ] = None,
    end: Annotated[float | None, _opt("Last time (s); studies.turnaround.t_end.")] = None,
    step: Annotated[float | None, _opt("Time step (s), > 0; studies.turnaround.dt.")] = None,
    out_dir: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")] = Path("results-turnaround"),
    max_memory: MaxMemoryOpt = None,
    max_seconds: MaxSecondsOpt = None,
    quiet: QuietOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """The S-curve turnaround and the motion through it (result4.xlsx); with --entry-radius, shorter turns."""
    only = ("entry_radius",) if entry_radius else ("turnaround",)
    _study_command("turnaround", only, _TURNAROUND_FLAGS, locals())


@app.command("max-speed")
def max_speed_cmd(
    scenario: StudyScenarioArg = None,
    pitch: Annotated[float | None, _opt("Pitch of the turn's spirals (m), > 0; turn.pitch.")] = None,
    radius: RadiusOpt = None,
    ratio: RatioOpt = None,
    limit: Annotated[float | None, _opt("Speed limit of every handle (m/s), > 0; limits.speed_limit.")] = None,
    out_dir: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")] = Path("results-max-speed"),
    max_memory: MaxMemoryOpt = None,
    max_seconds: MaxSecondsOpt = None,
    quiet: QuietOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """Largest constant lead speed that keeps every handle under the speed limit through the whole turn."""
    _study_command("max-speed", ("max_speed",), _MAX_SPEED_FLAGS, locals())


@app.command("speed-profile")
def speed_profile_cmd(
    scenario: StudyScenarioArg = None,
    speed_limit: Annotated[float | None, _opt("Speed limit of every agent (m/s); limits.speed_limit.")] = None,
    max_accel: Annotated[float | None, _opt("Longitudinal acceleration limit (m/s²); limits.max_accel.")] = None,
    max_lateral_accel: Annotated[float | None, _opt("Lateral acceleration limit (m/s²).")] = None,
    start: Annotated[float | None, _opt("Window start: lead arc position (m), 0 at the entry.")] = None,
    end: Annotated[float | None, _opt("Window end: lead arc position (m).")] = None,
    start_speed: Annotated[float | None, _opt("Lead speed at the start (m/s); default free.")] = None,
    end_speed: Annotated[float | None, _opt("Lead speed at the end (m/s); default free.")] = None,
    out_dir: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")] = Path("results-speed-profile"),
    max_memory: MaxMemoryOpt = None,
    max_seconds: MaxSecondsOpt = None,
    quiet: QuietOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """Fastest lead motion through the turn under every agent's speed and acceleration limits: speed_profile.csv."""
    _study_command("speed-profile", ("speed_profile",), _PROFILE_FLAGS, locals())


@app.command("sweep")
def sweep_cmd(
    scenario: Annotated[Path, typer.Argument(help="Scenario file with a sweep table.")],
    scheduler: Annotated[
        str | None, typer.Option(help="Dask scheduler address, e.g. tcp://127.0.0.1:8786 (default: a local cluster).")
    ] = None,
    workers: Annotated[int | None, typer.Option(help="Workers of the local cluster (default: one per core).")] = None,
    out_dir: Annotated[Path | None, typer.Option("--out", "-o", help="Output folder (default: sweep-<name>).")] = None,
    quiet: QuietOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """Run the studies of a scenario's sweep grid, every point a Dask task; write a table and a heat map.

    Exit status 3 when some points could not be computed because their Dask workers died (or the scheduler
    went away): the table is written with those points marked "lost", and one line says how many.
    """
    from .budget import check_workers
    from .errors import InputError
    from .runner import write_sweep
    from .scenario import ScenarioError, load_scenario
    from .sweep import SweepIncomplete, run_sweep

    sc = load_scenario(scenario)
    if sc.sweep is None:
        raise ScenarioError([f"{scenario}: sweep: missing: add a [sweep] table with a grid (docs/scenarios.md)"])
    if workers is not None and scheduler is None:  # processes on this machine: bounded, and they must fit
        check_workers(workers, "--workers")
    elif workers is not None and workers < 1:
        raise InputError("--workers", ">= 1", workers)
    dest = out_dir if out_dir is not None else Path(f"sweep-{sc.name}")
    target = output.check_output(dest)
    bar = _CountBar("sweep", not quiet and not as_json)  # starts once the cluster answers
    try:
        res, lost = run_sweep(sc, scheduler=scheduler, n_workers=workers, progress=bar.update), None
    except SweepIncomplete as e:  # the cluster failed, not the studies: keep the rows it has, then exit 3
        res, lost = e.result, e
    finally:
        bar.stop()
    write_sweep(target, sc, res)
    summary = {
        "sweep": {"points": res.n_points, "errors": res.n_errors, "lost": res.n_lost, "columns": list(res.columns)}
    }
    if lost is not None:
        if as_json:
            print(json.dumps(summary, ensure_ascii=False))
        print(f"coilpath: error: {lost} (marked 'lost' in {dest}/sweep.csv)", file=sys.stderr)
        raise typer.Exit(3)
    _emit(summary, as_json, quiet, f"{res.n_points} points ({res.n_errors} with errors): wrote sweep.csv to {dest}/")


@app.command("view")
def view_cmd(
    results: Annotated[Path, typer.Argument(help="A results folder of `coilpath run`.")],
    scenario: Annotated[Path | None, typer.Argument(help="Re-run what the page shows from this scenario.")] = None,
    open_page: Annotated[bool, typer.Option("--open", help="Open viewer.html in the default browser.")] = False,
) -> None:
    """Rebuild RESULTS/viewer.html from the data inside it (or re-run its studies from SCENARIO); --open opens it."""
    from .runner import run_scenario
    from .scenario import load_scenario
    from .viewer import rebuild_viewer

    target = output.check_output(results)  # refuse a folder that is not coilpath's before any work
    sc = None if scenario is None else load_scenario(scenario)
    page = rebuild_viewer(target, scenario=sc, run=run_scenario)
    print(f"wrote {page}")
    if open_page:
        import webbrowser

        webbrowser.open(page.resolve().as_uri())


#: The scenario fields behind the design command's flags.
_DESIGN_FLAGS = {f"--{k}": f"design.{k}" for k in ("population", "generations", "seed", "objective", "algorithm")}


@app.command("design")
def design_cmd(
    scenario: ScenarioArg = None,
    population: Annotated[int | None, _opt("Individuals per generation, >= 2 (default 1000).")] = None,
    generations: Annotated[int | None, _opt("Generations, >= 1 (default 50).")] = None,
    seed: Annotated[int | None, _opt("Random seed: the same seed, the same design, bit for bit (default 0).")] = None,
    objective: Annotated[
        str | None, _opt("length (minimise, the default), speed (maximise admissible lead speed) or pareto.")
    ] = None,
    algorithm: Annotated[
        str | None, _opt("paper (roulette wheel, elitism; the default) or default (pymoo's GA / NSGA-II).")
    ] = None,
    scheduler: Annotated[
        str | None, typer.Option(help="Evaluate on the Dask scheduler at this address (e.g. tcp://127.0.0.1:8786).")
    ] = None,
    workers: Annotated[
        int | None, typer.Option(help="Local Dask workers (default: one per core; 1 = in this process, no Dask).")
    ] = None,
    out_dir: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")] = Path("design"),
    max_memory: MaxMemoryOpt = None,
    max_seconds: Annotated[
        float | None,
        _opt("Budget of estimated run time (s); default 3600 for a design (a GA is long by nature).", "--max-seconds"),
    ] = None,
    quiet: QuietOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """Design a turnaround curve with the genetic algorithm and verify it exactly against the S-curve."""
    import contextlib
    import os

    from .budget import LONG_MAX_SECONDS, BudgetError, check_workers, limit, require
    from .errors import InputError
    from .runner import in_scenario_terms, study_arguments, write_design
    from .turn.design import design_cost, design_turnaround

    flags = {**_BUDGET_FLAGS, **_DESIGN_FLAGS}
    values = {"--max-memory": max_memory, "--max-seconds": max_seconds, "--population": population}
    values |= {"--generations": generations, "--seed": seed, "--objective": objective, "--algorithm": algorithm}
    sc, given = _command_scenario(scenario, flags, values, None)
    formation = sc.build_formation()
    try:  # the space's S-curve, the constraints and the GA's settings, all from the scenario
        design_args = study_arguments(sc, "design")
    except CoilpathError as e:
        raise _in_flag_terms(in_scenario_terms(e, "design"), flags, given) from None
    if workers is not None and scheduler is None:  # processes on this machine: bounded, and they must fit
        check_workers(workers, "--workers")
    elif workers is not None and workers < 1:
        raise InputError("--workers", ">= 1", workers)
    budget = sc.budget_limits()
    budget["max_seconds"] = budget["max_seconds"] or LONG_MAX_SECONDS
    import importlib.util

    dask = scheduler is not None or (workers != 1 and importlib.util.find_spec("distributed") is not None)
    try:  # the cost before a cluster starts or anything is written
        with limit(**budget):
            n_par = (workers or os.cpu_count() or 1) if dask and scheduler is None else 1
            require(design_cost(formation, **design_args, workers=n_par))
    except BudgetError as e:
        raise _in_flag_terms(e.with_field(f"design.{e.field}"), flags, given) from None
    target = output.check_output(out_dir)

    from .parallel import WorkersLost, dask_pool

    pool = contextlib.nullcontext(None)
    # Without Dask installed and no scheduler asked for, the population is evaluated in this process.
    if dask:
        pool = dask_pool(scheduler=scheduler, n_workers=workers)
    bar = _CountBar("generation", not quiet and not as_json)  # starts with the first generation

    def callback(p) -> None:
        bar.update(p.generation, p.n_generations, f"best {p.best:.6g}  mean {p.mean:.6g}  feasible {p.n_feasible}")

    try:
        with pool as dpool, limit(**budget):
            res = design_turnaround(
                formation,
                **design_args,
                callback=callback,
                map_fn=None if dpool is None else dpool.map,
            )
    except WorkersLost as e:  # the cluster failed, not the design: one line and exit 3, as for sweeps
        bar.stop()
        print(f"coilpath: error: {e}; no design was written", file=sys.stderr)
        raise typer.Exit(3) from None
    finally:
        bar.stop()
    summary = res.summary()
    write_design(target, sc, formation, res)
    if as_json:
        print(json.dumps({"design": summary}, ensure_ascii=False))
        return
    if not quiet:
        b, s = res.best, res.baseline
        table = Table(title="turnaround design (exact re-verification)")
        for col in ("", "length (m)", "admissible lead speed (m/s)", "min clearance (m)", "peak ratio"):
            table.add_column(col, justify="right")
        for name, e in (("GA design", b), ("S-curve (k = 2)", s)):
            table.add_row(
                name, f"{e.length:.6f}", f"{e.admissible_speed:.6f}", f"{e.min_clearance:.6f}", f"{e.peak_ratio:.6f}"
            )
        out.print(table)
        verdict = "dominates" if res.dominates_baseline else "does not dominate"
        out.print(f"the design {verdict} the S-curve; wrote design.json and figures to {out_dir}/")


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status.

    SIGINT, SIGTERM and SIGHUP stop a command the same way (:func:`_interruptible`):
    staging folders are removed, the output folder is left as it was, ``coilpath:
    interrupted`` is printed and the status is 128 + the signal number (130, 143, 129).
    """
    import warnings

    received: list[int] = []
    try:
        with warnings.catch_warnings(), _interruptible(received):  # both restore the caller's settings
            warnings.showwarning = _show_warning
            rv = app(args=argv, prog_name="coilpath", standalone_mode=False)
    except KeyboardInterrupt:  # typer turns one into Exit(130); this is one raised outside its reach
        rv = 130
    except CoilpathError as e:
        print(f"coilpath: error: {e}", file=sys.stderr)
        return _exit(2, argv)
    except (RecursionError, MemoryError, OverflowError) as e:
        # Defence in depth: the readers and the budget refuse such input first; if one still
        # escapes, it is reported like any bad input, not as a traceback.
        what = (
            "the input is nested too deeply to process"
            if isinstance(e, RecursionError)
            else "out of memory: the input asks for more than this machine has"
            if isinstance(e, MemoryError)
            else "a number in the input is too large"
        )
        print(f"coilpath: error: {what}{f' ({e})' if str(e) else ''}", file=sys.stderr)
        return _exit(2, argv)
    except Exit as e:
        return _exit(e.exit_code, argv)
    except Abort:
        print("coilpath: aborted", file=sys.stderr)
        return _exit(130, argv)
    except ClickException as e:  # usage errors: bad option values, unknown options
        if type(e).__name__ == "NoArgsIsHelpError":  # the help has been shown
            return _exit(0, argv)
        print(f"coilpath: error: {e.format_message()}", file=sys.stderr)
        return _exit(2, argv)
    code = rv if isinstance(rv, int) else 0
    if received or code == 130:
        with contextlib.suppress(OSError):  # after SIGHUP the terminal may be gone
            print("coilpath: interrupted", file=sys.stderr)
        code = 128 + received[0] if received else 130
    return _exit(code, argv)


_SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n))


@contextlib.contextmanager
def _interruptible(received: list[int]):
    """SIGINT, SIGTERM and SIGHUP raise KeyboardInterrupt inside the block (numbers appended to ``received``).

    A KeyboardInterrupt runs every context manager's clean-up, as Ctrl-C does; a swap
    of an output folder already under way finishes first (:func:`coilpath.output.interrupt`).
    """
    from .output import interrupt

    def handler(signum, frame) -> None:
        received.append(signum)
        interrupt()

    previous = {}
    for sig in _SIGNALS:
        try:
            previous[sig] = signal.signal(sig, handler)
        except (ValueError, OSError):  # not the main thread: leave the handlers alone
            break
    try:
        yield
    finally:
        for sig, h in previous.items():
            signal.signal(sig, h)


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A Python warning as one line on stderr (not the two-line file/source form that reads like a traceback)."""
    print(f"coilpath: warning: {message} ({category.__name__})", file=sys.stderr if file is None else file)


def _exit(code: int, argv: list[str] | None) -> int:
    if argv is None:  # called as the console script
        sys.exit(code)
    return code


if __name__ == "__main__":  # pragma: no cover
    main()
