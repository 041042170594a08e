"""What every ``coilpath`` command shares: the app, consoles, options, flags as scenario overrides, progress bars.

A flag overrides one scenario field (``BUDGET_FLAGS`` and each command's table); an error about a
field that a flag set is restated in the flag's terms (:func:`in_flag_terms`).
"""

# No `from __future__ import annotations` in the command modules: typer reads every command's hints
# with typing.get_type_hints, which compiles each string annotation (~30 ms of every start-up).

import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from .. import __version__, output
from ..errors import CoilpathError

if TYPE_CHECKING:
    from rich.console import Console
    from rich.table import Table

__all__ = [
    "BAR_DELAY_S",
    "BUDGET_FLAGS",
    "TOGGLES",
    "CountBar",
    "JsonOpt",
    "MaxMemoryOpt",
    "MaxSecondsOpt",
    "OutOpt",
    "QuietOpt",
    "ScenarioArg",
    "Stages",
    "app",
    "command_scenario",
    "console",
    "emit",
    "headline_table",
    "in_flag_terms",
    "opt",
    "run_command",
    "study_command",
]

app = typer.Typer(
    name="coilpath",
    help="Plan and simulate echelons of rigid agents hinged end to end (spiral coiling, collisions, turnarounds).",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)

_CONSOLES: dict[bool, "Console"] = {}

#: A command's progress bar is drawn only for work this long (s): so estimated by the pre-flight, or found so
#: by a stage that starts this long after the first (Stages).
BAR_DELAY_S = 0.5


def console(stderr: bool = False) -> "Console":
    """The rich console on stdout (or on stderr), made on first use.

    Not made at import: a ``--quiet`` or ``--json`` command prints nothing through rich
    and never imports it (~25 ms of start-up).

    Examples
    --------
    >>> console() is console() and console(stderr=True).stderr
    True
    """
    if stderr not in _CONSOLES:
        from rich.console import Console

        _CONSOLES[stderr] = Console(stderr=stderr)
    return _CONSOLES[stderr]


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


def headline_table(rows: list[tuple[str, str, str]]) -> "Table":
    from rich.table import Table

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


class Stages:
    """A rich progress bar over named stages (on stderr) for work of ``delay_s`` or more, or nothing when quiet.

    The bar is drawn from the first stage when the run's estimated seconds (:meth:`plan`, the
    pre-flight's cost estimates) reach ``delay_s``, else from the first stage that starts
    ``delay_s`` after the first one: a command that ends sooner (a study command on a small
    formation: one stage of a fraction of a second) prints its results only, and does not load
    rich's progress display (~20 ms of its start-up) for a bar that would flash. Nothing is drawn
    before the first stage, so that input refused by the pre-flight checks prints its one line
    and nothing else.

    Examples
    --------
    >>> bar = Stages(("trajectory", "figures"), enabled=True, delay_s=60.0)
    >>> with bar:
    ...     bar.step("trajectory")
    >>> bar.progress is None  # ended before its delay: never drawn
    True
    """

    def __init__(self, names: tuple[str, ...], enabled: bool, delay_s: float = BAR_DELAY_S) -> None:
        self.enabled = enabled
        self.names = names
        self.delay_s = delay_s
        self.progress = None
        self.started: float | None = None  # time.monotonic() at the first stage
        self.expected_s = 0.0  # the work's estimated seconds (plan)

    def __enter__(self):
        return self

    def plan(self, seconds: dict[str, float]) -> None:
        """The planned studies' estimated seconds (``run_scenario``'s ``on_plan``)."""
        self.expected_s = float(sum(seconds.values()))

    def step(self, name: str) -> None:
        if not self.enabled:
            return
        if self.progress is None:
            import time

            now = time.monotonic()
            self.started = now if self.started is None else self.started
            if self.expected_s < self.delay_s and now - self.started < self.delay_s:
                return
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

            # Redrawn at each stage, with no refresh thread: the figures stage forks its drawing
            # processes, which it does only while this process runs one thread (coilpath.figures).
            self.progress = Progress(
                TextColumn("[bold]{task.description:<22}"),
                BarColumn(),
                TimeElapsedColumn(),
                console=console(stderr=True),
                auto_refresh=False,
            )
            self.progress.__enter__()
            self.task = self.progress.add_task("starting", total=len(self.names))
        done = self.names.index(name) if name in self.names else len(self.names)
        self.progress.update(self.task, description=name, completed=done)
        self.progress.refresh()

    def __exit__(self, *exc):
        if self.progress is not None:
            if exc[0] is None:
                self.progress.update(self.task, description="done", completed=len(self.names))
                self.progress.refresh()
            self.progress.__exit__(*exc)
        return False


