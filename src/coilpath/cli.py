"""The ``coilpath`` command.

Bad input never produces a traceback: a :class:`~coilpath.errors.CoilpathError` or
a usage error prints one line on stderr and exits with status 2.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from . import __version__, io
from .errors import CoilpathError
from .formation import bench_dragon

try:  # recent typer ships its own copy of click
    from typer._click.exceptions import ClickException
except ImportError:  # pragma: no cover - older typer on the real click
    from click.exceptions import ClickException
from typer import Abort, Exit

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


@app.command()
def run(
    scenario: ScenarioArg = None,
    out_dir: OutOpt = Path("results"),
    quiet: QuietOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """Run every study of a scenario and write tables, workbooks and figures (default: results/)."""
    from .runner import run_scenario
    from .scenario import load_scenario

    sc = load_scenario(scenario)
    show = not quiet and not as_json
    with err.status("running", spinner="dots") if show else _nullcontext() as status:

        def step(msg: str) -> None:
            if status is not None:
                status.update(f"running: {msg}")

        report = run_scenario(sc, out_dir, step=step)
    if as_json:
        print(json.dumps(report.summary, ensure_ascii=False))
        return
    if not quiet:
        out.print(_headline_table(report.headlines))
        out.print(f"wrote {len(report.files)} files to {out_dir}/: {', '.join(report.files)}")


@app.command()
def validate(scenario: Annotated[Path, typer.Argument(help="Scenario file (TOML).")]) -> None:
    """Check a scenario file and report every problem at once (field path and allowed range)."""
    from .scenario import ScenarioError, load_scenario

    try:
        sc = load_scenario(scenario)
    except ScenarioError as e:
        for line in e.problems:
            print(line, file=sys.stderr)
        raise Exit(2) from None
    f = sc.build_formation()
    enabled = [name for name, st in sc.studies if st.enabled]
    print(f"{scenario}: ok — {sc.name!r}, {f.n_bodies} bodies, studies: {', '.join(enabled) or 'none'}")


class _nullcontext:
    def __enter__(self):
        return None

    def __exit__(self, *exc):
        return False


@app.command("trajectory")
def trajectory_cmd(
    start: Annotated[float, typer.Option(help="First time (s).")] = 0.0,
    end: Annotated[float, typer.Option(help="Last time (s).")] = 300.0,
    step: Annotated[float, typer.Option(help="Time step (s), > 0.")] = 1.0,
    pitch: Annotated[float, typer.Option(help="Spiral pitch (m), > 0.")] = 0.55,
    speed: Annotated[float, typer.Option(help="Lead speed (m/s), > 0.")] = 1.0,
    theta: Annotated[float, typer.Option(help="Lead's spiral angle at t = 0, in turns (16 = θ 32π).")] = 16.0,
    out_dir: OutOpt = Path("results"),
    quiet: QuietOpt = False,
) -> None:
    """Positions and exact speeds of every handle on the inward spiral: trajectory.csv and result1.xlsx."""
    from .studies import trajectory

    formation = bench_dragon()
    res = trajectory(
        formation, pitch=pitch, head_speed=speed, theta_head=2 * np.pi * theta, t_start=start, t_end=end, dt=step
    )
    names = formation.labels()
    with io.staged_output(out_dir, replace=False) as stage:
        io.write_state_csv(stage / "trajectory.csv", res.state, names)
        io.write_table_workbook(stage / "result1.xlsx", res.state, names)
    if not quiet:
        s = res.summary()
        out.print(
            f"{s['handles']} handles, t = {s['t_start_s']:g}…{s['t_end_s']:g} s every {s['dt_s']:g} s: "
            f"wrote trajectory.csv and result1.xlsx to {out_dir}/"
        )


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status."""
    try:
        rv = app(args=argv, prog_name="coilpath", standalone_mode=False)
    except CoilpathError as e:
        print(f"coilpath: error: {e}", file=sys.stderr)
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
    return _exit(code, argv)


def _exit(code: int, argv: list[str] | None) -> int:
    if argv is None:  # called as the console script
        sys.exit(code)
    return code


if __name__ == "__main__":  # pragma: no cover
    main()
