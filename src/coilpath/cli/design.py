"""``coilpath design``: the genetic turnaround designer, its cost checked first, verified exactly."""

# No `from __future__ import annotations` in the command modules: typer reads every command's hints
# with typing.get_type_hints, which compiles each string annotation (~30 ms of every start-up).

import json
import sys
from pathlib import Path
from typing import Annotated

import typer

from .. import output
from ..errors import CoilpathError
from .common import (
    BUDGET_FLAGS,
    CountBar,
    JsonOpt,
    MaxMemoryOpt,
    QuietOpt,
    ScenarioArg,
    app,
    command_scenario,
    console,
    in_flag_terms,
    opt,
)

__all__ = ["design_cmd"]

#: The vehicle limits the design command takes as flags (``--max-lateral-accel`` …).
_LIMIT_FLAGS = ("max_lateral_accel", "max_accel", "max_yaw_rate", "min_turn_radius")
#: The scenario fields behind the design command's flags.
_DESIGN_FLAGS = {f"--{k}": f"design.{k}" for k in ("population", "generations", "seed", "objective", "algorithm")}
_DESIGN_FLAGS |= {"--sigma": "uncertainty.sigma", "--p-max": "uncertainty.probability_bound"}
_DESIGN_FLAGS |= {"--margin": "safety.margin"}
_DESIGN_FLAGS |= {f"--{k.replace('_', '-')}": f"limits.{k}" for k in _LIMIT_FLAGS}


@app.command("design")
def design_cmd(
    scenario: ScenarioArg = None,
    population: Annotated[int | None, opt("Individuals per generation, >= 2 (default 1000).")] = None,
    generations: Annotated[int | None, opt("Generations, >= 1 (default 50).")] = None,
    seed: Annotated[int | None, opt("Random seed: the same seed, the same design, bit for bit (default 0).")] = None,
    objective: Annotated[
        str | None, opt("length (minimise, the default), speed (maximise admissible lead speed) or pareto.")
    ] = None,
    algorithm: Annotated[
        str | None, opt("paper (roulette wheel, elitism; the default) or default (pymoo's GA / NSGA-II).")
    ] = None,
    sigma: Annotated[
        float | None, opt("Handle position error σ (m), >= 0: constrain the collision probability (default 0: off).")
    ] = None,
    p_max: Annotated[
        float | None,
        opt("Largest proven bound on the collision probability at any instant, in (0, 1) (default 0.01).", "--p-max"),
    ] = None,
    margin: Annotated[float | None, opt("Safety margin: the smallest clearance that counts as safe (m).")] = None,
    max_lateral_accel: Annotated[
        float | None, opt("Lateral acceleration limit of every agent (m/s²).", "--max-lateral-accel")
    ] = None,
    max_accel: Annotated[
        float | None, opt("Tangential acceleration limit of every agent (m/s²).", "--max-accel")
    ] = None,
    max_yaw_rate: Annotated[float | None, opt("Yaw-rate limit of every body (rad/s).", "--max-yaw-rate")] = None,
    min_turn_radius: Annotated[
        float | None, opt("Smallest radius of curvature of the path (m).", "--min-turn-radius")
    ] = None,
    scheduler: Annotated[
        str | None, typer.Option(help="Evaluate on the Dask scheduler at this address (e.g. tcp://127.0.0.1:8786).")
    ] = None,
    workers: Annotated[
        int | None,
        typer.Option(
            help="Local Dask workers, > 1 (default: none: the population on this process's cores, the exact "
            "verifications in forked copies of it, faster than a LocalCluster on one machine; 1 is the same)."
        ),
    ] = None,
    out_dir: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")] = Path("design"),
    max_memory: MaxMemoryOpt = None,
    max_seconds: Annotated[
        float | None,
        opt("Budget of estimated run time (s); default 3600 for a design (a GA is long by nature).", "--max-seconds"),
    ] = None,
    quiet: QuietOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """Design a turnaround curve with the genetic algorithm and verify it exactly against the S-curve."""
    import contextlib
    import os

    from ..budget import LONG_MAX_SECONDS, BudgetError, check_workers, limit, require
    from ..errors import InputError
    from ..runner import in_scenario_terms, study_arguments, write_design
    from ..turn.design import design_cost, design_turnaround

    flags = {**BUDGET_FLAGS, **_DESIGN_FLAGS}
    values = {"--max-memory": max_memory, "--max-seconds": max_seconds, "--population": population}
    values |= {"--generations": generations, "--seed": seed, "--objective": objective, "--algorithm": algorithm}
    values |= {"--sigma": sigma, "--p-max": p_max, "--margin": margin, "--max-lateral-accel": max_lateral_accel}
    values |= {"--max-accel": max_accel, "--max-yaw-rate": max_yaw_rate, "--min-turn-radius": min_turn_radius}
    sc, given = command_scenario(scenario, flags, values, None)
    formation = sc.build_formation()
    try:  # the space's S-curve, the constraints and the GA's settings, all from the scenario
        design_args = study_arguments(sc, "design")
    except CoilpathError as e:
        raise in_flag_terms(in_scenario_terms(e, "design"), flags, given) from None
    if workers is not None and scheduler is None:  # processes on this machine: bounded, and they must fit
        check_workers(workers, "--workers")
    elif workers is not None and workers < 1:
        raise InputError("--workers", ">= 1", workers)
    budget = sc.budget_limits()
    budget["max_seconds"] = budget["max_seconds"] or LONG_MAX_SECONDS
    import importlib.util

    # In process by default: the compiled batch evaluates the population on every core (measured faster
    # than a 2-worker LocalCluster on a 2-core machine: docs/performance.md, "Genetic designer").
    local = workers is not None and workers > 1 and importlib.util.find_spec("distributed") is not None
    dask = scheduler is not None or local
    try:  # the cost before a cluster starts or anything is written
        with limit(**budget):
            n_par = (workers or os.cpu_count() or 1) if dask and scheduler is None else 1
            require(design_cost(formation, **design_args, workers=n_par))
    except BudgetError as e:
        raise in_flag_terms(e.with_field(f"design.{e.field}"), flags, given) from None
    target = output.check_output(out_dir)

    from ..parallel import WorkersLost, dask_pool

    pool = contextlib.nullcontext(None)
    # Without Dask installed and no scheduler asked for, the population is evaluated in this process.
    if dask:
        pool = dask_pool(scheduler=scheduler, n_workers=workers)
    bar = CountBar("generation", not quiet and not as_json)  # starts with the first generation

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
        from rich.table import Table

        b, s = res.best, res.baseline
        table = Table(title="turnaround design (exact re-verification)")
        for col in ("", "length (m)", "admissible lead speed (m/s)", "min clearance (m)", "peak ratio"):
            table.add_column(col, justify="right")
        for name, e in (("GA design", b), ("S-curve (k = 2)", s)):
            table.add_row(
                name, f"{e.length:.6f}", f"{e.admissible_speed:.6f}", f"{e.min_clearance:.6f}", f"{e.peak_ratio:.6f}"
            )
        console().print(table)
        verdict = "dominates" if res.dominates_baseline else "does not dominate"
        console().print(f"the design {verdict} the S-curve; wrote design.json and figures to {out_dir}/")
