"""The ``coilpath run`` pipeline: run every study of a scenario and write its outputs.

Interface layer: it calls the studies, then the writers in :mod:`coilpath.io`,
into a staging folder that :func:`coilpath.io.staged_output` publishes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from . import io
from .scenario import Scenario
from .studies import trajectory

__all__ = ["RunReport", "run_default", "run_scenario"]


@dataclass
class RunReport:
    """What a run produced: the summary dict, the files written and headline rows for the terminal."""

    summary: dict = field(default_factory=dict)
    files: list[str] = field(default_factory=list)
    headlines: list[tuple[str, str, str]] = field(default_factory=list)  # (quantity, value, reference)


def run_default(out_dir: Path | str, *, step: Callable[[str], None] | None = None) -> RunReport:
    """Run the default scenario (the paper's 223-agent echelon) into ``out_dir``."""
    return run_scenario(Scenario(), out_dir, step=step)


def run_scenario(scenario: Scenario, out_dir: Path | str, *, step: Callable[[str], None] | None = None) -> RunReport:
    """Run every enabled study of ``scenario`` and publish the outputs into ``out_dir``.

    Parameters
    ----------
    scenario : Scenario
    out_dir : path
        Replaced as a whole once every file has been written; untouched on failure.
    step : callable, optional
        Called with a short description before each stage (progress display).
    """
    step = step or (lambda _msg: None)
    report = RunReport()
    formation = scenario.build_formation()
    names = formation.labels()
    contest = scenario.is_contest_geometry()
    books = scenario.outputs.workbooks == "always" or (scenario.outputs.workbooks == "auto" and contest)
    studies = scenario.studies
    with io.staged_output(out_dir, replace=True) as stage:
        if studies.trajectory.enabled:
            step("trajectory")
            w = studies.trajectory
            traj = trajectory(
                formation,
                pitch=scenario.path.pitch,
                head_speed=scenario.motion.head_speed,
                theta_head=scenario.theta_head,
                t_start=w.t_start,
                t_end=w.t_end,
                dt=w.dt,
            )
            report.summary["trajectory"] = traj.summary()
            if scenario.outputs.csv:
                io.write_state_csv(stage / "trajectory.csv", traj.state, names)
            if books:
                io.write_table_workbook(stage / "result1.xlsx", traj.state, names)
            head = traj.state.xy[:, 0]
            ref = contest and w.t_end == 300.0 and w.t_start == 0.0 and w.dt == 1.0
            report.headlines.append(
                (
                    f"lead (x, y) at {traj.t[-1]:g} s",
                    f"({head[-1, 0]:.6f}, {head[-1, 1]:.6f})",
                    "(4.420274, 2.320429)" if ref else "",
                )
            )
            report.headlines.append(
                (
                    f"handle 1 speed at {traj.t[-1]:g} s",
                    f"{traj.state.speed[-1, 1]:.6f} m/s",
                    "0.999709 m/s" if ref else "",
                )
            )
        io.write_summary(stage / "summary.json", report.summary)
        report.files = sorted(p.name for p in stage.iterdir())
    return report
