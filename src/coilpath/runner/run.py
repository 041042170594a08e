"""A run and the other published results: scenario → pre-flight → stages (figures drawn meanwhile) → one folder."""

from __future__ import annotations

from collections.abc import Callable
from contextlib import nullcontext
from pathlib import Path

from .. import figures, io, output
from ..scenario import Scenario, default_scenario
from .plan import preflight
from .stages import STUDY_STAGES, Run, RunReport

__all__ = ["FORKED_STUDIES", "STAGES", "run_default", "run_scenario", "write_design", "write_sweep"]

#: Stages of a run, for progress displays.
STAGES = (
    "trajectory",
    "collision probability",
    "first contact",
    "minimum pitch",
    "turnaround",
    "maximum lead speed",
    "entry radii",
    "speed profile",
    "agility",
    "animation",
    "viewer",
    "figures",
)


def run_default(out_dir: Path | str, *, step: Callable[[str], None] | None = None) -> RunReport:
    """Run the default scenario (the paper's 223-agent echelon) into ``out_dir``."""
    return run_scenario(default_scenario(), out_dir, step=step)


def run_scenario(
    scenario: Scenario,
    out_dir: Path | str,
    *,
    step: Callable[[str], None] | None = None,
    animate: bool | None = None,
    command: str = "run",
    map_fn=None,
    on_plan: Callable[[dict[str, float]], None] | None = None,
) -> RunReport:
    """Run every enabled study of ``scenario`` and publish the outputs into ``out_dir``.

    The scenario's ``[budget]`` table is in force where it sets a value (the CLI's
    ``--max-memory`` / ``--max-seconds`` are overrides of that table); elsewhere the
    budget of the caller. :func:`preflight` runs before anything is computed or written.

    Where forking is safe, each stage's figures are drawn by a figure process while the later
    stages run (:class:`coilpath.figures.FigureDrawer`) and the studies of
    :data:`FORKED_STUDIES` are computed in a forked copy meanwhile (their stage then runs after
    the others; the report keeps the stages' order): the same files and numbers as one
    process computing and drawing everything in turn.

    Parameters
    ----------
    scenario : Scenario
    out_dir : path or OutputTarget
        Replaced as a whole once every file has been written; untouched on failure.
    step : callable, optional
        Called with the name of each stage before it runs (progress display).
    animate : bool, optional
        Write the animation; default ``scenario.outputs.animation``.
    command : str, default "run"
        The command named in the output folder's manifest.
    map_fn : callable, optional
        ``map_fn(fn, chunks)`` in order, e.g. a :class:`coilpath.parallel.DaskPool`: the time
        chunks of the chunked studies (:data:`~coilpath.runner.plan.CHUNKED_STUDIES`) run as
        its tasks, with the same results; an error it raises (e.g. lost tasks) publishes nothing.
    on_plan : callable, optional
        Called once the pre-flight has passed, before any study runs, with each planned study's
        estimated seconds (``{name: seconds}``): a progress display can tell a long run from a short one.
    """
    from ..budget import limit

    step = step or (lambda _msg: None)
    sc = scenario
    animate = sc.outputs.animation if animate is None else animate
    with limit(**sc.budget_limits()):
        formation = sc.build_formation()
        planned = {name: cost.seconds for name, cost in preflight(sc, formation, animate=animate)}
        if on_plan is not None:
            on_plan(dict(planned))
        report = RunReport()
        with output.staged_output(out_dir, command=command) as stage, _drawer(sc, stage) as drawer:
            r = Run(sc, formation, stage, report, map_fn=map_fn, helpers=int(getattr(drawer, "pid", None) is not None))
            try:
                _run_stages(r, planned, step, drawer)
                r.writes.wait()  # a failed write fails the run here
            finally:
                r.cancel()
            if drawer is not None:
                step("figures")
                drawer.finish()
            if animate:
                step("animation")
                figures.run_animation(stage, sc, formation, r.results)
            io.write_summary(stage / "summary.json", report.summary)
            report.files = sorted(str(p.relative_to(stage)) for p in stage.rglob("*") if p.is_file())
    return report


