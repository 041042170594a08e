"""``coilpath sweep`` (a grid of scenario values on Dask) and ``coilpath view`` (rebuild the viewer)."""

# No `from __future__ import annotations` in the command modules: typer reads every command's hints
# with typing.get_type_hints, which compiles each string annotation (~30 ms of every start-up).

import json
import sys
from pathlib import Path
from typing import Annotated

import typer

from .. import output
from .common import CountBar, JsonOpt, QuietOpt, app, emit

__all__ = ["sweep_cmd", "view_cmd"]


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
    from ..budget import check_workers
    from ..errors import InputError
    from ..runner import write_sweep
    from ..scenario import ScenarioError, load_scenario
    from ..sweep import SweepIncomplete, run_sweep

    sc = load_scenario(scenario)
    if sc.sweep is None:
        raise ScenarioError([f"{scenario}: sweep: missing: add a [sweep] table with a grid (docs/scenarios.md)"])
    if workers is not None and scheduler is None:  # processes on this machine: bounded, and they must fit
        check_workers(workers, "--workers")
    elif workers is not None and workers < 1:
        raise InputError("--workers", ">= 1", workers)
    dest = out_dir if out_dir is not None else Path(f"sweep-{sc.name}")
    target = output.check_output(dest)
    bar = CountBar("sweep", not quiet and not as_json)  # starts once the cluster answers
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
    emit(summary, as_json, quiet, f"{res.n_points} points ({res.n_errors} with errors): wrote sweep.csv to {dest}/")


@app.command("view")
def view_cmd(
    results: Annotated[Path, typer.Argument(help="A results folder of `coilpath run`.")],
    scenario: Annotated[Path | None, typer.Argument(help="Re-run what the page shows from this scenario.")] = None,
    open_page: Annotated[bool, typer.Option("--open", help="Open viewer.html in the default browser.")] = False,
) -> None:
    """Rebuild RESULTS/viewer.html from the data inside it (or re-run its studies from SCENARIO); --open opens it."""
    from ..runner import run_scenario
    from ..scenario import load_scenario
    from ..viewer import rebuild_viewer

    target = output.check_output(results)  # refuse a folder that is not coilpath's before any work
    sc = None if scenario is None else load_scenario(scenario)
    page = rebuild_viewer(target, scenario=sc, run=run_scenario)
    print(f"wrote {page}")
    if open_page:
        import webbrowser

        webbrowser.open(page.resolve().as_uri())