class CountBar:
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
            self.bar = Progress(
                *columns, TextColumn("{task.description}"), TimeElapsedColumn(), console=console(stderr=True)
            )
            self.bar.start()
            self.bar.add_task("", total=total)
        self.bar.update(self.bar.task_ids[0], completed=done, total=total, description=description)

    def stop(self) -> None:
        if self.bar is not None:
            self.bar.stop()
            self.bar = None


def emit(data: dict, as_json: bool, quiet: bool, text: str) -> None:
    if as_json:
        print(json.dumps(data, ensure_ascii=False))
    elif not quiet:
        console().print(text)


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
BUDGET_FLAGS = {"--max-memory": "budget.max_memory_gib", "--max-seconds": "budget.max_seconds"}


def _flag_name(field: str, flags: dict[str, str]) -> str | None:
    """The flag that set scenario field ``field`` (possibly with a note in brackets), if any."""
    base = field.split(" ", 1)[0]
    return next((flag for flag, f in flags.items() if f == base), None)


def in_flag_terms(e: CoilpathError, flags: dict[str, str], given: set[str]) -> CoilpathError:
    """``e`` restated to name the flag (and its scenario field) when a flag of this command set that field."""
    from ..budget import BudgetError
    from ..errors import InputError
    from ..scenario import ScenarioError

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
TOGGLES = (
    "trajectory",
    "first_contact",
    "min_pitch",
    "turnaround",
    "max_speed",
    "collision_probability",
    "entry_radius",
    "speed_profile",
    "agility",
)


def command_scenario(file: Path | None, flags: dict[str, str], values: dict[str, object], only: tuple[str, ...] | None):
    """The scenario of a command: the file (default: the paper's echelon) with the flags given as overrides.

    ``values`` maps flags to the values given (``None``: not given); ``only`` restricts
    the run to these studies, without figures or animation (the study commands).
    """
    from ..scenario import load_scenario

    sc = load_scenario(file)
    given = {flag for flag, v in values.items() if v is not None}
    overrides = {flags[flag]: values[flag] for flag in given}
    try:
        if only is not None:
            # The other studies, the figures and the animation off first, without validating again (a
            # switch turned off never invalidates a scenario); the command's own studies on with the flags.
            off = [f"studies.{name}.enabled" for name in TOGGLES if name not in only]
            sc = sc.with_switches_off([*off, "outputs.figures", "outputs.animation"])
            overrides |= {f"studies.{name}.enabled": True for name in only if not getattr(sc.studies, name).enabled}
        # Only what the flags change is validated again: the default scenario with no flag never is.
        return (sc.with_overrides(overrides) if overrides else sc), given
    except CoilpathError as e:
        raise in_flag_terms(e, flags, given) from None


def run_command(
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
    map_fn=None,
) -> None:
    """scenario → pre-flight → studies → files: ``coilpath run`` and every study command (``map_fn``: a DaskPool)."""
    from ..runner import STAGES, run_scenario

    flags = {**flags, **BUDGET_FLAGS}
    sc, given = command_scenario(file, flags, values, only)
    target = output.check_output(out_dir)  # refuse a folder that is not coilpath's before any work
    stages = STAGES if animate or sc.outputs.animation else tuple(s for s in STAGES if s != "animation")
    try:
        with Stages(stages, not quiet and not as_json) as bar:
            report = run_scenario(
                sc, target, step=bar.step, animate=animate or None, command=command, map_fn=map_fn, on_plan=bar.plan
            )
    except CoilpathError as e:
        raise in_flag_terms(e, flags, given) from None
    if as_json:
        print(json.dumps(report.summary, ensure_ascii=False))
        return
    if not quiet:
        console().print(headline_table(report.headlines))
        console().print(f"wrote {len(report.files)} files to {out_dir}/")


def opt(help_text: str, *names: str):
    return typer.Option(*names, help=help_text, show_default=False)


def study_command(command: str, only: tuple[str, ...], flags: dict[str, str], params: dict) -> None:
    """A study command: ``run`` with the studies ``only``; ``params`` are the command's arguments by name.

    A flag ``--t-max`` is the argument ``t_max``; an empty repeated option counts as not given.
    """
    values = {flag: params[flag[2:].replace("-", "_")] for flag in {**flags, **BUDGET_FLAGS}}
    values = {flag: (None if v == [] else v) for flag, v in values.items()}
    run_command(
        params["scenario"],
        flags,
        values,
        only=only,
        out_dir=params["out_dir"],
        quiet=params["quiet"],
        as_json=params["as_json"],
        command=command,
    )