#: Studies computed in a forked copy of the run from the end of the stage named (when forking is safe:
#: :meth:`Run.fork`) while the later stages go on here; their own stage runs after the other studies,
#: before the videos' motions (which start from them), and its rows of the report stay in their place.
FORKED_STUDIES = {"min_pitch": "first_contact"}


def _run_stages(r: Run, planned: dict[str, float], step: Callable[[str], None], drawer) -> None:
    """The planned study stages of ``r``, each stage's figures handed to ``drawer`` as soon as it has run.

    Report order: the headlines and summary entries of every stage in :data:`STUDY_STAGES` order,
    whichever order the stages ran in.
    """
    stages = list(enumerate(STUDY_STAGES))
    late = [s for s in stages if s[1][0] in FORKED_STUDIES]
    stages = [s for s in stages if s not in late]
    at = next((k for k, (_, (name, _, _)) in enumerate(stages) if name == "animation" and name in planned), len(stages))
    stages[at:at] = late
    summary_rank: dict[str, int] = {}
    for rank, (name, label, stage_fn) in stages:
        if name not in planned:
            continue
        r.rank = rank
        step(label)
        before = set(r.report.summary)
        stage_fn(r)
        summary_rank |= {key: rank for key in r.report.summary if key not in before}
        for study, after in FORKED_STUDIES.items():
            if after == name and study in planned:
                r.fork(study, planned[study])
        if drawer is not None:  # this stage's figures, drawn while the next stages run
            drawer.submit(figures.figure_jobs(r.sc, r.formation, r.results))
    order = sorted(range(len(r.ranks)), key=r.ranks.__getitem__)  # stable: a stage's rows keep their order
    r.report.headlines[:] = [r.report.headlines[k] for k in order]
    summary = sorted(r.report.summary.items(), key=lambda kv: summary_rank.get(kv[0], -1))
    r.report.summary.clear()
    r.report.summary.update(summary)


def _drawer(sc: Scenario, stage: Path):
    """The run's figure drawer (:class:`coilpath.figures.FigureDrawer`), or a null context without figures.

    Started before the first study, while this process has no study thread or pool to copy.
    """
    if not sc.outputs.figures:
        return nullcontext()
    return figures.FigureDrawer(stage / "figures", tuple(sc.outputs.figure_formats))


def write_sweep(out_dir: Path | str, sc: Scenario, res) -> None:
    """Publish a sweep result: ``sweep.csv`` (and ``sweep.parquet`` with pyarrow) and its heat map.

    Parameters
    ----------
    out_dir : path or OutputTarget
        Replaced as a whole once every file has been written; untouched on failure.
    sc : Scenario
        The swept scenario (its ``[sweep]`` table and figure formats).
    res : SweepResult
        Of :func:`coilpath.sweep.run_sweep`, complete or with lost points marked.
    """
    import importlib.util

    with output.staged_output(out_dir, command="sweep") as stage:
        res.to_csv(stage / "sweep.csv")
        if importlib.util.find_spec("pyarrow") is not None:  # Parquet is an optional extra
            res.to_parquet(stage / "sweep.parquet")
        figures.sweep_figures(stage, sc, res)


def write_design(out_dir: Path | str, sc: Scenario, formation, res) -> None:
    """Publish a design result: ``design.json`` and its figures, through the same writer as a run.

    Parameters
    ----------
    out_dir : path or OutputTarget
        Replaced as a whole once every file has been written; untouched on failure.
    sc : Scenario
        For the figure formats.
    formation : Formation
    res : DesignResult
        Of :func:`coilpath.turn.design.design_turnaround`.
    """
    with output.staged_output(out_dir, command="design") as stage:
        io.write_summary(stage / "design.json", {"design": res.summary()})
        figures.design_figures(stage, sc, formation, res)
